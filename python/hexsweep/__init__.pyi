"""Type stubs of the hexsweep Python package (see help(hexsweep.run))."""

import os
from typing import (Any, Callable, Dict, Iterator, List, Literal, Mapping, Optional, Sequence, Tuple, TypedDict,
                    Union, overload)
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pandas as pd
import xarray as xr
from matplotlib.axes import Axes

_Path = Union[str, "os.PathLike[str]"]
_Scalar = Union[float, int, str]
_Column = Union[_Scalar, Sequence[_Scalar], npt.NDArray[Any]]
#: A dict of config key -> 1-D array or scalar, or a DataFrame.
_Points = Union[Mapping[str, _Column], pd.DataFrame]
#: A TOML file, a dict of dotted-key overrides, a dict of the file's tables
#: (``{"sim": {...}, "sweep": {"axes": {...}}}``), a Config, or None.
_ConfigLike = Union[_Path, Mapping[str, Any], "Config", None]
#: The result of run/sweep: a DataFrame (a dict of arrays without pandas).
_Frame = Union[pd.DataFrame, Dict[str, npt.NDArray[Any]]]
#: The result of traces: an xarray.Dataset (a dict of arrays without xarray).
_Traces = Union[xr.Dataset, Dict[str, npt.NDArray[Any]]]
_Json = Union[None, bool, int, float, str, List["_Json"], Dict[str, "_Json"]]
#: The values ``backend=`` takes (as the CLI's ``--backend``).
Backend = Literal["auto", "cpu", "gpu", "reference"]
#: The GPU engine's arithmetic.
Precision = Literal["f32", "f64"]
#: The format of a sweep folder's results table (``sweep(..., output_format=...)``).
OutputFormat = Literal["csv", "parquet"]

__version__: str
INDEX_NAMES: Tuple[str, ...]
STATUSES: Tuple[str, str, str]
EVIDENCE_COLUMNS: Tuple[str, ...]
ACCURACIES: Tuple[str, str, str]
TRACE_UNITS: Dict[str, str]
TRACE_COLUMNS: Tuple[str, ...]
LEG_QUANTITIES: Tuple[str, ...]

class _IndexUnit(NamedTuple):
    symbol: str
    unit: str

#: Each index's symbol and unit, in INDEX_NAMES order.
INDEX_UNITS: Dict[str, _IndexUnit]
PROGRESS_AFTER_S: float
DEFAULT_VERIFY: int
STEP_CHECK_SAMPLES: int

class ConfigError(ValueError):
    """A bad config, key, value, argument or count: the message names it (and the row by its position)."""

class IntegrityError(RuntimeError):
    """An output folder in use, or holding a foreign or corrupt output."""

class Config:
    def __init__(self, path: Optional[_Path] = ...) -> None: ...
    @classmethod
    def load(cls, path: _Path) -> "Config": ...
    @classmethod
    def from_toml(cls, text: str, file: str = ...) -> "Config": ...
    @classmethod
    def from_dict(cls, tables: Mapping[str, Any]) -> "Config": ...
    def with_(self, overrides: Optional[Mapping[str, _Scalar]] = ..., /, **kw: _Scalar) -> "Config": ...
    def validate(self) -> "Config": ...
    def to_dict(self) -> Dict[str, Union[float, str]]: ...
    def __getitem__(self, key: str) -> Union[float, str]: ...
    @property
    def file(self) -> Optional[str]: ...
    def overrides(self) -> Dict[str, Union[float, str]]: ...

class Attrs(TypedDict, total=False):
    """``df.attrs`` of a run: a small flat summary."""

    backend: str
    engine: str
    precision: str
    dt: Optional[float]
    dt_min: Optional[float]
    dt_max: Optional[float]
    instances: int
    ok: int
    diverged: int
    fallen: int
    within_rtol: int
    needs_finer_step: int
    erratic: int
    pairs: int
    pairs_within_rtol: int
    step_check_converged: Optional[bool]
    verify_within_tolerance: Optional[bool]
    warnings: int
    wall_s: float
    compute_wall_s: float
    setup_s: float
    engine_choice: str
    instance_steps: int
    instance_steps_per_s: float
    step_ladder: Optional[str]
    config: Dict[str, Union[float, str]]
    config_file: Optional[str]
    version: str
    out: str
    already_complete: bool
    manifest: Dict[str, _Json]

