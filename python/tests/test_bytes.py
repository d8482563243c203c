"""The module writes the command line's bytes: `eyetone.map` and
`Mapper.push` against `eyetone map` on shipped sequences, three option sets."""

import json

import numpy as np
import pytest

import eyetone
from conftest import pngs, read_png, run_cli, sequence

OPTION_SETS = [
    ({}, []),
    ({"adaptation": "krawczyk05", "glare": "on"}, ["--adaptation", "krawczyk05", "--glare", "on"]),
    (
        {"adaptation": "ev-speed", "fov": 60, "bit_depth": 16, "display": "display-p3"},
        ["--adaptation", "ev-speed", "--fov", "60", "--bit-depth", "16", "--display", "display-p3"],
    ),
]


@pytest.mark.parametrize("kwargs,flags", OPTION_SETS)
def test_map_writes_the_clis_bytes(tmp_path, cli, kwargs, flags):
    done = run_cli(cli, "map", sequence("lights-on"), "-o", str(tmp_path / "cli/f.%04d.png"), "-q", *flags)
    assert done.returncode == 0, done.stderr
    report = eyetone.map(sequence("lights-on"), tmp_path / "py/f.%04d.png", **kwargs)
    a, b = pngs(tmp_path / "cli"), pngs(tmp_path / "py")
    assert len(a) == len(b) == 72 == len(report.frames)
    for x, y in zip(a, b):
        assert x.read_bytes() == y.read_bytes(), f"{y.name} differs from the CLI's ({kwargs})"


@pytest.mark.parametrize("kwargs,flags", OPTION_SETS)
def test_pushed_frames_are_the_clis_pixels(tmp_path, cli, kwargs, flags):
    name = "partial-lights-off"
    done = run_cli(cli, "map", sequence(name), "-o", str(tmp_path / "f.%04d.png"), "-q", *flags)
    assert done.returncode == 0, done.stderr
    want = [read_png(p) for p in pngs(tmp_path)]
    m = eyetone.Mapper(fps=24, **kwargs)
    for t, expected in enumerate(want):
        frame, _ = eyetone.read(sequence(name) % (t + 1))
        codes, report = m.push(frame)
        assert report["frame"] == t + 1
        assert codes.dtype == expected.dtype and codes.shape == expected.shape
        assert np.array_equal(codes, expected), f"frame {t + 1} differs from the CLI's ({kwargs})"


def test_a_mapper_state_carries_the_eye_across_a_restart():
    name = "lights-off"
    frames = [eyetone.read(sequence(name) % (t + 1))[0] for t in range(40)]
    whole = eyetone.Mapper(fps=24, adaptation="krawczyk05")
    want = [whole.push(f)[0] for f in frames]
    first = eyetone.Mapper(fps=24, adaptation="krawczyk05")
    got = [first.push(f)[0] for f in frames[:26]]
    state = json.loads(json.dumps(first.state()))  # through text, as to another process
    second = eyetone.Mapper.resume(state)
    assert second.pushed == 26
    got += [second.push(f)[0] for f in frames[26:]]
    for t, (a, b) in enumerate(zip(got, want)):
        assert np.array_equal(a, b), f"frame {t + 1} differs after resume"
    # The lights went off at frame 25: a fresh eye, adapted to the dark at
    # once, would show frame 27 otherwise.
    fresh = eyetone.Mapper(fps=24, adaptation="krawczyk05")
    assert not np.array_equal(fresh.push(frames[26])[0], want[26])
