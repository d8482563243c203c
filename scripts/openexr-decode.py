#!/usr/bin/env python3
"""Times OpenEXR's C++ library decoding EXR files, through the PyPI
`OpenEXR` module (its wheels bundle the library): one thread, every file
read ROUNDS times in turn, and prints the median milliseconds per file.
Used by `cargo bench --bench decode`. Exits 3 when the module is missing."""
import statistics
import sys
import time

try:
    import OpenEXR
except ImportError:
    sys.exit(3)

rounds = int(sys.argv[1])
files = sys.argv[2:]
OpenEXR.set_global_thread_count(0)
times = []
for _ in range(rounds):
    for f in files:
        t = time.perf_counter()
        with OpenEXR.File(f, separate_channels=True, num_threads=0) as exr:
            # The constructor decodes every channel into numpy arrays.
            assert all(c.pixels.size for c in exr.channels().values())
        times.append((time.perf_counter() - t) * 1e3)
print(f"{statistics.median(times):.3f}")
