#!/usr/bin/env bash
# The gallery of real content (docs/real.md): real EXR and Radiance files
# from ../shared/corpus under default options, and the 1997 lecture's
# comparison (ward97, ward94, tumblin99, linear; every effect off, then the
# defaults, where glare, colour loss and acuity run on auto).
# Usage: scripts/gallery.sh
set -euo pipefail
cd "$(dirname "$0")/.."
corpus=../shared/corpus
[ -d "$corpus" ] || { echo "needs $corpus" >&2; exit 1; }
cargo build --release -q --bin eyetone --example grid
bin=target/release/eyetone
grid=target/release/examples/grid
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p docs/real
files=(
  openexr-images/Tiles/GoldenGate.exr
  openexr-images/ScanLines/Carrots.exr
  openexr-images/ScanLines/Cannon.exr
  tonemapper/data/example_images/cornell_box.exr
  openexr-images/Beachball/singlepart.0001.exr
  openexr-images/MultiView/Fog.exr
  radiance/test/renders/vase.hdr
  radiance/test/renders/flower.hdr
  radiance/resources/evalglare/testimage.hdr
)
outs=()
for f in "${files[@]}"; do
  n=$(basename "${f%.*}")
  "$bin" map "$corpus/$f" -o "$tmp/$n.png" -q 2>/dev/null
  outs+=("$tmp/$n.png")
done
"$grid" docs/real/defaults.png 300 3 "${outs[@]}"
cmp=()
for f in openexr-images/Tiles/GoldenGate.exr radiance/resources/evalglare/testimage.hdr openexr-images/MultiView/Fog.exr; do
  n=$(basename "${f%.*}")
  for effects in "--glare off --scotopic off --acuity off" ""; do
    for op in ward97 ward94 tumblin99 linear; do
      o="$tmp/$n-$op${effects:+-off}.png"
      # shellcheck disable=SC2086 # the effect flags are words
      "$bin" map "$corpus/$f" -o "$o" -q --operator "$op" $effects 2>/dev/null
      cmp+=("$o")
    done
  done
done
"$grid" docs/real/comparison.png 220 4 "${cmp[@]}"
echo "wrote docs/real/defaults.png and docs/real/comparison.png"
