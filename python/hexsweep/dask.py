"""hexsweep on a Dask cluster: :func:`run` splits the points into contiguous
tasks, runs them on the workers' own engines and returns one DataFrame,
bit-identical to :func:`hexsweep.run` on one machine (cpu and reference
backends).

    >>> from dask.distributed import Client
    >>> import numpy as np, hexsweep.dask
    >>> client = Client("tcp://scheduler:8786")
    >>> df = hexsweep.dask.run({"control.kf_low": np.linspace(0.2, 0.9, 20_000)},
    ...                        {"sim.dt": 1e-4}, client=client)

Dask is optional: ``import hexsweep`` never imports it, and :func:`run`
without it raises ImportError naming the pip command.

How it works. Every argument and every point is checked on the client,
by the library's own validation (the same :class:`~hexsweep.ConfigError`
as :func:`hexsweep.run`, the row by its position), before any task is
submitted; that check also counts the run's instance-steps. Each worker
makes its engine once (per worker, backend, precision and threads; by
default the worker's own thread count, shared by its concurrent tasks) and
keeps it warm. The rows are cut into contiguous tasks by the rule of the
CLI's shards (task K of T holds the rows ⌊K·n/T⌋ … ⌊(K+1)·n/T⌋ − 1), T
chosen so that each task has at least ``task_s`` seconds of work: the
instance-steps per row (from the check above; with ``sim.dt = "auto"``
those of the levels every row runs, a lower bound) over :data:`TASK_RATE`, a
deliberately high per-task rate of the workers' engine kind (a fast core;
so a task is at least ``task_s`` on any machine, longer on a slow one).
The results are gathered and assembled on the client in the original
order, with the original index and passed-through columns, by the same
code as :func:`hexsweep.run`. The step check of a fixed ``sim.dt`` (and
the f32 spot checks of an f32 engine) run as one more task, on the same
sampled rows as one machine would sample, so their verdicts are the same.
"""

from __future__ import annotations

import math
import threading
import time
import uuid
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import DEFAULT_VERIFY, STEP_CHECK_SAMPLES, __version__
from . import _dask_tasks as _tasks
from . import _native
from ._config import Config, ConfigLike, as_config, with_dt
from ._frame import RESULT_NAMES, frame, ordered
from ._native import ConfigError
from ._points import Points, count, flag, points_of
from ._progress import progress_callback

try:  # pandas is optional, as for hexsweep.run
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

__all__ = ["run", "plan", "TaskError", "TASK_S", "TASK_RATE", "INSTALL"]

#: The pip command that installs what :func:`run` needs.
INSTALL = 'pip install "dask[distributed]"'
#: The least work of a task, seconds (``task_s``'s default).
TASK_S = 0.1
#: Instance-steps per second of one task by engine kind, deliberately high
#: (one core of the cpu backend, f64x8 lanes with AVX-512, measures
#: 0.7e7 to 1.4e7 on the 2-core development machine; the f64 reference
#: about 2.6e5; a GPU its device's), so a task sized by it holds at least
#: ``task_s`` seconds of work on any machine (two to three times that
#: there). Not timed per call: the same points make the same tasks.
TASK_RATE = {"cpu": 2e7, "reference": 1e6, "gpu": 1e9}
_BACKENDS = ("auto", "cpu", "gpu", "reference")
_PRECISIONS = ("f32", "f64")

#: Test hook (None in use): ``{"task": K, "times": N, "log": PATH, "error":
#: "runtime" | "config"}`` makes the first N attempts of task K raise (each
#: attempt appends a line to PATH, a file every worker can reach).
_FAULT: Optional[Dict[str, Any]] = None


