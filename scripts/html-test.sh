#!/usr/bin/env bash
# Opens the shot page of the lights-off sequence in a real browser (Debian's
# chromium, headless; installed when missing), takes a screenshot and dumps
# the DOM as the browser built it. Fails if the screenshot is blank or the
# DOM lacks the plots, the filmstrip or its images. Keeps the screenshot in
# $EYETONE_SCREENSHOT when set (the README's docs/report.png is made so).
set -euo pipefail
cd "$(dirname "$0")/.."

browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q chromium fonts-dejavu-core >/dev/null
    browser=$(command -v chromium)
fi
cargo build --release -q
bin=$(pwd)/target/release/eyetone

work=$(mktemp -d /tmp/eyetone-html.XXXXXX)
trap 'rm -rf "$work"' EXIT
"$bin" map sequences/lights-off/frame.%04d.exr -o "$work/out/f.%04d.png" -q --report "$work/run.json"
"$bin" report "$work/run.json" -o "$work/lights-off.html" -q

flags=(--headless --no-sandbox --disable-gpu --hide-scrollbars --no-first-run --user-data-dir="$work/profile")
timeout 120 "$browser" "${flags[@]}" --window-size=1200,2200 --screenshot="$work/shot.png" \
    "file://$work/lights-off.html" >/dev/null 2>&1
timeout 120 "$browser" "${flags[@]}" --dump-dom "file://$work/lights-off.html" >"$work/dom.html" 2>/dev/null

# Not blank: a white page inflates to a handful of distinct bytes; this one
# has plots and photographs.
python3 - "$work/shot.png" <<'PY'
import sys, struct, zlib
b = open(sys.argv[1], "rb").read()
assert b[:8] == b"\x89PNG\r\n\x1a\n", "the screenshot is not a PNG"
i, idat, w, h = 8, b"", 0, 0
while i < len(b):
    n, kind = struct.unpack(">I4s", b[i:i + 8])
    if kind == b"IHDR":
        w, h = struct.unpack(">II", b[i + 8:i + 16])
    if kind == b"IDAT":
        idat += b[i + 8:i + 8 + n]
    i += 12 + n
raw = zlib.decompress(idat)
distinct = len(set(raw))
print(f"screenshot {w} x {h}, {distinct} distinct byte values")
assert w >= 1000 and h >= 1000, "screenshot too small"
assert distinct > 64, "the screenshot is blank"
PY

dom="$work/dom.html"
panels=$(grep -o '<g class="panel">' "$dom" | wc -l)
thumbs=$(grep -o '<figure class="thumb' "$dom" | wc -l)
images=$(grep -o 'src="data:image/png;base64,' "$dom" | wc -l)
echo "DOM: $panels plot panels, $thumbs thumbnails, $images embedded images"
[ "$panels" -eq 3 ] || { echo "html-test: the DOM lacks the plots"; exit 1; }
[ "$thumbs" -ge 12 ] && [ "$images" -ge 12 ] || { echo "html-test: the DOM lacks the filmstrip"; exit 1; }
grep -q 'class="filmstrip"' "$dom" || { echo "html-test: no filmstrip"; exit 1; }
if [ -n "${EYETONE_SCREENSHOT:-}" ]; then
    cp "$work/shot.png" "$EYETONE_SCREENSHOT"
fi
echo "html-test: the page renders in $("$browser" --version 2>/dev/null | head -1)"