def run(
    points: _Points,
    config: _ConfigLike = ...,
    *,
    backend: Backend = ...,
    precision: Precision = ...,
    dt: Union[float, str, None] = ...,
    threads: Optional[int] = ...,
    progress: Optional[bool] = ...,
    step_check: bool = ...,
    verify: int = ...,
    full_record: bool = ...,
    passthrough: Optional[Sequence[Any]] = ...,
) -> _Frame: ...
@overload
def sweep(
    config: _ConfigLike,
    out: Optional[_Path] = ...,
    *,
    points: Optional[_Path] = ...,
    backend: Backend = ...,
    precision: Precision = ...,
    dt: Union[float, str, None] = ...,
    threads: Optional[int] = ...,
    progress: Optional[bool] = ...,
    force: bool = ...,
    resume: bool = ...,
    step_check: bool = ...,
    chunk: Optional[int] = ...,
    verify: int = ...,
    full_record: bool = ...,
    frame: Literal[True] = ...,
    output_format: Optional[OutputFormat] = ...,
) -> _Frame: ...
@overload
def sweep(
    config: _ConfigLike,
    out: _Path,
    *,
    points: Optional[_Path] = ...,
    backend: Backend = ...,
    precision: Precision = ...,
    dt: Union[float, str, None] = ...,
    threads: Optional[int] = ...,
    progress: Optional[bool] = ...,
    force: bool = ...,
    resume: bool = ...,
    step_check: bool = ...,
    chunk: Optional[int] = ...,
    verify: int = ...,
    full_record: bool = ...,
    frame: Literal[False],
    output_format: Optional[OutputFormat] = ...,
) -> Attrs: ...
def load(dir: _Path, *, full_record: bool = ...) -> pd.DataFrame: ...
def iter_chunks(dir: _Path, rows: Optional[int] = ...) -> Iterator[pd.DataFrame]: ...
def simulate(
    config: _ConfigLike = ..., *, trace_every: Optional[int] = ..., **overrides: _Scalar
) -> Dict[str, Union[float, str, None, pd.DataFrame, Dict[str, npt.NDArray[np.float64]]]]: ...
def traces(
    points: _Points,
    config: _ConfigLike = ...,
    *,
    every: int = ...,
    columns: Optional[Sequence[str]] = ...,
    backend: Backend = ...,
    precision: Precision = ...,
    threads: Optional[int] = ...,
    dt: Union[float, str, None] = ...,
    passthrough: Optional[Sequence[Any]] = ...,
) -> _Traces: ...
class Estimate(TypedDict):
    instances: int
    instance_steps_least: int
    instance_steps_most: int
    instance_steps_per_s: float
    seconds_least: float
    seconds_most: float
    engine: str
    engine_choice: str
    setup_s: float

def estimate(
    points: Optional[_Points] = ...,
    config: _ConfigLike = ...,
    *,
    backend: Backend = ...,
    precision: Precision = ...,
    dt: Union[float, str, None] = ...,
    threads: Optional[int] = ...,
    step_check: bool = ...,
    passthrough: Optional[Sequence[Any]] = ...,
) -> Estimate: ...
def keys() -> Union[pd.DataFrame, List[Dict[str, Union[str, float]]]]: ...
def backends() -> List[Dict[str, Union[str, int, bool, None]]]: ...

class HexsweepWarning(UserWarning):
    """A warning of hexsweep: one text per kind; the variable parts in
    ``detail`` (the CLI's line) and ``kind``."""
    kind: Optional[str]
    detail: str
    def __init__(self, message: str, kind: Optional[str] = ..., detail: Optional[str] = ...) -> None: ...

class StabilityWarning(HexsweepWarning):
    """``sim.dt`` is above some instance's explicit stability limit."""

class NotConvergedWarning(HexsweepWarning):
    """Rows not within ``sim.rtol``, or a step check that did not converge."""

class UnreliableWarning(HexsweepWarning):
    """Indices that are not to be trusted."""

