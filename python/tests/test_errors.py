"""Errors are exceptions that name what went wrong, never a panic or an exit;
arrays of the wrong kind are refused clearly; `check` fails on injected flicker."""

import numpy as np
import pytest

import eyetone
from conftest import sequence


def test_input_error_names_the_file_and_frame(tmp_path):
    bad = tmp_path / "f.0001.exr"
    bad.write_bytes(b"not an exr at all")
    with pytest.raises(eyetone.InputError) as e:
        eyetone.map(tmp_path / "f.####.exr", tmp_path / "out/f.####.png")
    assert "f.0001.exr" in str(e.value) and "frame 1" in str(e.value)
    with pytest.raises(eyetone.InputError, match="no files match"):
        eyetone.map(tmp_path / "none.####.exr", tmp_path / "out/g.####.png")


def test_option_error_carries_the_setting_and_its_range(tmp_path):
    with pytest.raises(eyetone.OptionError) as e:
        eyetone.map(sequence("blink"), tmp_path / "f.####.png", fov=-5)
    assert (e.value.setting, e.value.value) == ("fov", -5)
    assert "(0, 180)" in e.value.valid and "fov must be in (0, 180)" in str(e.value)
    with pytest.raises(eyetone.OptionError) as e:
        eyetone.Mapper(adaptation="sideways")
    assert e.value.setting == "adaptation" and "krawczyk05" in e.value.valid
    with pytest.raises(eyetone.OptionError, match="whole shot"):
        eyetone.Mapper(adaptation="shot")
    with pytest.raises(TypeError, match="unexpected keyword argument .speed."):
        eyetone.map(sequence("blink"), tmp_path / "f.####.png", speed=2)
    assert issubclass(eyetone.OptionError, eyetone.EyetoneError)


def test_arrays_of_the_wrong_kind_are_refused_clearly():
    m = eyetone.Mapper()
    frame = np.full((36, 64, 3), 20.0, np.float32)
    with pytest.raises(TypeError, match="float32"):
        m.push(frame.astype(np.float64))
    with pytest.raises(ValueError, match="C-contiguous"):
        m.push(np.full((36, 128, 3), 20.0, np.float32)[:, ::2])
    with pytest.raises(ValueError, match="H x W x 3"):
        m.push(np.full((36, 64), 20.0, np.float32))
    with pytest.raises(TypeError):
        m.push([[1.0, 2.0, 3.0]])
    assert m.pushed == 0
    codes, _ = m.push(frame)
    assert codes.shape == (36, 64, 3) and codes.dtype == np.uint8
    with pytest.raises(eyetone.InputError, match="64 x 36"):
        m.push(np.full((10, 10, 3), 20.0, np.float32))


def shift_lstar(codes: np.ndarray, dl: float) -> np.ndarray:
    """The frame made `dl` L* lighter (through sRGB and L*)."""
    v = codes.astype(np.float64) / 255.0
    lin = np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
    y = lin @ np.array([0.2126, 0.7152, 0.0722])
    lstar = np.where(y > 0.008856, 116 * np.cbrt(y) - 16, 903.3 * y)
    y2 = np.clip(((np.clip(lstar + dl, 0, 100) + 16) / 116) ** 3, 0, 1)
    k = np.where(y > 0, y2 / np.maximum(y, 1e-12), 1.0)[..., None]
    lin = np.clip(lin * k, 0, 1)
    out = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    return np.round(out * 255).astype(np.uint8)


def test_check_passes_the_mapped_shot_and_fails_injected_flicker_naming_the_frame(tmp_path):
    report = eyetone.map(sequence("lights-on"), tmp_path / "f.%04d.png")
    out = str(tmp_path / "f.%04d.png")
    ok = eyetone.check(out, input=sequence("lights-on"), report=report)
    assert ok.worst("gbf_jump") <= 1.0
    # The same frames in memory, with ±2 L* on alternate frames of the static stretch.
    m = eyetone.Mapper()
    frames = [m.push(eyetone.read(sequence("lights-on") % (t + 1))[0])[0] for t in range(72)]
    for t in range(49, 60):
        frames[t] = shift_lstar(frames[t], 2.0 if t % 2 else -2.0)
    with pytest.raises(eyetone.FlickerError) as e:
        eyetone.check(frames, input=sequence("lights-on"), report=report)
    assert e.value.frame is not None and 50 <= e.value.frame <= 60, e.value
    assert "GBF_jump" in str(e.value) and f"frame {e.value.frame}" in str(e.value)
    assert e.value.metrics.worst("gbf_jump") > 1.0
