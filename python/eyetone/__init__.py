"""eyetone: tone maps HDR frame sequences the way a human eye sees them over time.

Ward Larson, Rushmeier & Piatko 1997 histogram adjustment with veiling
glare, scotopic colour loss and acuity loss, driven by temporal models of
eye adaptation. The same library as the `eyetone` command line, and the
same bytes:

    import eyetone
    report = eyetone.map("shot/beauty.####.exr", "out/f.####.png", adaptation="krawczyk05")
    metrics = eyetone.check("out/f.####.png", input="shot/beauty.####.exr", report=report)

Options are the command line's flags as keyword arguments (`ld_max=300`
for `--ld-max 300`), taking the values the flags take. Errors are
exceptions: `InputError` (a file or frame; the message names it),
`OptionError` (with `setting`, `valid` and `value`), `FlickerError` (from
`check`, with `frame` and `failures`). `KeyboardInterrupt` stops a long
`map` between frames: every frame written is whole, and `resume=True`
continues.
"""

from __future__ import annotations

import json
import os
import struct
import tempfile
import zlib
from typing import Any, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _eyetone
from ._eyetone import OUTPUT_VERSION, EyetoneError, FlickerError, InputError, OptionError

__all__ = [
    "map",
    "Mapper",
    "read",
    "flicker",
    "check",
    "Report",
    "Metrics",
    "EyetoneError",
    "InputError",
    "OptionError",
    "FlickerError",
    "OUTPUT_VERSION",
    "MAP_OPTIONS",
]

#: Every keyword argument `map` takes (the command line's flags).
MAP_OPTIONS: Tuple[str, ...] = tuple(_eyetone.MAP_OPTIONS)

PathLike = Union[str, "os.PathLike[str]"]


class Report(dict):
    """A run's report: the JSON that `eyetone map --report` writes, as a dict.

    `report["frames"]` holds one entry per frame (statistics, the eye's
    state, the tone curve, each effect and why it ran). The shortcuts below
    read the most used fields.
    """

    @property
    def frames(self) -> list:
        """One dict per frame, in order."""
        return self["frames"]

    @property
    def cuts(self) -> list:
        """Frame numbers that start a shot."""
        return self.get("cuts", [])

    def save(self, path: PathLike) -> None:
        """Writes the report as `--report` does."""
        with open(path, "w") as f:
            json.dump(self, f)


class Metrics(dict):
    """Flicker metrics: the JSON that `eyetone flicker --json` writes, as a dict.

    `metrics["shots"]` holds each shot's GBF_hf, GBF_jump, M2, M3 and M4 with
    their worst frames; `metrics["frames"]` the per-frame measures. The
    numbers are the command line's.
    """

    @property
    def shots(self) -> list:
        """One dict per shot."""
        return self["shots"]

    def worst(self, key: str) -> Optional[float]:
        """The largest value of metric `key` (`"gbf_hf"`, `"m2"`, …) over the shots."""
        values = [s[key] for s in self["shots"] if s.get(key) is not None]
        return max(values) if values else None

    def markdown(self) -> str:
        """The metrics as the command line's table."""
        return _eyetone.markdown_table(json.dumps(self))


def map(input: PathLike, output: PathLike, **options: Any) -> Report:
    """Tone maps a frame sequence to numbered PNGs, as `eyetone map` does.

    `input` is a pattern (`shot/f.####.exr`, `shot/f.%04d.exr`), a folder or
    a file; `output` a pattern or a file. Options are `eyetone map`'s flags
    as keyword arguments: `adaptation="krawczyk05"`, `glare="on"`, `fov=60`,
    `frames=(1, 48)` or `"1-48"`, `bit_depth=16`, `report="run.json"`,
    `resume=True`, `progress=True` (a line on stderr; off by default)…
    `MAP_OPTIONS` lists them all. Returns the run's report. Frames are
    decoded, rendered and encoded with the GIL released.
    """
    return Report(json.loads(_eyetone.map(os.fspath(input), os.fspath(output), **options)))


class Mapper:
    """Frames a pipeline holds in memory, mapped one at a time.

    Each `push` is what `map` does to one frame: frames pushed in order give
    the bytes `eyetone map` writes for the same frames saved as EXRs. Frames
    are numpy float32 arrays, H x W x 3 or x 4 (premultiplied alpha), in
    cd/m² (or in units of `nits_per_unit` cd/m²), Rec.709 unless
    `input_space` says otherwise. `fps` sets the time between frames.
    Options are `map`'s per-frame ones (`adaptation`, `glare`, `display`,
    `bit_depth`, …). Shot pooling and pre-roll need the whole shot, so they
    are refused here.
    """

    def __init__(self, fps: float = 24, **options: Any) -> None:
        self._m = _eyetone._Mapper(float(fps), **options)

    def push(self, frame: np.ndarray) -> Tuple[np.ndarray, dict]:
        """Maps the next frame; returns its display codes (uint8, or uint16
        for 16-bit output; H x W x 3, or x 4 with alpha) and its report entry.
        A C-contiguous float32 array is read in place; another dtype raises
        TypeError, a non-contiguous array or a wrong shape ValueError."""
        codes, report = self._m.push(frame)
        return codes, json.loads(report)

    @property
    def pushed(self) -> int:
        """Frames pushed so far."""
        return self._m.pushed

    def state(self) -> dict:
        """The eye's state after the frames pushed so far: plain JSON data
        that `Mapper.resume` takes, here or in another process."""
        return json.loads(self._m.state())

    @classmethod
    def resume(cls, state: Union[Mapping[str, Any], str]) -> "Mapper":
        """A mapper that continues from `state` (from `Mapper.state`): its
        next push gives the bytes an uninterrupted mapper gives."""
        m = cls.__new__(cls)
        m._m = _eyetone._Mapper.resume(state if isinstance(state, str) else json.dumps(state))
        return m