class F32VerifyWarning(HexsweepWarning):
    """The f32 spot checks differ from f64 beyond their tolerance."""

def last_run() -> Optional[Dict[str, _Json]]: ...

class Simulator:
    config: Config
    step_check: bool
    verify: int
    def __init__(
        self,
        config: _ConfigLike = ...,
        *,
        backend: Backend = ...,
        precision: Precision = ...,
        threads: Optional[int] = ...,
        step_check: bool = ...,
        verify: int = ...,
    ) -> None: ...
    @property
    def backend(self) -> str: ...
    @property
    def setup_s(self) -> float: ...
    @property
    def chosen(self) -> str: ...
    def estimate(
        self,
        points: Optional[_Points] = ...,
        config: _ConfigLike = ...,
        *,
        dt: Union[float, str, None] = ...,
        passthrough: Optional[Sequence[Any]] = ...,
    ) -> Estimate: ...
    def run(
        self,
        points: _Points,
        config: _ConfigLike = ...,
        *,
        dt: Union[float, str, None] = ...,
        progress: Optional[bool] = ...,
        step_check: Optional[bool] = ...,
        verify: Optional[int] = ...,
        full_record: bool = ...,
        passthrough: Optional[Sequence[Any]] = ...,
    ) -> _Frame: ...
    @overload
    def sweep(
        self,
        config: _ConfigLike = ...,
        out: Optional[_Path] = ...,
        *,
        points: Optional[_Path] = ...,
        dt: Union[float, str, None] = ...,
        progress: Optional[bool] = ...,
        force: bool = ...,
        resume: bool = ...,
        step_check: Optional[bool] = ...,
        chunk: Optional[int] = ...,
        verify: Optional[int] = ...,
        full_record: bool = ...,
        frame: Literal[True] = ...,
        output_format: Optional[OutputFormat] = ...,
    ) -> _Frame: ...
    @overload
    def sweep(
        self,
        config: _ConfigLike,
        out: _Path,
        *,
        points: Optional[_Path] = ...,
        dt: Union[float, str, None] = ...,
        progress: Optional[bool] = ...,
        force: bool = ...,
        resume: bool = ...,
        step_check: Optional[bool] = ...,
        chunk: Optional[int] = ...,
        verify: Optional[int] = ...,
        full_record: bool = ...,
        frame: Literal[False],
        output_format: Optional[OutputFormat] = ...,
    ) -> Attrs: ...
    def simulate(
        self, config: _ConfigLike = ..., *, trace_every: Optional[int] = ..., **overrides: _Scalar
    ) -> Dict[str, Union[float, str, None, pd.DataFrame, Dict[str, npt.NDArray[np.float64]]]]: ...
    def traces(
        self,
        points: _Points,
        config: _ConfigLike = ...,
        *,
        every: int = ...,
        columns: Optional[Sequence[str]] = ...,
        dt: Union[float, str, None] = ...,
        passthrough: Optional[Sequence[Any]] = ...,
    ) -> _Traces: ...

def grid(
    axes: Mapping[str, Union[Sequence[float], Sequence[str], npt.NDArray[Any], Mapping[str, Union[float, int, str]]]]
) -> Dict[str, npt.NDArray[Any]]: ...
def to_xarray(
    df: pd.DataFrame, dims: Union[str, Sequence[str]]
) -> Union[xr.Dataset, Dict[str, npt.NDArray[Any]]]: ...
def plot(
    df: _Frame,
    x: str,
    index: str,
    *,
    ax: Optional[Axes] = ...,
    hue: Optional[str] = ...,
    y: Optional[str] = ...,
    logx: Optional[bool] = ...,
    logy: Optional[bool] = ...,
) -> Axes: ...


class Server:
    folder: str
    @property
    def url(self) -> str: ...
    @property
    def running(self) -> bool: ...
    def stop(self) -> None: ...
    def __enter__(self) -> Server: ...
    def __exit__(self, *exc: Any) -> None: ...
    def _repr_html_(self) -> str: ...

def serve(source: Union[_Path, Any], *, port: int = ..., host: Optional[str] = ...) -> Server: ...
