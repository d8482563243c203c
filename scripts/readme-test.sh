#!/usr/bin/env bash
# Runs every ```sh block of README.md, in order and as written, in a fresh
# clone of this commit with no ../shared beside it, as a new user would
# (with `eyetone` installed by the README's own `cargo install` step into a
# private root put first on PATH). A block after a line
# `<!-- readme-test: skip (why) -->` is not run. Fails on the first block
# that fails, naming it.
#
# The clone builds in this checkout's target folder (CARGO_TARGET_DIR), so
# dependencies are not compiled twice in CI; eyetone itself is built from the
# clone. EYETONE_README_FRESH=1 builds in an empty target folder instead: a
# new user's timings.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d /tmp/eyetone-readme.XXXXXX)
trap 'rm -rf "$work"' EXIT
git clone --quiet --no-hardlinks "$repo" "$work/eyetone"
clone="$work/eyetone"
[ ! -e "$clone/../shared" ] || { echo "readme-test: $clone/../shared exists: not a fresh clone" >&2; exit 1; }
if [ "${EYETONE_README_FRESH:-}" = 1 ]; then
    export CARGO_TARGET_DIR="$work/target"
else
    export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"
fi
export CARGO_INSTALL_ROOT="$work/cargo-root"
export PATH="$CARGO_INSTALL_ROOT/bin:$PATH"
# A user's machine has no eyetone installed before the README installs it.
if command -v eyetone >/dev/null 2>&1; then
    hidden=$(dirname "$(command -v eyetone)")
    PATH=$(printf '%s' "$PATH" | tr ':' '\n' | grep -vxF "$hidden" | paste -sd: -)
fi

# The blocks, a file each, in README order.
python3 - "$clone/README.md" "$work/blocks" <<'PY'
import os, re, sys
text = open(sys.argv[1]).read().splitlines()
out = sys.argv[2]
os.makedirs(out)
n, skip, block, start = 0, None, None, 0
for i, line in enumerate(text, 1):
    if block is None:
        m = re.match(r"\s*<!--\s*readme-test:\s*skip\b(.*?)-->", line)
        if m:
            skip = m.group(1).strip() or "no reason given"
            continue
        if line.strip() == "```sh":
            block, start = [], i
        elif line.strip():
            skip = None
        continue
    if line.strip() == "```":
        n += 1
        name = f"{n:02d}-line{start}" + ("-skip" if skip else "")
        with open(os.path.join(out, name), "w") as f:
            f.write(f"# README.md line {start}" + (f": skipped {skip}" if skip else "") + "\n")
            f.write("\n".join(block) + "\n")
        block, skip = None, None
    else:
        block.append(line)
if n == 0:
    sys.exit("readme-test: no sh block in README.md")
PY

cd "$clone"
ran=0
for b in "$work"/blocks/*; do
    head -n 1 "$b"
    case "$b" in *-skip) continue ;; esac
    start=$(date +%s)
    if ! bash -euo pipefail "$b"; then
        echo "readme-test: the README block at $(head -n 1 "$b" | sed 's/^# README.md //') failed" >&2
        exit 1
    fi
    echo "# ... took $(( $(date +%s) - start )) s"
    ran=$((ran + 1))
done
echo "readme-test: $ran README blocks ran in a fresh clone"
