#!/usr/bin/env python3
"""eyetone's colour against an independent implementation.

The oracle is PyPI's colour-science: for charts in ACES2065-1 (AP0), ACEScg
(AP1), Rec.2020, P3-D65 and CIE XYZ, written by OpenEXR's own C++ library
(PyPI `OpenEXR`), eyetone's output with every effect off and a linear curve
(so that colour alone is tested) must match colour-science's
`RGB_to_RGB(..., chromatic_adaptation_transform="Bradford")` to Rec.709 and
the sRGB encoding, within 1 code value (8 bit) for in-gamut patches. PQ and
HLG code values must match colour-science's ST 2084 and BT.2100 HLG
encodings of the same display light within 1 code of 10 bits (64 of 16).
A Radiance picture of R = G = B must stay neutral. Then the same checks run
with adaptation switched off (`--white-balance none`) and must fail: the
script exits 1 if they pass, as that would mean they test nothing.

Usage: scripts/colour-oracle.py [path/to/eyetone]   (default: target/release/eyetone)
Needs: pip install colour-science OpenEXR pypng numpy
"""

import os
import subprocess
import sys
import tempfile
import warnings

warnings.filterwarnings("ignore")
import colour  # noqa: E402
import numpy as np  # noqa: E402
import OpenEXR  # noqa: E402
import png  # noqa: E402

EYETONE = sys.argv[1] if len(sys.argv) > 1 else "target/release/eyetone"
PATCH = 8
# Everything that is not colour off: no effects, a linear curve.
PLAIN = ["--operator", "linear", "--glare", "off", "--scotopic", "off", "--acuity", "off", "-q"]

SPACES = {
    # name for --input-space: colour-science's space
    "aces2065-1": colour.RGB_COLOURSPACES["ACES2065-1"],
    "acescg": colour.RGB_COLOURSPACES["ACEScg"],
    "rec2020": colour.RGB_COLOURSPACES["ITU-R BT.2020"],
    "p3-d65": colour.RGB_COLOURSPACES["P3-D65"],
}
SRGB = colour.RGB_COLOURSPACES["sRGB"]
REC2020 = colour.RGB_COLOURSPACES["ITU-R BT.2020"]


def xyz_space():
    """CIE XYZ with an equal-energy white, as OpenEXR's XYZ convention."""
    return colour.RGB_Colourspace(
        "CIE XYZ E", np.array([[1, 0], [0, 1], [0, 0]]), np.array([1 / 3, 1 / 3]),
        matrix_RGB_to_XYZ=np.identity(3), matrix_XYZ_to_RGB=np.identity(3))


SPACES["xyz"] = xyz_space()


def chart(space, rng):
    """Patches of the space: a grey of 1.0 first (what fixes the linear
    curve's scale), greys, then random colours, kept where colour-science
    puts them inside Rec.709 (in-gamut patches)."""
    patches = [np.ones(3), np.full(3, 0.5), np.full(3, 0.25)]
    while len(patches) < 48:
        c = rng.uniform(0.02, 1.0, 3)
        t = to_display(space, c, SRGB)
        if np.all(t > 0.02) and np.all(t < 0.95):
            patches.append(c)
    return np.array(patches)


def to_display(space, rgb, display, cat="Bradford"):
    """colour-science's conversion of linear `space` RGB to linear `display` RGB."""
    return colour.RGB_to_RGB(rgb, space, display, chromatic_adaptation_transform=cat)


def write_exr(path, patches, chroma):
    n = len(patches)
    img = np.zeros((PATCH, n * PATCH, 3), dtype=np.float32)
    for i, p in enumerate(patches):
        img[:, i * PATCH:(i + 1) * PATCH] = p
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if chroma is not None:
        header["chromaticities"] = tuple(float(v) for v in chroma)
    with OpenEXR.File(header, {"RGB": img}) as f:
        f.write(path)


def chroma_of(space):
    p = space.primaries
    w = space.whitepoint
    return [p[0][0], p[0][1], p[1][0], p[1][1], p[2][0], p[2][1], w[0], w[1]]


def read_png(path):
    w, h, rows, info = png.Reader(filename=path).read()
    a = np.array([list(r) for r in rows], dtype=np.float64).reshape(h, w, -1)
    return a, info["bitdepth"]