class TaskError(RuntimeError):
    """A task that still failed after its retries: the message names the
    task, its rows (positions from 0, as ``df.iloc``, and the index labels),
    the worker and the worker's exception; also as attributes ``task``,
    ``rows`` (start, stop), ``labels`` (first, last), ``worker``, ``error``
    (the exception's type and text) and ``worker_traceback``."""

    def __init__(self, message: str, task: int = -1, rows: Tuple[int, int] = (0, 0),
                 labels: Tuple[Any, Any] = (None, None), worker: Optional[str] = None,
                 error: str = "", worker_traceback: str = "") -> None:
        super().__init__(message, task, rows, labels, worker, error, worker_traceback)
        self.task, self.rows, self.labels, self.worker = task, rows, labels, worker
        self.error, self.worker_traceback = error, worker_traceback

    def __str__(self) -> str:
        return str(self.args[0])


def _distributed() -> Any:
    """The ``distributed`` module, or ImportError naming the pip command."""
    try:
        import distributed
    except ImportError as e:
        raise ImportError(f"hexsweep.dask needs Dask's distributed scheduler: {INSTALL}") from e
    return distributed


_VALIDATOR: Dict[str, Any] = {}
_VALIDATOR_LOCK = threading.Lock()


def _validate(cfg: Config, pts: Points) -> int:
    """Checks every point by the library's own validation, exactly as
    :func:`hexsweep.run` does (the same ConfigError, the row by its
    position), computing none of the run (the library's estimate, on a
    one-thread cpu engine of this process: its calibration takes some
    200 steps of at most 1024 rows); returns the least instance-steps of
    the run (with ``sim.dt = "auto"``: the levels every row runs)."""
    import json

    with _VALIDATOR_LOCK:
        e = _VALIDATOR.get("engine")
        if e is None:
            e = _VALIDATOR["engine"] = _native.NativeEngine("cpu", "f64", 1)
        said = _native.estimate(e, cfg._native, pts.keys, pts.columns, pts.n, 0)
    return int(json.loads(said)["instance_steps_least"])


def _names(backend: Any, precision: Any) -> Tuple[str, str]:
    """``backend`` and ``precision`` checked as the engine checks them
    (the same ConfigError), without making an engine here."""
    backend, precision = str(backend), str(precision)
    if backend not in _BACKENDS or precision not in _PRECISIONS:
        _native.NativeEngine(backend, precision, 1)  # raises, naming the argument
    return backend, precision


