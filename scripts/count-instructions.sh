#!/usr/bin/env bash
# Instructions per frame of `eyetone map` and of the bench's I/O floor,
# counted by cachegrind: deterministic, where this machine's clock is not
# (the same run's frames/s moves by ± 5 %). One thread each; the steady
# per-frame count is (count on 4 frames − count on 2 frames) / 2, so the
# start-up (tables, veil weights, clap) drops out.
#
#   scripts/count-instructions.sh 'frames/f.%04d.exr' [map options...]
#
# The frames: any sequence of at least four; docs/bench.md used the bench's
# own 1920×1080 ZIP frames (EYETONE_BENCH_KEEP=dir keeps them). Needs
# valgrind (Debian: apt-get install valgrind).
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { echo "usage: $0 'frames/f.%04d.exr' [map options...]" >&2; exit 2; }
input=$1
shift
command -v valgrind >/dev/null || { echo "$0: needs valgrind" >&2; exit 1; }
cargo build --release --quiet
bench=$(cargo bench --bench pipeline --no-run --message-format=json 2>/dev/null |
    sed -n 's/.*"executable":"\([^"]*pipeline[^"]*\)".*/\1/p' | tail -1)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The first 2 and first 4 frames of the sequence, as links.
dir=$(dirname "$input")
mapfile -t files < <(ls "$dir" | grep -E '\.(exr|hdr)$' | sort | head -4)
[ ${#files[@]} -eq 4 ] || { echo "$0: $dir holds fewer than 4 frames" >&2; exit 1; }
for n in 2 4; do
    mkdir -p "$work/in$n"
    for f in "${files[@]:0:$n}"; do ln -s "$(realpath "$dir/$f")" "$work/in$n/$f"; done
done
pattern=$(basename "$input")
count() { # label n command...
    local label=$1 n=$2
    shift 2
    RAYON_NUM_THREADS=1 valgrind --tool=cachegrind --cache-sim=no \
        --cachegrind-out-file="$work/$label.$n" "$@" >/dev/null 2>&1
    cg_annotate "$work/$label.$n" | sed -n 's/^ *\([0-9,]*\) .*PROGRAM TOTALS.*/\1/p' | tr -d ,
}
for n in 2 4; do
    mkdir -p "$work/floor$n" "$work/map$n"
    f[$n]=$(EYETONE_BENCH_FLOOR="$work/in$n/$pattern|$work/floor$n" count floor $n "$bench")
    m[$n]=$(count map $n target/release/eyetone map "$work/in$n/$pattern" -o "$work/map$n/m.%04d.png" --threads 1 "$@")
done
floor=$(( (f[4] - f[2]) / 2 ))
map=$(( (m[4] - m[2]) / 2 ))
echo "instructions per frame: I/O floor $(( floor / 1000000 )) M, map $(( map / 1000000 )) M," \
    "floor/map $(( 1000 * floor / map / 10 )).$(( 1000 * floor / map % 10 )) %"
