"""The calls behind the API: run, sweep and traces on an engine, and the
record of the last run (:func:`hexsweep.last_run`); the public functions
and the :class:`hexsweep.Simulator` are thin layers over these."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional

from . import _engine as _engines
from . import _native, _traces
from ._config import as_config as _as_config
from ._config import with_dt as _with_dt
from ._finished import finished as _finished
from ._frame import RESULT_NAMES
from ._frame import attrs_of as _attrs_of
from ._frame import frame as _frame
from ._frame import ordered as _ordered
from ._load import summary as _load_summary
from ._native import ConfigError
from ._points import count as _count
from ._points import flag as _flag
from ._points import labelled_rows as _labelled_rows
from ._points import points_of as _points_of
from ._progress import progress_callback as _progress_callback
from ._version import __version__
from ._warning import warn as _warn

try:  # pandas is optional: without it, results are dicts of NumPy arrays
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

#: The f32 spot checks of a call on an f32 engine (the CLI's ``--verify``).
DEFAULT_VERIFY = 8
#: Points of the step check of a fixed ``sim.dt`` (the CLI's default).
STEP_CHECK_SAMPLES = 32



# ---------------------------------------------------------------- the last run


_LAST_RUN: Dict[str, Optional[str]] = {}


def last_run() -> Optional[Dict[str, Any]]:
    """The full record of the last :func:`run` or :func:`sweep` of this
    process (what manifest.json holds: the sweep, the config, the step
    check, the spot checks, the warnings, the timings), or None before
    the first."""
    m = _LAST_RUN.get("manifest")
    return None if m is None else json.loads(m)


def _finish(raw: Dict[str, Any]) -> Optional[str]:
    """Pops the record and the warnings of a native call's dict: the record
    kept for :func:`last_run` (and returned), each warning raised with
    ``warnings.warn``."""
    m = raw.pop("__manifest__", None)
    _LAST_RUN["manifest"] = m
    for kind, message in raw.pop("__warnings__", []):
        _warn(kind, message, stacklevel=4)
    return m


def run_on(engine, points, config, *, dt, progress, step_check, verify, full_record, passthrough=None):
    step_check = _flag("step_check", step_check)
    full_record = _flag("full_record", full_record)
    progress = _flag("progress", progress, none="only in a terminal or notebook, after a while")
    cfg = _with_dt(_as_config(config), dt)
    pts = _points_of(points, _pd, RESULT_NAMES, passthrough)
    verify = _count("verify", verify, of="spot checks", minimum=0)
    cb, close = _progress_callback(progress)
    try:
        with _labelled_rows(pts.index):
            raw = dict(
                _native.run(
                    engine, cfg._native, pts.keys, pts.columns, pts.n, cb,
                    STEP_CHECK_SAMPLES if step_check else 0, verify,
                )
            )
    finally:
        close()
    manifest = _finish(raw)
    attrs = _attrs_of(raw, cfg, manifest, full_record, __version__)
    _engines.charge(attrs, engine)
    return _frame(_ordered(pts.keys, pts.columns, raw, _pd), attrs, _pd, pts)


def sweep_on(engine, config, out, *, points, dt, progress, force, resume, step_check, chunk,
              verify, full_record, frame=True, output_format=None):
    force, resume, step_check, full_record, frame = (
        _flag(n, v) for n, v in (("force", force), ("resume", resume), ("step_check", step_check),
                                  ("full_record", full_record), ("frame", frame))
    )
    progress = _flag("progress", progress, none="only in a terminal or notebook, after a while")
    if not frame and out is None:
        raise ConfigError("frame=False: needs out=DIR, the folder its rows go to (without one, they "
                          "are in memory: leave frame=True)")
    cfg = _with_dt(_as_config(config), dt)
    chunk = _count("chunk", chunk, of="instances", none="about a second of work")
    verify = _count("verify", verify, of="spot checks", minimum=0)
    if output_format is not None and not isinstance(output_format, str):
        raise ConfigError(f"output_format={output_format!r}: expected \"csv\" or \"parquet\"")
    cb, close = _progress_callback(progress)
    try:
        raw = dict(
            _native.sweep(
                engine, cfg._native, None if points is None else os.fspath(points),
                None if out is None else os.fspath(out), force, resume, step_check,
                cb, chunk, verify, frame, output_format,
            )
        )
    finally:
        close()
    keys = list(raw.pop("__keys__"))
    if not frame:
        return summary_of(raw, cfg, out, full_record, engine)
    pcols = dict(raw.pop("__points__"))
    if "__already_complete__" in raw:
        # resume=True of this very run, finished: its results read back
        raw.pop("__already_complete__")
        raw = _finished(os.fspath(out), keys, int(raw.pop("__instances__")))
    manifest = _finish(raw)
    attrs = _attrs_of(raw, cfg, manifest, full_record, __version__)
    _engines.charge(attrs, engine)
    raw.pop("__files__", None)
    raw.pop("__notes__", None)
    if out is not None:
        attrs["out"] = os.fspath(out)
    return _frame(_ordered(keys, [pcols[k] for k in keys], raw, _pd), attrs, _pd)


def summary_of(raw, cfg, out, full_record, engine):
    """``sweep(frame=False)``'s result: the attrs its DataFrame would have,
    no rows (those of a folder already complete counted a chunk at a time)."""
    if raw.pop("__already_complete__", None) is not None:
        attrs, manifest = _load_summary(os.fspath(out), full_record=full_record)
        _LAST_RUN["manifest"] = json.dumps(manifest)
        attrs["already_complete"] = True
    else:
        manifest = _finish(raw)
        attrs = _attrs_of(raw, cfg, manifest, full_record, __version__)
        attrs["out"] = os.fspath(out)
    _engines.charge(attrs, engine)
    return attrs


def traces_on(engine, points, config, *, every, columns, dt, passthrough=None):
    cfg = _with_dt(_as_config(config), dt)
    every = _count("every", every, of="steps")
    p = _traces.plan(columns)
    pts = _points_of(points, _pd, (), passthrough)
    positions = [i for _, pos, _ in p for i in pos]
    with _labelled_rows(pts.index):
        raw = dict(_native.traces(engine, cfg._native, pts.keys, pts.columns, pts.n, every, positions))
    for kind, message in raw.pop("__warnings__", []):
        _warn(kind, message, stacklevel=3, record=False)
    return _traces.result(raw, p, pts, every)


def simulate_on(config: Any, trace_every: Optional[int], overrides: Dict[str, Any]) -> Dict[str, Any]:
    """:func:`hexsweep.simulate` (its warnings point at its caller's caller)."""
    cfg = _as_config(config)
    if overrides:
        cfg = cfg.with_(**overrides)
    every = _count("trace_every", trace_every, of="steps", none="no trace")
    r = dict(_native.simulate(cfg._native, every))
    for kind, message in r.pop("__warnings__", []):
        _warn(kind, message, stacklevel=3, record=False)
    if "trace" in r:
        cols = list(r.pop("trace_columns"))
        arr = r.pop("trace")
        if _pd is not None:
            r["trace"] = _pd.DataFrame(arr, columns=cols)
        else:
            r["trace"] = {c: arr[:, i] for i, c in enumerate(cols)}
    return r
