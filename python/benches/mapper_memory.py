"""Memory over a long `Mapper` run: pushes N 1080p frames (default 2000)
and prints the resident set size along the way, as a Markdown table.

    python python/benches/mapper_memory.py [N]

Flat means the last row's RSS is within a few MB of the row at 100 frames.
"""

import sys
import time

import numpy as np

import eyetone


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    h, w = 1080, 1920
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    room = (1.0 + ((x // 40 + y // 40) % 5)) * 20.0
    base = np.stack([room, room * 0.9, room * 0.7], axis=-1).astype(np.float32)
    lamp = (x - 500) ** 2 + (y - 300) ** 2 < 900
    base[lamp] = (2e4, 1.8e4, 1.5e4)
    # A light that dims and comes back every 96 frames, so the eye keeps working.
    levels = [np.ascontiguousarray(base * np.float32(10 ** (-2 * abs((k % 96) - 48) / 48))) for k in range(0, 96, 8)]
    m = eyetone.Mapper(fps=24)
    print("| frames pushed | RSS (MB) | ms a frame |")
    print("|---|---|---|")
    t0 = time.perf_counter()
    for i in range(1, n + 1):
        m.push(levels[(i // 8) % len(levels)])
        if i in (1, 10, 100, 500, 1000, 1500, 2000) or i == n:
            ms = (time.perf_counter() - t0) * 1e3 / i
            print(f"| {i} | {rss_mb():.0f} | {ms:.0f} |", flush=True)


if __name__ == "__main__":
    main()
