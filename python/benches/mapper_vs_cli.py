"""`Mapper.push` against the command line's `map` on the same frames, in
one run: 24 noisy 1080p frames (a lamp-lit room with per-pixel render
noise), written as float EXRs with OpenEXR's Python module. The CLI reads,
maps and writes PNGs; the Python path is handed the frames in memory
(read beforehand, not timed) and writes nothing. Prints a Markdown table.

    pip install OpenEXR   # for writing the frames
    python python/benches/mapper_vs_cli.py [EYETONE_BIN] [ROUNDS]
"""

import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import OpenEXR

import eyetone

FRAMES, H, W = 24, 1080, 1920


def write_frames(folder: str) -> str:
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:H, 0:W].astype(np.float32)
    room = (1.0 + ((x // 40 + y // 40) % 5)) * 20.0
    lamp = (x - 500) ** 2 + (y - 300) ** 2 < 900
    for t in range(FRAMES):
        level = np.float32(10 ** (-t / FRAMES))
        noise = rng.normal(1.0, 0.1, size=(H, W, 3)).astype(np.float32)
        rgb = np.stack([room, room * 0.9, room * 0.7], axis=-1) * level * noise
        rgb[lamp] = (2e4, 1.8e4, 1.5e4)
        header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, "whiteLuminance": 1.0}
        channels = {"RGB": np.ascontiguousarray(rgb, dtype=np.float32)}
        with OpenEXR.File(header, channels) as f:
            f.write(os.path.join(folder, f"f.{t + 1:04d}.exr"))
    return os.path.join(folder, "f.%04d.exr")


def main() -> None:
    cli = sys.argv[1] if len(sys.argv) > 1 else "eyetone"
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    with tempfile.TemporaryDirectory() as d:
        pattern = write_frames(d)
        frames = [eyetone.read(pattern % (t + 1))[0] for t in range(FRAMES)]
        cli_ms, py_ms = [], []
        for r in range(rounds):
            out = os.path.join(d, f"out{r}", "f.%04d.png")
            t0 = time.perf_counter()
            subprocess.run([cli, "map", pattern, "-o", out, "-q"], check=True)
            cli_ms.append((time.perf_counter() - t0) * 1e3 / FRAMES)
            m = eyetone.Mapper(fps=24)
            t0 = time.perf_counter()
            for f in frames:
                m.push(f)
            py_ms.append((time.perf_counter() - t0) * 1e3 / FRAMES)
        c, p = min(cli_ms), min(py_ms)
        print("| path | ms a frame (best of %d) |" % rounds)
        print("|---|---|")
        print(f"| `eyetone map` (decode, map, PNG encode and write) | {c:.1f} |")
        print(f"| `Mapper.push` (frames in memory, codes out) | {p:.1f} |")
        print(f"| ratio Python / CLI | {p / c:.2f} |")


if __name__ == "__main__":
    main()
