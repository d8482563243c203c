"""Type stubs of eyetone's Python module (see the module's docstrings)."""

import os
from typing import Any, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

PathLike = Union[str, os.PathLike[str]]

OUTPUT_VERSION: int
MAP_OPTIONS: Tuple[str, ...]

class EyetoneError(Exception): ...
class InputError(EyetoneError): ...

class OptionError(EyetoneError):
    setting: str
    valid: str
    value: Any

class FlickerError(EyetoneError):
    frame: Optional[int]
    failures: list[str]
    metrics: "Metrics"

class Report(dict[str, Any]):
    @property
    def frames(self) -> list[dict[str, Any]]: ...
    @property
    def cuts(self) -> list[int]: ...
    def save(self, path: PathLike) -> None: ...

class Metrics(dict[str, Any]):
    @property
    def shots(self) -> list[dict[str, Any]]: ...
    def worst(self, key: str) -> Optional[float]: ...
    def markdown(self) -> str: ...

def map(input: PathLike, output: PathLike, **options: Any) -> Report: ...

class Mapper:
    def __init__(self, fps: float = 24, **options: Any) -> None: ...
    def push(self, frame: np.ndarray) -> Tuple[np.ndarray, dict[str, Any]]: ...
    @property
    def pushed(self) -> int: ...
    def state(self) -> dict[str, Any]: ...
    @classmethod
    def resume(cls, state: Union[Mapping[str, Any], str]) -> "Mapper": ...

def read(
    path: PathLike,
    *,
    nits_per_unit: Optional[float] = None,
    layer: Optional[str] = None,
    alpha: str = "keep",
    input_space: Optional[str] = None,
    white_balance: str = "bradford",
) -> Tuple[np.ndarray, dict[str, Any]]: ...
def flicker(
    frames_or_pattern: Union[PathLike, Iterable[np.ndarray]],
    input: Optional[PathLike] = None,
    report: Union[None, PathLike, Mapping[str, Any]] = None,
    *,
    fps: Optional[float] = None,
    cuts: Optional[Sequence[int]] = None,
    frames: Optional[Tuple[int, int]] = None,
) -> Metrics: ...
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
) -> Metrics: ...
