"""Shared helpers: the repository, the `eyetone` binary to compare with, and
a small PNG reader (so the tests need nothing but numpy and pytest)."""

import os
import shutil
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def sequence(name: str) -> str:
    return str(ROOT / "sequences" / name / "frame.%04d.exr")


@pytest.fixture(scope="session")
def cli() -> str:
    """The command line built from this checkout (EYETONE_BIN, else
    target/release/eyetone, else `cargo build --release`)."""
    given = os.environ.get("EYETONE_BIN")
    if given:
        return given
    built = ROOT / "target" / "release" / "eyetone"
    if not built.exists():
        subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    return str(built)


def run_cli(cli: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([cli, *args], capture_output=True, text=True)


def pngs(folder) -> list:
    return sorted(p for p in Path(folder).iterdir() if p.suffix == ".png" and not p.name.startswith("."))


def read_png(path) -> np.ndarray:
    """The codes of an 8- or 16-bit RGB(A) PNG, H x W x C."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, head = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            head = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, colour = head[0], head[1], head[2], head[3]
    c = {2: 3, 6: 4}[colour]
    bpp = c * depth // 8
    raw = zlib.decompress(idat)
    stride = w * bpp
    out = bytearray(h * stride)
    prev = bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            cc = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - cc
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - cc)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else cc)) & 255
        out[y * stride : (y + 1) * stride] = line
        prev = line
    dtype = np.uint8 if depth == 8 else ">u2"
    return np.frombuffer(bytes(out), dtype=dtype).reshape(h, w, c).astype(np.uint8 if depth == 8 else np.uint16)
