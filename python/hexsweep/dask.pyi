"""Type stubs of hexsweep.dask (see help(hexsweep.dask.run))."""

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from . import Backend, Precision, _ConfigLike, _Frame, _Points

INSTALL: str
TASK_S: float
TASK_RATE: Dict[str, float]

class TaskError(RuntimeError):
    """A task that still failed after its retries (its rows, worker and exception named)."""

    task: int
    rows: Tuple[int, int]
    labels: Tuple[Any, Any]
    worker: Optional[str]
    error: str
    worker_traceback: str

def run(
    points: _Points,
    config: _ConfigLike = ...,
    *,
    client: Any = ...,
    backend: Backend = ...,
    precision: Precision = ...,
    dt: Union[float, str, None] = ...,
    threads: Optional[int] = ...,
    task_s: float = ...,
    rows_per_task: Optional[int] = ...,
    retries: int = ...,
    progress: Optional[bool] = ...,
    step_check: bool = ...,
    verify: int = ...,
    full_record: bool = ...,
    passthrough: Optional[Sequence[Any]] = ...,
) -> _Frame: ...
def plan(
    n: int, instance_steps: int, rate: float, *, task_s: float = ..., rows_per_task: Optional[int] = ...
) -> List[Tuple[int, int]]: ...
