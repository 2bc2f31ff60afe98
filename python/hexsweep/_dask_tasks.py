"""The tasks of :mod:`hexsweep.dask` on the workers: each worker's engine
(made once, kept warm), a task's rows through the library's pipeline, the
checks of the rows one machine samples, and the renumbering of what a task
says about its rows (from 0) into the call's rows."""

from __future__ import annotations

import json
import re
import threading
import time
import traceback
from typing import Any, Dict, List, Optional, Sequence, Tuple

from . import _engine, _native
from ._config import Config
from ._native import ConfigError


class WorkerFailure(Exception):
    """An exception of a task on a worker, with the worker's address and its
    traceback as text (it crosses processes as plain strings)."""

    def __init__(self, error: str, worker: Optional[str], trace: str) -> None:
        super().__init__(error, worker, trace)
        self.error, self.worker, self.trace = error, worker, trace

    def __str__(self) -> str:
        return f"{self.error} (on worker {self.worker})"


_ENGINES: Dict[Any, Any] = {}
_ENGINES_LOCK = threading.Lock()


def engine(worker: Any, backend: str, precision: str, threads: Optional[int]) -> Any:
    """The engine of this worker, made once per (worker, backend,
    precision, threads) and kept warm; ``threads=None``: the worker's own
    thread count, so its concurrent tasks share one pool of its cores."""
    if threads is None:
        threads = int(getattr(worker, "state", worker).nthreads) if worker is not None else 0
    key = (getattr(worker, "address", None), backend, precision, threads)
    with _ENGINES_LOCK:
        e = _ENGINES.get(key)
        if e is None:
            e = _ENGINES[key] = _engine.make(backend, precision, threads)  # the probe silent
    return e


def this_worker() -> Any:
    """The worker running the calling task (None outside a worker)."""
    try:
        from distributed import get_worker

        return get_worker()
    except (ImportError, ValueError):
        return None


def probe(backend: str, precision: str, threads: Optional[int], dask_worker: Any = None) -> Tuple[Any, ...]:
    """(kind, f32, description) of a worker's engine, made now (Client.run)."""
    e = engine(dask_worker, backend, precision, threads)
    return (e.kind, bool(e.f32), e.describe())


def inject(fault: Optional[Dict[str, Any]], number: int) -> None:
    """The test hook :data:`_FAULT`: raises on the first attempts of a task."""
    if fault is None or fault.get("task") != number:
        return
    with open(fault["log"], "a") as f:
        f.write(f"{number}\n")
    with open(fault["log"]) as f:
        attempt = sum(1 for _ in f)
    if attempt <= int(fault.get("times", 1)):
        if fault.get("error") == "config":
            raise ConfigError(f"points: control.kp (row 2) = -1: injected into task {number}")
        raise RuntimeError(f"injected fault in task {number} (attempt {attempt})")


def task(number: int, keys: List[str], columns: List[Any], n: int, config: Dict[str, Any],
          backend: str, precision: str, threads: Optional[int], fault: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    """Runs one task's rows on this worker's engine (no checks: the step
    check is a task of its own): the native result's columns, its summary
    and its warnings. A ConfigError comes back as a value (it would fail
    again: no retry); any other exception is raised, naming the worker."""
    worker = this_worker()
    where = getattr(worker, "address", None)
    try:
        inject(fault, number)
        cfg = Config().with_(config)
        e = engine(worker, backend, precision, threads)
        t0 = time.perf_counter()
        raw = dict(_native.run(e, cfg._native, keys, columns, n, None, 0, 0))
        wall = time.perf_counter() - t0
    except ConfigError as err:
        return {"config_error": str(err), "worker": where}
    except Exception as err:
        raise WorkerFailure(f"{type(err).__name__}: {err}", where, traceback.format_exc()) from None
    raw.pop("__manifest__", None)
    warnings = [(str(k), str(m)) for k, m in raw.pop("__warnings__", [])]
    return {"raw": raw, "warnings": warnings, "wall_s": wall, "worker": where, "engine": e.describe()}


def check_task(keys: List[str], step: Optional[Tuple[List[Any], List[int]]],
               verify: Optional[Tuple[List[Any], List[int]]], config: Dict[str, Any], backend: str,
               precision: str, threads: Optional[int]) -> Dict[str, Any]:
    """The step check and the f32 spot checks (None: not asked for) of
    the rows one machine would sample: each sample run alone, so the
    library checks all of it (none of no rows, as one machine does)."""
    worker = this_worker()
    cfg = Config().with_(config)
    e = engine(worker, backend, precision, threads)
    out: Dict[str, Any] = {"step_check_converged": None, "verify_within_tolerance": None,
                           "warnings": [], "step_check": None, "worker": getattr(worker, "address", None)}
    t0 = time.perf_counter()
    for sample, which in ((step, "step"), (verify, "verify")):
        if sample is None:
            continue
        columns, ids = sample
        k = max(len(ids), 1)  # samples asked for: all of them
        raw = dict(_native.run(e, cfg._native, keys, columns, len(ids), None,
                               k if which == "step" else 0, k if which == "verify" else 0))
        a = raw["__attrs__"]
        wanted = "not_converged" if which == "step" else "f32_verify"
        for kind, message in raw.get("__warnings__", []):
            if kind == wanted and (which == "verify" or str(message).startswith("step check")):
                out["warnings"].append((str(kind), renumber_sample(str(message), ids)))
        if which == "step":
            out["step_check_converged"] = a.get("step_check_converged")
            rec = json.loads(raw["__manifest__"]).get("step_check")
            out["step_check"] = renumber_record(rec, ids)
        else:
            out["verify_within_tolerance"] = a.get("verify_within_tolerance")
    out["wall_s"] = time.perf_counter() - t0
    return out


# ---------------------------------------------------------------- numbering


def renumber_sample(text: str, ids: List[int]) -> str:
    """A check's text about its sample (ids 0..k-1) with the original ids."""
    def one(m: "re.Match[str]") -> str:
        return f"{m.group(1)}{ids[int(m.group(2))]}"

    def listed(m: "re.Match[str]") -> str:
        return re.sub(r"\b\d+\b(?! more)", lambda d: str(ids[int(d.group(0))]), m.group(0))

    text = re.sub(r"(instance )(\d+)", one, text)
    return re.sub(r"ids \[[^\]]*\]", listed, text)


def renumber_record(rec: Any, ids: List[int]) -> Any:
    """The step check's record with the original ids."""
    if not isinstance(rec, dict):
        return rec
    rec = dict(rec)
    rec["ids"] = [ids[i] for i in rec.get("ids", [])]
    if "status_changed_ids" in rec:
        rec["status_changed_ids"] = [ids[i] for i in rec["status_changed_ids"]]
    for name in ("non_convergent",):
        rec[name] = [dict(p, id=ids[p["id"]]) for p in rec.get(name, [])]
    if isinstance(rec.get("worst"), dict):
        rec["worst"] = dict(rec["worst"], id=ids[rec["worst"]["id"]])
    return rec


def renumber_task(text: str, start: int) -> str:
    """A task's text (rows and instances from 0) with the rows' positions."""
    return re.sub(r"\b(row|instance) (\d+)", lambda m: f"{m.group(1)} {int(m.group(2)) + start}", text)


def sample_ids(keys: Sequence[str], columns: Sequence[Any], n: int, wanted: int) -> List[int]:
    """The rows one machine's run samples for its checks, as the library
    chooses them (``step_check::sample_range``: the first and last rows,
    each numeric key's extremes, evenly spaced rows up to ``wanted``)."""
    return list(_native.sample_rows(_native.NativeConfig(), list(keys), list(columns), n, wanted))
