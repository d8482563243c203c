"""A long `map` from Python: the GIL is released while it works, Ctrl-C
stops it cleanly (whole PNGs only) and `resume=True` continues to the
bytes of an uninterrupted run; the option names are the command line's."""

import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np

import eyetone
from conftest import ROOT, pngs, read_png, run_cli, sequence


def test_the_keywords_are_the_clis_flags(cli):
    help_text = run_cli(cli, "map", "--help").stdout
    flags = set(re.findall(r"--([a-z][a-z0-9-]+)", help_text)) - {"help", "output", "quiet"}
    keywords = {k.replace("_", "-") for k in eyetone.MAP_OPTIONS} - {"progress"}
    assert flags == keywords, f"only the CLI: {flags - keywords}; only Python: {keywords - flags}"


def test_map_releases_the_gil(tmp_path):
    ticks = 0
    done = threading.Event()

    def run():
        eyetone.map(sequence("noisy-static"), tmp_path / "f.####.png", threads=1, png_compression="high")
        done.set()

    t = threading.Thread(target=run)
    t0 = time.perf_counter()
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    took_ms = (time.perf_counter() - t0) * 1e3
    # Held, the GIL would keep this loop waiting until `map` returned: a
    # tick or two. Released, it ticks about once a millisecond throughout.
    assert ticks > 0.3 * took_ms and ticks > 20, (ticks, took_ms)


def test_ctrl_c_stops_cleanly_and_resume_continues(tmp_path, cli):
    whole = tmp_path / "whole"
    assert run_cli(cli, "map", sequence("noisy-static"), "-o", str(whole / "f.%04d.png"), "-q").returncode == 0
    out = tmp_path / "part"
    code = (
        "import eyetone, sys; eyetone.map(sys.argv[1], sys.argv[2], threads=1, png_compression='high')"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code, sequence("noisy-static"), str(out / "f.%04d.png")],
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.time()
    while time.time() - t0 < 60 and not (out.exists() and len(pngs(out)) >= 5):
        time.sleep(0.005)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode != 0 and "KeyboardInterrupt" in err, err
    assert "panicked" not in err, err
    written = pngs(out)
    assert 5 <= len(written) < 48, len(written)
    for p in written:
        read_png(p)  # whole: every one decodes
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    eyetone.map(sequence("noisy-static"), out / "f.%04d.png", resume=True, png_compression="high")
    a, b = pngs(out), pngs(whole)
    assert len(a) == 48
    for x, y in zip(a, b):
        assert read_png(x).tobytes() == read_png(y).tobytes(), f"{x.name} differs after resume"


def test_map_options_the_readme_names_take_effect(tmp_path, capfd):
    # `frames` as a tuple maps only those; `report` writes the run's report;
    # `progress` draws its line on stderr, and nothing is drawn without it.
    r = eyetone.map(sequence("blink"), tmp_path / "a/f.%04d.png", frames=(3, 7), report=tmp_path / "r.json")
    assert [f["frame"] for f in r.frames] == [3, 4, 5, 6, 7]
    assert [p.name for p in pngs(tmp_path / "a")] == [f"f.{n:04d}.png" for n in range(3, 8)]
    assert eyetone.Report(__import__("json").loads((tmp_path / "r.json").read_text())).frames == r.frames
    assert "frames" not in capfd.readouterr().err
    eyetone.map(sequence("blink"), tmp_path / "b/f.%04d.png", frames="1-4", progress=True)
    assert "4/4 frames" in capfd.readouterr().err


def test_a_mappers_nits_per_unit_scales_its_frames():
    # Frames in units of 2 cd/m², halved, are the same light as the frames in cd/m².
    frame = eyetone.read(sequence("lights-off") % 1)[0]
    a = eyetone.Mapper().push(frame)[0]
    b = eyetone.Mapper(nits_per_unit=2).push(np.ascontiguousarray(frame / 2))[0]
    c = eyetone.Mapper().push(np.ascontiguousarray(frame / 2))[0]
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c), "ignoring nits_per_unit would show half the light"
