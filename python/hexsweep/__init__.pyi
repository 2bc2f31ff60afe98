"""Type stubs of the hexsweep Python package (see help(hexsweep.run))."""

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

try:
    import pandas as pd
    _Frame = pd.DataFrame
except ImportError:  # pragma: no cover
    _Frame = Dict[str, Any]

_Path = Union[str, os.PathLike]
_Scalar = Union[float, int, str]
_Column = Union[_Scalar, Sequence[_Scalar], npt.ArrayLike]
_Points = Union[Mapping[str, _Column], "pd.DataFrame"]
_ConfigLike = Union[_Path, Mapping[str, _Scalar], "Config", None]

__version__: str
INDEX_NAMES: Tuple[str, ...]
STATUSES: Tuple[str, str, str]
EVIDENCE_COLUMNS: Tuple[str, str, str, str, str]
ACCURACIES: Tuple[str, str, str]
TRACE_UNITS: Dict[str, str]

class ConfigError(ValueError):
    """A bad config, key or value; the message is the CLI's one-line message."""

class IntegrityError(RuntimeError):
    """An output folder in use, or holding a foreign or corrupt output."""

class Config:
    def __init__(self, path: Optional[_Path] = ...) -> None: ...
    @classmethod
    def load(cls, path: _Path) -> "Config": ...
    @classmethod
    def from_toml(cls, text: str, file: str = ...) -> "Config": ...
    def with_(self, overrides: Optional[Mapping[str, _Scalar]] = ..., /, **kw: _Scalar) -> "Config": ...
    def validate(self) -> "Config": ...
    def to_dict(self) -> Dict[str, Union[float, str]]: ...
    def __getitem__(self, key: str) -> Union[float, str]: ...
    @property
    def file(self) -> Optional[str]: ...

def run(
    points: _Points,
    config: _ConfigLike = ...,
    *,
    backend: str = ...,
    precision: str = ...,
    dt: Union[float, str, None] = ...,
    threads: Optional[int] = ...,
    progress: Optional[bool] = ...,
    step_check: bool = ...,
) -> _Frame: ...
def sweep(
    config_path: _Path,
    out: Optional[_Path] = ...,
    *,
    points: Optional[_Path] = ...,
    backend: str = ...,
    precision: str = ...,
    dt: Union[float, str, None] = ...,
    threads: Optional[int] = ...,
    progress: Optional[bool] = ...,
    force: bool = ...,
    resume: bool = ...,
    step_check: bool = ...,
    chunk: Optional[int] = ...,
) -> _Frame: ...
def simulate(config: _ConfigLike = ..., *, trace_every: Optional[int] = ..., **overrides: _Scalar) -> Dict[str, Any]: ...
def keys() -> _Frame: ...
def backends() -> List[Dict[str, Any]]: ...

class HexsweepWarning(UserWarning):
    """A warning of hexsweep (the CLI prints the same text after ``warning:``)."""

class StabilityWarning(HexsweepWarning):
    """``sim.dt`` is above some instance's explicit stability limit."""

class NotConvergedWarning(HexsweepWarning):
    """Rows not within ``sim.rtol``, or a step check that did not converge."""

class UnreliableWarning(HexsweepWarning):
    """Indices that are not to be trusted."""

class F32VerifyWarning(HexsweepWarning):
    """The f32 spot checks differ from f64 beyond their tolerance."""

def last_run() -> Optional[Dict[str, Any]]: ...

class Simulator:
    config: Config
    step_check: bool
    def __init__(
        self,
        config: _ConfigLike = ...,
        *,
        backend: str = ...,
        precision: str = ...,
        threads: Optional[int] = ...,
        step_check: bool = ...,
    ) -> None: ...
    @property
    def backend(self) -> str: ...
    def run(
        self,
        points: _Points,
        config: _ConfigLike = ...,
        *,
        dt: Union[float, str, None] = ...,
        progress: Optional[bool] = ...,
        step_check: Optional[bool] = ...,
    ) -> _Frame: ...
    def sweep(self, config_path: _Path, out: Optional[_Path] = ..., **kw: Any) -> _Frame: ...
    def simulate(
        self, config: _ConfigLike = ..., *, trace_every: Optional[int] = ..., **overrides: _Scalar
    ) -> Dict[str, Any]: ...

PROGRESS_AFTER_S: float

def grid(axes: Mapping[str, Union[Sequence[_Scalar], npt.ArrayLike]]) -> Dict[str, np.ndarray]: ...
def to_xarray(df: Any, dims: Union[str, Sequence[str]]) -> Any: ...