def read(
    path: PathLike,
    *,
    nits_per_unit: Optional[float] = None,
    layer: Optional[str] = None,
    alpha: str = "keep",
    input_space: Optional[str] = None,
    white_balance: str = "bradford",
) -> Tuple[np.ndarray, dict]:
    """Reads one EXR or Radiance frame as eyetone reads it: float32 cd/m²
    in linear Rec.709 (H x W x 3, or x 4 with alpha), and what was learnt
    (`calibration`, `fps`, `bad_pixels`, …). The options are `map`'s."""
    arr, info = _eyetone.read(
        os.fspath(path),
        nits_per_unit=nits_per_unit,
        layer=layer,
        alpha=alpha,
        input_space=input_space,
        white_balance=white_balance,
    )
    return arr, json.loads(info)


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def _write_png(path: str, codes: np.ndarray) -> None:
    """An sRGB PNG of uint8 or uint16 codes, H x W x 3 or 4."""
    if codes.ndim != 3 or codes.shape[2] not in (3, 4) or codes.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"a frame to measure must be uint8 or uint16, H x W x 3 or 4; got {codes.dtype} {codes.shape}")
    h, w, c = codes.shape
    depth = 8 if codes.dtype == np.uint8 else 16
    rows = codes.astype(">u2").tobytes() if depth == 16 else np.ascontiguousarray(codes).tobytes()
    stride = w * c * depth // 8
    raw = b"".join(b"\0" + rows[y * stride : (y + 1) * stride] for y in range(h))
    colour_type = 2 if c == 3 else 6
    head = struct.pack(">IIBBBBB", w, h, depth, colour_type, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", head) + _png_chunk(b"sRGB", b"\0"))
        f.write(_png_chunk(b"IDAT", zlib.compress(raw, 1)) + _png_chunk(b"IEND", b""))


def _report_json(report: Union[None, PathLike, Mapping[str, Any]]) -> Optional[str]:
    if report is None:
        return None
    if isinstance(report, Mapping):
        return json.dumps(report)
    with open(report) as f:
        return f.read()


def _measure(frames_or_pattern, input, report, fps, cuts, frames) -> Tuple[Metrics, str]:
    args = dict(
        input=None if input is None else os.fspath(input),
        report=_report_json(report),
        fps=fps,
        cuts=None if cuts is None else list(cuts),
        frames=None if frames is None else tuple(frames),
    )
    if isinstance(frames_or_pattern, (str, os.PathLike)):
        output = os.fspath(frames_or_pattern)
        return Metrics(json.loads(_eyetone.flicker(output, **args))), output
    with tempfile.TemporaryDirectory(prefix="eyetone-frames-") as d:
        for i, codes in enumerate(frames_or_pattern):
            _write_png(os.path.join(d, f"f.{i + 1:05d}.png"), np.asarray(codes))
        pattern = os.path.join(d, "f.#####.png")
        return Metrics(json.loads(_eyetone.flicker(pattern, **args))), "the frames given"


def flicker(
    frames_or_pattern: Union[PathLike, Iterable[np.ndarray]],
    input: Optional[PathLike] = None,
    report: Union[None, PathLike, Mapping[str, Any]] = None,
    *,
    fps: Optional[float] = None,
    cuts: Optional[Sequence[int]] = None,
    frames: Optional[Tuple[int, int]] = None,
) -> Metrics:
    """Measures the flicker of tone-mapped frames, as `eyetone flicker` does.

    `frames_or_pattern` is an output pattern (`out/f.####.png`) or display
    frames in memory (uint8 or uint16 arrays, as `Mapper.push` gives).
    `input` is the HDR sequence they came from (it decides which pixels held
    still); `report` the run's report (a `Report`, a dict or a path), which
    gives the tone curves, the cuts and the eye. The numbers are the CLI's.
    """
    return _measure(frames_or_pattern, input, report, fps, cuts, frames)[0]


def check(
    frames_or_pattern: Union[PathLike, Iterable[np.ndarray]],
    input: Optional[PathLike] = None,
    report: Union[None, PathLike, Mapping[str, Any]] = None,
    *,
    max_gbf_hf: float = 0.5,
    max_gbf_jump: float = 1.0,
    max_reversals: float = 0.0,
    max_m4: float = 1.0,
    max_m2: float = 0.5,
    fps: Optional[float] = None,
    cuts: Optional[Sequence[int]] = None,
    frames: Optional[Tuple[int, int]] = None,
) -> Metrics:
    """`flicker`, then raises `FlickerError` if a limit is exceeded, as
    `eyetone check` exits 1. The error names the worst frame (`frame`) and
    lists the limits exceeded (`failures`); `metrics` holds the numbers.
    The limits default to the command line's."""
    metrics, name = _measure(frames_or_pattern, input, report, fps, cuts, frames)
    failed = _eyetone.failures(
        json.dumps(metrics),
        max_gbf_hf=max_gbf_hf,
        max_gbf_jump=max_gbf_jump,
        max_reversals=max_reversals,
        max_m4=max_m4,
        max_m2=max_m2,
    )
    if failed:
        err = FlickerError(f"check failed: {name}: " + "; ".join(text for text, _ in failed))
        err.frame = next((f for _, f in failed if f is not None), None)
        err.failures = [text for text, _ in failed]
        err.metrics = metrics
        raise err
    return metrics