def _seconds(name: str, value: Any) -> float:
    """A positive, finite number of seconds, else a ConfigError naming it."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)) or float(value) <= 0:
        raise ConfigError(f"{name}={value!r}: expected seconds, a positive finite number")
    return float(value)


def _bounds(n: int, tasks: int) -> List[Tuple[int, int]]:
    """The rows of each task, by the rule of the CLI's shards."""
    return [(k * n // tasks, (k + 1) * n // tasks) for k in range(tasks)]


def plan(n: int, instance_steps: int, rate: float, *, task_s: float = TASK_S,
         rows_per_task: Optional[int] = None) -> List[Tuple[int, int]]:
    """The (start, stop) rows of each task: ``rows_per_task`` (at most that
    many rows a task, ⌈n / rows_per_task⌉ tasks), else as many tasks as hold
    at least ``task_s`` seconds of work each at ``rate`` instance-steps per
    second (one task when all of it is less)."""
    if rows_per_task is not None:
        return _bounds(n, max(1, -(-n // rows_per_task)))
    per_row = max(instance_steps / max(n, 1), 1.0)
    least = max(1, math.ceil(task_s * rate / per_row))
    return _bounds(n, max(1, n // least))


def _client_of(distributed: Any, client: Any) -> Any:
    """``client``, or the default client of this process."""
    if client is not None:
        if not isinstance(client, distributed.Client):
            raise ConfigError(f"client={client!r}: expected a dask.distributed.Client")
        return client
    try:
        return distributed.default_client()
    except ValueError:
        raise ConfigError(
            "client=None: no Dask client in this process: pass client=distributed.Client(...)"
        ) from None


def _workers(client: Any, backend: str, precision: str, threads: Optional[int]) -> Dict[str, Any]:
    """Each worker's engine, made (and kept) now: {address: (kind, f32,
    description)}. A worker that cannot make it is an error naming it."""
    found = client.run(_tasks.probe, backend, precision, threads, on_error="return")
    for address, r in found.items():
        if isinstance(r, BaseException):
            said = f"backend={backend!r}, precision={precision!r}, threads={threads!r} on worker {address}: {r}"
            raise (ConfigError(said) if isinstance(r, ConfigError) else RuntimeError(said)) from r
    return found


def _rate(found: Dict[str, Any], backend: str) -> float:
    """The per-task rate of the fastest engine kind the workers have (the
    backend's own with no worker yet; ``auto``: a GPU's)."""
    kinds = {r[0] for r in found.values()} or {"gpu" if backend == "auto" else backend}
    return max(TASK_RATE.get(k, TASK_RATE["gpu"]) for k in kinds)


class _Job:
    """A call's validated arguments, its points and its instance-steps."""

    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)


def _job(points: Any, config: ConfigLike, *, dt: Any, backend: Any, precision: Any, threads: Any,
         task_s: Any, rows_per_task: Any, retries: Any, progress: Any, step_check: Any, verify: Any,
         full_record: Any, passthrough: Any) -> _Job:
    """Every argument and every point checked (as :func:`hexsweep.run`
    checks them, the same ConfigError), before anything is submitted."""
    backend, precision = _names(backend, precision)
    threads = count("threads", threads, of="threads", none="each worker's own thread count")
    job = _Job(
        backend=backend, precision=precision, threads=threads,
        step_check=flag("step_check", step_check), full_record=flag("full_record", full_record),
        progress=flag("progress", progress, none="only in a terminal or notebook, after a while"),
        verify=count("verify", verify, of="spot checks", minimum=0),
        retries=count("retries", retries, of="retries of a failed task", minimum=0),
        task_s=_seconds("task_s", task_s),
        rows_per_task=count("rows_per_task", rows_per_task, of="rows", none="from task_s"),
    )
    job.cfg = with_dt(as_config(config), dt)
    job.pts = points_of(points, _pd, RESULT_NAMES, passthrough)
    job.steps = _validate(job.cfg, job.pts)
    job.config = job.cfg.to_dict()
    job.auto = job.config.get("sim.dt") == "auto"
    return job


def _submit(client: Any, job: _Job, bounds: List[Tuple[int, int]]) -> Tuple[List[Any], Any]:
    """The tasks (one per row range) and the check task (None without
    checks), submitted with ``job.retries`` retries each."""
    token = uuid.uuid4().hex[:10]
    opts = (job.config, job.backend, job.precision, job.threads)
    keys = job.pts.keys
    tasks = [
        client.submit(_tasks.task, k, keys, [c[a:b] for c in job.pts.columns], b - a, *opts, _FAULT,
                      key=f"hexsweep-{token}-task-{k}", retries=job.retries, pure=False)
        for k, (a, b) in enumerate(bounds)
    ]
    n, cols = job.pts.n, job.pts.columns
    f32 = job.backend in ("auto", "gpu") and job.precision == "f32"
    step = _tasks.sample_ids(keys, cols, n, STEP_CHECK_SAMPLES) if job.step_check and not job.auto else None
    verify = _tasks.sample_ids(keys, cols, n, job.verify) if f32 and job.verify > 0 else None
    if step is None and verify is None:
        return tasks, None

    def rows(ids: Optional[List[int]]) -> Optional[Tuple[List[Any], List[int]]]:
        if ids is None:
            return None
        return [c[ids] if not isinstance(c, list) else [c[i] for i in ids] for c in cols], ids

    check = client.submit(_tasks.check_task, keys, rows(step), rows(verify), *opts,
                          key=f"hexsweep-{token}-checks", retries=job.retries, pure=False)
    return tasks, check


def _labels(job: _Job, a: int, b: int) -> Tuple[Any, Any]:
    """The index labels of rows a and b - 1 (positions for a dict's ``id``)."""
    index = job.pts.index
    if index is None:
        return a, b - 1
    first, last = (x.item() if isinstance(x, np.generic) else x for x in (index[a], index[b - 1]))
    return first, last


def _rows_said(job: _Job, a: int, b: int) -> str:
    """Rows a … b - 1, by position and by label."""
    first, last = _labels(job, a, b)
    by = "id" if job.pts.index is None else f"index {job.pts.index.name or 'labels'}"
    return f"rows {a}–{b - 1} by position, {by} {first!r} … {last!r}"


def _failed(job: _Job, bounds: List[Tuple[int, int]], k: Optional[int], future: Any) -> TaskError:
    """The TaskError of a task that failed after its retries."""
    try:
        exc = future.exception()
    except BaseException as e:  # cancelled or lost: that is the error
        exc = e
    worker = getattr(exc, "worker", None)
    error = getattr(exc, "error", None) or f"{type(exc).__name__}: {exc}"
    trace = getattr(exc, "trace", "")
    if k is None:
        what, rows, labels = "the check task (the step check's sampled rows)", (0, 0), (None, None)
    else:
        a, b = bounds[k]
        what, rows, labels = f"task {k} of {len(bounds)} ({_rows_said(job, a, b)})", (a, b), _labels(job, a, b)
    on = f" on worker {worker}" if worker else ""
    msg = f"hexsweep.dask: {what} failed{on} after {job.retries} retries: {error}"
    return TaskError(msg, -1 if k is None else k, rows, labels, worker, error, trace)


def _gather(distributed: Any, client: Any, job: _Job, bounds: List[Tuple[int, int]]) -> Tuple[List[Any], Any]:
    """Every task's result in task order, and the check task's; the first
    task that failed after its retries raises (the others cancelled)."""
    tasks, check = _submit(client, job, bounds)
    number = {f.key: k for k, f in enumerate(tasks)}
    pending = tasks + ([check] if check is not None else [])
    results: List[Any] = [None] * len(tasks)
    checks = None
    cb, close = progress_callback(job.progress)
    done = 0
    try:
        for f in distributed.as_completed(pending, loop=client.loop):
            k = number.get(f.key)
            if f.status != "finished":
                raise _failed(job, bounds, k, f)
            r = f.result()
            if k is None:
                checks = r
                continue
            if "config_error" in r:
                a, b = bounds[k]
                raise ConfigError(f"{_tasks.renumber_task(r['config_error'], a)} (hexsweep.dask task {k} of "
                                  f"{len(bounds)}, {_rows_said(job, a, b)}, on worker {r['worker']})")
            results[k] = r
            done += int(r["raw"]["__attrs__"]["instance_steps"])
            if cb is not None:
                cb(done, max(job.steps, done + 1))
    finally:
        close()
        client.cancel([f for f in pending if not f.done()])
    return results, checks


#: Summary counts that add up over tasks.
_SUMS = ("instances", "ok", "diverged", "fallen", "within_rtol", "needs_finer_step", "erratic", "pairs",
         "pairs_within_rtol", "instance_steps")


def _attrs(job: _Job, results: List[Any], checks: Any, wall: float) -> Dict[str, Any]:
    """``df.attrs`` merged honestly: the counts summed, ``dt_min``/``dt_max``
    over the tasks, a value every task agrees on kept (else None), the
    checks' verdicts from the check task; ``wall_s`` this call's,
    ``compute_wall_s`` summed over the tasks; the tasks and their times."""
    per = [r["raw"]["__attrs__"] for r in results]
    a: Dict[str, Any] = {}
    for key in per[0]:
        vals = [p.get(key) for p in per]
        a[key] = vals[0] if all(v == vals[0] for v in vals) else None
    for key in _SUMS:
        if key in a:
            a[key] = sum(int(p[key]) for p in per)
    for key, pick in (("dt_min", min), ("dt_max", max)):
        vals = [p[key] for p in per if p.get(key) is not None]
        a[key] = pick(vals) if vals else None
    for key in ("backend", "engine"):
        a[key] = "; ".join(sorted({str(p.get(key) if key == "backend" else r["engine"])
                                   for p, r in zip(per, results)}))
    a["step_check_converged"] = None if checks is None else checks["step_check_converged"]
    a["verify_within_tolerance"] = None if checks is None else checks["verify_within_tolerance"]
    a["wall_s"] = wall
    a["compute_wall_s"] = sum(float(p["compute_wall_s"]) for p in per)
    a["instance_steps_per_s"] = a["instance_steps"] / wall if wall > 0 else None
    a["config"], a["config_file"], a["version"] = job.config, job.cfg.file, __version__
    a["tasks"] = len(results)
    a["task_wall_s"] = [float(r["wall_s"]) for r in results]
    a["workers"] = len({r["worker"] for r in results})
    a["check_wall_s"] = None if checks is None else float(checks["wall_s"])
    return a


def _columns(results: List[Any]) -> Dict[str, Any]:
    """The tasks' result columns, concatenated in task order."""
    raws = [r["raw"] for r in results]
    out: Dict[str, Any] = {}
    for name in raws[0]:
        if name.startswith("__"):
            continue
        parts = [r[name] for r in raws]
        if isinstance(parts[0], list):
            out[name] = [x for p in parts for x in p]
        else:
            out[name] = np.concatenate(parts)
    return out


def _warning_of(kind: str, message: str) -> Any:
    """The warning hexsweep raises for a native (kind, message)."""
    try:
        from ._warning import warning_of
    except ImportError:  # pragma: no cover - an older layout of the package
        import hexsweep

        return getattr(hexsweep, "_WARNING_CLASSES", {}).get(kind, hexsweep.HexsweepWarning)(message)
    return warning_of(kind, message, record=False)


def _warnings(job: _Job, bounds: List[Tuple[int, int]], results: List[Any], checks: Any) -> List[Any]:
    """The warnings of the call: each kind of the tasks' once, its
    ``detail`` each task's (rows renumbered, at most 5 tasks listed); the
    checks' in one machine's words (their ids those of the rows)."""
    by_kind: Dict[str, List[Tuple[int, str]]] = {}
    for k, r in enumerate(results):
        for kind, message in r["warnings"]:
            by_kind.setdefault(kind, []).append((k, _tasks.renumber_task(message, bounds[k][0])))
    out = []
    for kind, said in by_kind.items():
        w = _warning_of(kind, said[0][1])
        parts = [f"task {k} ({_rows_said(job, *bounds[k])}): {m}" for k, m in said[:5]]
        more = f"; … and {len(said) - 5} more tasks" if len(said) > 5 else ""
        w.detail = "; ".join(parts) + more
        out.append(w)
    for kind, message in (checks or {}).get("warnings", []):
        w = _warning_of(kind, message)
        if getattr(w, "detail", None):
            w.detail = w.detail.replace('hexsweep.last_run()["step_check"]',
                                        'full_record=True: df.attrs["manifest"]["step_check"]')
        out.append(w)
    return out


def run(
    points: Any,
    config: ConfigLike = None,
    *,
    client: Any = None,
    backend: str = "cpu",
    precision: str = "f32",
    dt: Union[float, str, None] = None,
    threads: Optional[int] = None,
    task_s: float = TASK_S,
    rows_per_task: Optional[int] = None,
    retries: int = 2,
    progress: Optional[bool] = None,
    step_check: bool = True,
    verify: int = DEFAULT_VERIFY,
    full_record: bool = False,
    passthrough: Optional[Sequence[Any]] = None,
) -> Any:
    """:func:`hexsweep.run` on a Dask cluster: the same points, config and
    result, the rows computed by the workers.

    Parameters
    ----------
    points, config, dt, passthrough
        As :func:`hexsweep.run` (a dict of arrays or a DataFrame, its
        passed-through columns and index kept), checked here, by the same
        rules and with the same ConfigError, before any task is submitted.
    client : dask.distributed.Client, optional
        The cluster (default: this process's default client).
    backend, precision : as :func:`hexsweep.run`
        The workers' engines (default ``"cpu"``; ``"auto"`` takes each
        worker's GPU where it has one).
    threads : int, optional
        Each worker's engine threads (default None: the worker's own thread
        count, its concurrent tasks sharing them).
    task_s : float
        The least work of a task, seconds (default 0.1), estimated from the
        instance-steps per row at :data:`TASK_RATE` of the workers' engine.
    rows_per_task : int, optional
        Instead of ``task_s``: at most this many rows a task.
    retries : int
        Retries of a failed task (default 2), by Dask; a ConfigError on a
        worker is not retried.
    progress : bool, optional
        A bar of the instance-steps of the finished tasks (as
        :func:`hexsweep.run`'s default: only in a terminal or notebook,
        after a while).
    step_check, verify : as :func:`hexsweep.run`
        Run as one more task over the rows one machine would sample.
    full_record : bool
        Also ``df.attrs["manifest"]``: the step check's record (its ids the
        rows') and every warning's detail.

    Returns
    -------
    pandas.DataFrame
        The DataFrame of :func:`hexsweep.run`, bit for bit on the cpu and
        reference backends (its columns, dtypes and index; the per-row
        evidence of ``sim.dt = "auto"`` included). ``df.attrs`` holds the
        same keys merged: the counts summed over the tasks, ``dt_min`` and
        ``dt_max`` over them, ``step_check_converged`` and
        ``verify_within_tolerance`` from the check task, ``backend`` and
        ``engine`` the workers' (several joined by ``"; "``), ``wall_s``
        this call's, ``compute_wall_s`` the tasks' summed,
        ``instance_steps_per_s`` over ``wall_s``, ``warnings`` the number
        raised here; and ``tasks``, ``task_wall_s`` (each task's engine
        time, in task order), ``workers`` (that ran tasks),
        ``check_wall_s``. Warnings are raised here, once per kind, their
        ``detail`` naming each task's rows. :func:`hexsweep.last_run` is
        not this call's.

    Raises
    ------
    ConfigError
        As :func:`hexsweep.run`, before any task; also ``client``,
        ``task_s``, ``rows_per_task``, ``retries``, and a worker's engine
        (``backend="gpu"`` on a worker without one), naming the worker.
    TaskError
        A task that failed after its retries, naming the task, its rows (by
        position and label), the worker and its exception; the others are
        cancelled.
    ImportError
        Without Dask's distributed scheduler (naming the pip command).
    """
    t0 = time.perf_counter()
    distributed = _distributed()
    job = _job(points, config, dt=dt, backend=backend, precision=precision, threads=threads, task_s=task_s,
               rows_per_task=rows_per_task, retries=retries, progress=progress, step_check=step_check,
               verify=verify, full_record=full_record, passthrough=passthrough)
    return _run(distributed, _client_of(distributed, client), job, t0)


def _run(distributed: Any, client: Any, job: _Job, t0: float) -> Any:
    """A checked call on the cluster: the tasks planned, gathered and
    assembled as one machine's result; the warnings raised."""
    import warnings

    found = _workers(client, job.backend, job.precision, job.threads)
    bounds = plan(job.pts.n, job.steps, _rate(found, job.backend), task_s=job.task_s,
                  rows_per_task=job.rows_per_task)
    results, checks = _gather(distributed, client, job, bounds)
    said = _warnings(job, bounds, results, checks)
    attrs = _attrs(job, results, checks, time.perf_counter() - t0)
    attrs["warnings"] = len(said)
    if job.full_record:
        attrs["manifest"] = {"step_check": None if checks is None else checks["step_check"],
                             "warnings": [getattr(w, "detail", str(w)) for w in said]}
    df = frame(ordered(job.pts.keys, job.pts.columns, _columns(results), _pd), attrs, _pd, job.pts)
    for w in said:
        warnings.warn(w, stacklevel=3)
    return df