def centres(img, n):
    return np.array([img[PATCH // 2, i * PATCH + PATCH // 2, :3] for i in range(n)])


def run(args):
    r = subprocess.run([EYETONE, *args], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"eyetone {' '.join(args)} failed: {r.stderr}")


def srgb_check(tmp, name, space, patches, extra, cat="Bradford"):
    """Worst 8-bit code difference of the in-gamut patches from the oracle."""
    exr = os.path.join(tmp, f"{name}.exr")
    write_exr(exr, patches, chroma_of(space))
    out16, out8 = os.path.join(tmp, f"{name}-16.png"), os.path.join(tmp, f"{name}-8.png")
    run(["map", exr, "-o", out16, "--bit-depth", "16", *PLAIN, *extra])
    run(["map", exr, "-o", out8, *PLAIN, *extra])
    c16 = centres(read_png(out16)[0], len(patches)) / 65535.0
    c8 = centres(read_png(out8)[0], len(patches))
    # The linear curve's scale, from the grey of 1.0 (neutral in any case).
    k = colour.models.eotf_sRGB(c16[0]).mean()
    want = colour.models.eotf_inverse_sRGB(np.clip(to_display(space, patches, SRGB, cat) * k, 0, 1)) * 255.0
    return np.abs(c8 - want).max()


def hdr_check(tmp, name, space, patches, display, peak=1000.0):
    """Worst 16-bit code difference of PQ or HLG codes from the oracle."""
    exr = os.path.join(tmp, f"{name}.exr")
    write_exr(exr, patches, chroma_of(space))
    out = os.path.join(tmp, f"{name}-{display}.png")
    run(["map", exr, "-o", out, "--display", display, *PLAIN])
    got = centres(read_png(out)[0], len(patches))
    lin = to_display(space, patches, REC2020)
    if display == "rec2100-pq":
        grey = colour.models.eotf_ST2084(got[0] / 65535.0).mean()  # cd/m²
        want = colour.models.eotf_inverse_ST2084(lin * grey) * 65535.0
    else:
        grey = colour.models.eotf_BT2100_HLG(got[0] / 65535.0, L_B=0, L_W=peak).mean()
        want = colour.models.eotf_inverse_BT2100_HLG(lin * grey, L_B=0, L_W=peak) * 65535.0
    return np.abs(got - want).max()


def radiance_check(tmp, extra):
    """Largest |R − G|, |G − B| of a Radiance grey ramp, 8-bit codes."""
    path = os.path.join(tmp, "grey.hdr")
    w, h = 64, 4
    with open(path, "wb") as f:
        f.write(f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode())
        for _ in range(h):
            for x in range(w):
                v = 0.002 * 100 ** (x / (w - 1))
                e = int(np.floor(np.log2(v))) + 1
                m = int(v * 256 / 2 ** e)
                f.write(bytes([m, m, m, e + 128]))
    out = os.path.join(tmp, "grey.png")
    run(["map", path, "-o", out, "-q", *extra])
    a = read_png(out)[0]
    return max(np.abs(a[..., 0] - a[..., 1]).max(), np.abs(a[..., 1] - a[..., 2]).max())


def checks(tmp, extra):
    rng = np.random.default_rng(30)
    rows = []
    for name, space in SPACES.items():
        patches = chart(space, rng)
        rows.append((f"{name} -> sRGB, 8-bit codes", srgb_check(tmp, name, space, patches, extra), 1.0))
    ap1 = SPACES["acescg"]
    patches = chart(ap1, rng)
    if not extra:
        xyz = SPACES["xyz"]
        rows.append(("xyz -> sRGB by CAT02, 8-bit codes",
                     srgb_check(tmp, "cat02", xyz, chart(xyz, rng), ["--white-balance", "cat02"], "CAT02"), 1.0))
        rows.append(("acescg -> PQ, 16-bit codes", hdr_check(tmp, "pq", ap1, patches, "rec2100-pq"), 64.0))
        rows.append(("acescg -> HLG, 16-bit codes", hdr_check(tmp, "hlg", ap1, patches, "rec2100-hlg"), 64.0))
    rows.append(("Radiance R = G = B, |R-G|, |G-B|", radiance_check(tmp, extra), 1.0))
    return rows


def main():
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        print("| check | worst difference | allowed | |")
        print("|---|---|---|---|")
        for label, diff, allowed in checks(tmp, []):
            ok = diff <= allowed
            failed |= not ok
            print(f"| {label} | {diff:.2f} | {allowed:g} | {'ok' if ok else 'FAIL'} |")
        # The same checks with adaptation off must fail (or they test nothing).
        off = checks(tmp, ["--white-balance", "none"])
        caught = [label for label, diff, allowed in off if diff > allowed]
        for label, diff, allowed in off:
            print(f"| {label}, --white-balance none | {diff:.2f} | {allowed:g} | "
                  f"{'fails, as it must' if diff > allowed else 'passes'} |")
        if len(caught) < 3:
            print("the checks pass without chromatic adaptation: they do not test it")
            failed = True
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
