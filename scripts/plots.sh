#!/usr/bin/env bash
# Regenerates docs/plots/ (input level, the eye's adaptation and the output's
# mean L* in panels on one time axis, per transition and adaptation model)
# and docs/sheets/ with docs/gallery.md (a contact sheet of every shipped
# sequence under default options). Usage: scripts/plots.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q --bin eyetone --example contact_sheet
bin=target/release/eyetone
sheet=target/release/examples/contact_sheet
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p docs/plots docs/sheets
for s in lights-off partial-lights-off lights-on sunrise fast-sunrise flash; do
  for m in pattanaik00 krawczyk05 ev-speed none; do
    d="$tmp/$s-$m"
    "$bin" map "sequences/$s/frame.%04d.exr" -o "$d/f.%04d.png" -q --adaptation "$m" --report "$d.json"
    "$bin" flicker "$d/f.%04d.png" --input "sequences/$s/frame.%04d.exr" --report "$d.json" \
      --plot "docs/plots/$s-$m.svg" > /dev/null
  done
done
{
  echo "# Gallery: the shipped sequences under default options"
  echo
  echo "Made by \`scripts/plots.sh\`: eight frames of each sequence, evenly spaced"
  echo "through time, as \`eyetone map\` writes them with no options. The time plots"
  echo "of the light transitions are in [plots/](plots/)."
  echo
  for s in $(ls sequences); do
    d="$tmp/sheet-$s"
    "$bin" map "sequences/$s/frame.%04d.exr" -o "$d/f.%04d.png" -q
    frames=$("$sheet" "$d/f.%04d.png" 8 "docs/sheets/$s.png")
    echo "## $s"
    echo
    echo "![$s](sheets/$s.png)"
    echo
    echo "Frames $frames."
    if [ -f "docs/plots/$s-pattanaik00.svg" ]; then
      echo "Plots: [pattanaik00](plots/$s-pattanaik00.svg), [krawczyk05](plots/$s-krawczyk05.svg),"
      echo "[ev-speed](plots/$s-ev-speed.svg), [none](plots/$s-none.svg)."
    fi
    echo
  done
} > docs/gallery.md
echo "wrote docs/plots, docs/sheets and docs/gallery.md"
