#!/usr/bin/env bash
# Maps every shipped sequence with every adaptation model and tabulates the
# flicker metrics (docs/flicker.md). Usage: scripts/flicker-table.sh [OUT.md]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-docs/flicker.md}
cargo build --release -q
bin=target/release/eyetone
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
{
  echo "# Flicker metrics of eyetone's output on the shipped sequences"
  echo
  echo "Made by \`scripts/flicker-table.sh\` (default options except \`--adaptation\`)."
  echo "On static input only (README, Measuring flicker): GBF_hf and GBF_jump in L*, M2 = 95th percentile per-pixel RMS non-smooth ΔL* over static pixels (none within two foveal cells of an input change; - where none are left),"
  echo "M3 = fraction of frames with a brightness reversal, M4 = largest back-and-forth curve step in display JNDs (the cut reel: its last shot)."
  echo "With the run's report and its input, GBF and M2 read what the run's own tone curve does not explain (docs/science.md §6)."
  echo
  echo "| sequence | adaptation | GBF_hf | GBF_jump | M2 | M3 | M4 |"
  echo "|---|---|---|---|---|---|---|"
  for s in lights-off partial-lights-off lights-on sunrise fast-sunrise noisy-static flash night-street blink cut-reel; do
    for m in pattanaik00 krawczyk05 ev-speed shot none; do
      d="$tmp/$s-$m"
      "$bin" map "sequences/$s/frame.%04d.exr" -o "$d/f.%04d.png" -q --adaptation "$m" --report "$d.json"
      row=$("$bin" flicker "$d/f.%04d.png" --input "sequences/$s/frame.%04d.exr" --report "$d.json" | tail -1)
      # | shot | frames | hf | jump | m2 | m3 | m4 |
      echo "$row" | awk -F'|' -v s="$s" -v m="$m" '{printf "| %s | %s |%s|%s|%s|%s|%s|\n", s, m, $4, $5, $6, $7, $8}'
    done
  done
} > "$out"
echo "wrote $out"
