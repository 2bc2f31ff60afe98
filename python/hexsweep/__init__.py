"""hexsweep from Python: NumPy in, pandas out, the same numbers as the CLI.

Batched simulation of planar hexapod robots under cascade control (the model
of docs/MODEL.md), on every CPU core, on the GPU through wgpu, or on the f64
reference. The functions call the Rust library in-process (never the
``hexsweep`` binary), release the GIL while they compute and answer Ctrl-C
within a second.

    >>> import numpy as np, hexsweep
    >>> df = hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 8)},
    ...                   {"sim.dt": 1e-4}, backend="cpu")
    >>> df[["control.kf_low", "E_av", "status"]]

Functions: :func:`run` (arrays of parameters), :func:`sweep` (a config's
``[sweep]`` table, optionally into an output folder like ``hexsweep sweep``),
:func:`simulate` (one robot, optionally its trace), :func:`traces` (the
time series of many robots), :func:`grid`, :func:`to_xarray`,
:func:`last_run`, :func:`keys`, :func:`backends`; the :class:`Simulator`
(an engine kept warm for loops) and :class:`Config` classes; the
:class:`ConfigError` exception (a ``ValueError`` naming the argument, key,
value and row) and the :class:`HexsweepWarning` warnings.
"""

from __future__ import annotations

import json
import os
import warnings as _warnings
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _native
from ._config import Config, ConfigLike
from ._config import as_config as _as_config
from ._config import with_dt as _with_dt
from ._frame import ACCURACIES, EVIDENCE_COLUMNS, INDEX_NAMES, RESULT_NAMES, STATUSES
from ._frame import attrs_of as _attrs_of
from ._frame import frame as _frame
from ._frame import ordered as _ordered
from ._grid import grid, to_xarray
from ._native import ConfigError, IntegrityError
from ._points import KEY_KINDS as _KEY_KINDS
from ._points import count as _count
from ._points import flag as _flag
from ._finished import finished as _finished
from ._points import points_of as _points_of
from ._progress import PROGRESS_AFTER_S
from ._progress import progress_callback as _progress_callback
from ._traces import LEG_QUANTITIES, TRACE_COLUMNS, TRACE_UNITS
from ._serve import Server, serve
from . import _traces

__all__ = [
    "run",
    "sweep",
    "simulate",
    "traces",
    "serve",
    "Server",
    "Config",
    "ConfigError",
    "IntegrityError",
    "HexsweepWarning",
    "StabilityWarning",
    "NotConvergedWarning",
    "UnreliableWarning",
    "F32VerifyWarning",
    "last_run",
    "Simulator",
    "grid",
    "to_xarray",
    "PROGRESS_AFTER_S",
    "keys",
    "backends",
    "INDEX_NAMES",
    "STATUSES",
    "EVIDENCE_COLUMNS",
    "ACCURACIES",
    "TRACE_UNITS",
    "TRACE_COLUMNS",
    "LEG_QUANTITIES",
]

__version__ = "0.1.0"

try:  # pandas is optional: without it, results are dicts of NumPy arrays
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

if _pd is not None:  # df.hexsweep.reliable(), df.hexsweep.erratic()
    from ._accessor import register as _register_accessor

    _register_accessor(_pd)

#: The f32 spot checks of a call on an f32 engine (the CLI's ``--verify``).
DEFAULT_VERIFY = 8
#: Points of the step check of a fixed ``sim.dt`` (the CLI's default).
STEP_CHECK_SAMPLES = 32

_Path = Union[str, "os.PathLike[str]"]


# ---------------------------------------------------------------- warnings


class HexsweepWarning(UserWarning):
    """A warning of hexsweep (the CLI prints the same text after ``warning:``)."""


class StabilityWarning(HexsweepWarning):
    """``sim.dt`` is above some instance's explicit stability limit."""


class NotConvergedWarning(HexsweepWarning):
    """Rows not within ``sim.rtol`` (the refinement), or a step check that did not converge."""


class UnreliableWarning(HexsweepWarning):
    """Indices that are not to be trusted (a robot's refinement that did not converge)."""


class F32VerifyWarning(HexsweepWarning):
    """The f32 spot checks differ from f64 beyond their tolerance."""


_WARNING_CLASSES = {
    "stability_limit": StabilityWarning,
    "not_converged": NotConvergedWarning,
    "unreliable": UnreliableWarning,
    "f32_verify": F32VerifyWarning,
}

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
        _warnings.warn(message, _WARNING_CLASSES.get(kind, HexsweepWarning), stacklevel=4)
    return m


# ---------------------------------------------------------------- keys, backends


def keys() -> Any:
    """Every config key with its kind, default, unit, meaning and rule (a
    DataFrame indexed by key; a list of dicts without pandas)."""
    rows = []
    for k, kind, default, unit, meaning, rule in _native.keys():
        rows.append(
            {"key": k, "kind": kind, "default": default, "unit": unit, "meaning": meaning, "rule": rule}
        )
    if _pd is None:
        return rows
    return _pd.DataFrame(rows).set_index("key")


def backends() -> List[Dict[str, Any]]:
    """The backends and the GPU adapters wgpu finds: a list of dicts with
    ``kind`` (``cpu``, ``reference`` or ``gpu``, the values ``backend=``
    takes) and ``name``; a GPU adapter's dict also holds what ``hexsweep
    info --json`` reports (index, backend, device_type, shader_f64, ...).
    Probes the adapters (tens of milliseconds)."""
    out = [{"kind": "cpu", "name": "cpu"}, {"kind": "reference", "name": "reference"}]
    for a in json.loads(_native.adapters_json()):
        out.append({"kind": "gpu", **a})
    return out


# ---------------------------------------------------------------- engines

_ENGINES: Dict[Any, Any] = {}


def _engine_key(backend: str, precision: str, threads: Optional[int]):
    t = _count("threads", threads, of="threads", none="all cores")
    return (str(backend), str(precision), 0 if t is None else t)


def _default_engine(backend: str, precision: str, threads: Optional[int]):
    """The engine of (backend, precision, threads), made once per process
    (one adapter probe) and kept warm for the module-level functions."""
    key = _engine_key(backend, precision, threads)
    e = _ENGINES.get(key)
    if e is None:
        e = _native.NativeEngine(*key)
        _ENGINES[key] = e
    return e


def _run_on(engine, points, config, *, dt, progress, step_check, verify, full_record, passthrough=None):
    step_check = _flag("step_check", step_check)
    full_record = _flag("full_record", full_record)
    progress = _flag("progress", progress, none="only in a terminal or notebook, after a while")
    cfg = _with_dt(_as_config(config), dt)
    pts = _points_of(points, _pd, RESULT_NAMES, passthrough)
    verify = _count("verify", verify, of="spot checks", minimum=0)
    cb, close = _progress_callback(progress)
    try:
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
    return _frame(_ordered(pts.keys, pts.columns, raw, _pd), attrs, _pd, pts)


def _sweep_on(engine, config_path, out, *, points, dt, progress, force, resume, step_check, chunk,
              verify, full_record):
    force, resume, step_check, full_record = (
        _flag(n, v) for n, v in (("force", force), ("resume", resume), ("step_check", step_check),
                                  ("full_record", full_record))
    )
    progress = _flag("progress", progress, none="only in a terminal or notebook, after a while")
    cfg = _with_dt(Config.load(config_path), dt)
    chunk = _count("chunk", chunk, of="instances", none="about a second of work")
    verify = _count("verify", verify, of="spot checks", minimum=0)
    cb, close = _progress_callback(progress)
    try:
        raw = dict(
            _native.sweep(
                engine, cfg._native, None if points is None else os.fspath(points),
                None if out is None else os.fspath(out), force, resume, step_check,
                cb, chunk, verify,
            )
        )
    finally:
        close()
    keys = list(raw.pop("__keys__"))
    pcols = dict(raw.pop("__points__"))
    if "__already_complete__" in raw:
        # resume=True of this very run, finished: its results read back
        raw.pop("__already_complete__")
        raw = _finished(os.fspath(out), keys, int(raw.pop("__instances__")))
    manifest = _finish(raw)
    attrs = _attrs_of(raw, cfg, manifest, full_record, __version__)
    raw.pop("__files__", None)
    raw.pop("__notes__", None)
    if out is not None:
        attrs["out"] = os.fspath(out)
    return _frame(_ordered(keys, [pcols[k] for k in keys], raw, _pd), attrs, _pd)


def _traces_on(engine, points, config, *, every, columns, dt, passthrough=None):
    cfg = _with_dt(_as_config(config), dt)
    every = _count("every", every, of="steps")
    p = _traces.plan(columns)
    pts = _points_of(points, _pd, (), passthrough)
    positions = [i for _, pos, _ in p for i in pos]
    raw = dict(_native.traces(engine, cfg._native, pts.keys, pts.columns, pts.n, every, positions))
    for kind, message in raw.pop("__warnings__", []):
        _warnings.warn(message, _WARNING_CLASSES.get(kind, HexsweepWarning), stacklevel=3)
    return _traces.result(raw, p, pts, every)


# ---------------------------------------------------------------- run


def run(
    points: Any,
    config: ConfigLike = None,
    *,
    backend: str = "auto",
    precision: str = "f32",
    dt: Union[float, str, None] = None,
    threads: Optional[int] = None,
    progress: Optional[bool] = None,
    step_check: bool = True,
    verify: int = DEFAULT_VERIFY,
    full_record: bool = False,
    passthrough: Optional[Sequence[Any]] = None,
) -> Any:
    """Simulates one instance per point and returns results.csv's columns.

    Parameters
    ----------
    points : dict or pandas.DataFrame
        Config key -> 1-D array (all of one length) or scalar (broadcast),
        e.g. ``{"control.kf_low": np.linspace(0.2, 0.9, 64), "control.kp":
        1500}``; or a DataFrame whose config-key columns give the points:
        its other columns (a label, a run id) pass through untouched and
        its index is kept (see Returns). A column whose name resembles a
        config key (``"kd"``, ``"Kd"``, ``"control_kd"``, ``"Control.Kd"``:
        another case, an underscore for the dot, no section, the paper's
        symbol, a near miss) is a :class:`ConfigError` naming the key, not
        a label: a misnamed key would run every robot at its default. Numbers must be finite (masked
        arrays are refused); ``gait.profile`` takes "cycloid"/"sinusoid"
        strings; ``sim.*`` keys are global and go in ``config``.
    config : str, os.PathLike, dict or Config, optional
        A TOML file, a dict of dotted-key overrides of the defaults, or a
        :class:`Config` (default: the paper's robot).
    backend : {"auto", "cpu", "gpu", "reference"}
        As the CLI's ``--backend``: ``auto`` takes a hardware GPU when one
        exists, else the CPU backend. The engine is made once per
        (backend, precision, threads) and kept (see :class:`Simulator`).
    precision : {"f32", "f64"}
        The GPU engine's arithmetic.
    dt : float or "auto", optional
        Overrides ``sim.dt`` (``"auto"``: each row refined on its own
        evidence, about 7 times the work).
    threads : int, optional
        CPU threads of the cpu backend, 1 or more (default None: all cores).
    progress : bool, optional
        A progress bar (tqdm when installed) over the whole call, the
        refinement and the checks included. Default: only in a terminal or
        notebook, and only once the call has run :data:`PROGRESS_AFTER_S`
        seconds (a loop of small calls prints nothing); True: at once.
    step_check : bool
        The step-size check of a fixed ``sim.dt`` (default on; as the CLI's
        sweeps): 32 sampled points rerun at dt/2 and dt/4, about 7 times
        the cost of a call of 32 points or fewer (turn it off in loops). Its
        verdict is ``df.attrs["step_check_converged"]``, a
        :class:`NotConvergedWarning` when it fails, its report in the full
        record. With ``sim.dt = "auto"`` every row has its own verdict
        instead.
    verify : int
        On an f32 engine (the GPU's default), this many points (default 8)
        rerun on the f64 cpu backend and compared
        (``df.attrs["verify_within_tolerance"]``, a
        :class:`F32VerifyWarning` when they differ); 0: none. No cost on
        the f64 engines.
    full_record : bool
        Also put the full record (manifest.json's content: the step check's
        and spot checks' reports, the warnings, the timings) in
        ``df.attrs["manifest"]``. Off by default, as pandas copies attrs
        with every derived frame; :func:`last_run` returns it anyway.
    passthrough : list, optional
        A DataFrame's columns to pass through as labels although their
        names resemble a config key (``passthrough=["velocity"]``); a
        config key itself cannot be one.

    Returns
    -------
    pandas.DataFrame
        The given keys (float64, or a categorical for ``gait.profile``);
        the eight indices ``E_av`` (J/m), ``T_L`` (N·m·s^½/m), ``F_L``
        (N·s^½/m), ``tau_p`` (N·m), ``eps_xH``, ``eps_yH``, ``eps_xF``,
        ``eps_yF`` (m), NaN for stopped instances; ``status`` (categorical:
        ok, diverged, fallen); ``stopped_at`` (s, NaN for ok);
        ``min_clearance`` (m); with ``sim.dt = "auto"`` also each row's
        ``dt``, ``instance_steps`` (the row's work over every step it ran),
        ``accuracy`` (the row's verdict over its eight indices:
        within_rtol, needs_finer_step, erratic), ``err_est``,
        ``err_index``, ``nonconv`` (the erratic indices), ``dt_needed``
        (a ``sim.dt_min`` that would likely resolve the indices that need
        a finer step), and per index ``<index>_verdict`` (categorical, the
        same three words) and ``<index>_err`` (its estimated relative
        error; for an erratic index the spread of its last three values,
        four where the one before has the same status, so that the
        value ± err·|value| holds them). The same values as
        ``hexsweep sweep --points`` writes to results.csv.
        From a dict: the index ``id`` (the row's position). From a
        DataFrame: its own index, and its columns first in their order (the
        keys and the passed-through columns), then the results.

        ``df.attrs`` is a small flat summary: ``backend`` (``cpu``,
        ``gpu`` or ``reference``), ``engine`` (its description),
        ``precision``, ``dt`` (None when refined), ``dt_min``/``dt_max``
        (the rows' steps), ``instances``, ``ok``, ``diverged``, ``fallen``
        (and with ``"auto"`` the rows per verdict ``within_rtol``,
        ``needs_finer_step``, ``erratic``, and ``pairs``,
        ``pairs_within_rtol``: the (row, index) pairs of the ok rows and
        those within rtol), ``step_check_converged``,
        ``verify_within_tolerance``, ``warnings`` (how many),
        ``wall_s`` (the whole call, checks included), ``compute_wall_s``
        (the chunks alone), ``instance_steps``, ``instance_steps_per_s``
        (over ``wall_s``), ``step_ladder``, ``config`` (every key of the
        resolved config -> its value; the points' keys at their base
        values, the rows hold theirs), ``config_file``, ``version``.
        Without pandas: a dict of NumPy arrays (``status`` as strings)
        with ``"__attrs__"``.

    Raises
    ------
    ConfigError
        A bad key or value (naming the key, the value and the row by its
        position from 0, as ``df.iloc``), arrays of different lengths, not
        1-D, of a non-numeric dtype or masked, a missing value (None,
        NaN) of ``gait.profile`` (naming the row), a count (``threads``,
        ``verify``) that is not a whole number in range, a flag
        (``step_check``, ``full_record``, ``progress``) that is not True
        or False (a NumPy bool too; ``1``, ``"yes"`` are refused).
    KeyboardInterrupt
        Ctrl-C, within about a second, the checks included.
    """
    engine = _default_engine(backend, precision, threads)
    return _run_on(engine, points, config, dt=dt, progress=progress, step_check=step_check,
                   verify=verify, full_record=full_record, passthrough=passthrough)


class Simulator:
    """A reusable simulator: the engine chosen once (one probe of the GPU
    adapters), its GPU device and buffers or its thread pool kept warm, and
    a base config; call :meth:`run`, :meth:`sweep`, :meth:`simulate` and
    :meth:`traces` as often as needed (an optimiser's loop, a notebook).

    Parameters
    ----------
    config : str, os.PathLike, dict or Config, optional
        The base config of every call (a call's own ``config`` replaces it).
    backend : {"auto", "cpu", "gpu", "reference"}
        As the CLI's ``--backend``.
    precision : {"f32", "f64"}
        The GPU engine's arithmetic.
    threads : int, optional
        CPU threads of the cpu backend, 1 or more (default None: all cores).
    step_check : bool
        The sampled step check of a fixed ``sim.dt`` (32 points rerun at
        dt/2 and dt/4: about 7 times the cost of a small call); with
        ``sim.dt = "auto"`` every row has its own verdict instead.
    verify : int
        The f32 spot checks of an f32 engine (default 8; 0: none).
    """

    def __init__(self, config: ConfigLike = None, *, backend: str = "auto", precision: str = "f32",
                 threads: Optional[int] = None, step_check: bool = True, verify: int = DEFAULT_VERIFY) -> None:
        self.config = _as_config(config)
        self.step_check = _flag("step_check", step_check)
        self.verify = _count("verify", verify, of="spot checks", minimum=0)
        self._engine = _native.NativeEngine(*_engine_key(backend, precision, threads))

    @property
    def backend(self) -> str:
        """The engine, in one line."""
        return self._engine.describe()

    def __repr__(self) -> str:
        return f"Simulator({self.backend})"

    def run(self, points: Any, config: ConfigLike = None, *, dt: Union[float, str, None] = None,
            progress: Optional[bool] = None, step_check: Optional[bool] = None,
            verify: Optional[int] = None, full_record: bool = False,
            passthrough: Optional[Sequence[Any]] = None) -> Any:
        """As :func:`run`, on this simulator's engine and config
        (``step_check`` and ``verify`` default to the simulator's)."""
        return _run_on(
            self._engine, points, self.config if config is None else config, dt=dt, progress=progress,
            step_check=self.step_check if step_check is None else step_check,
            verify=self.verify if verify is None else verify, full_record=full_record,
            passthrough=passthrough,
        )

    def sweep(self, config_path: _Path, out: Optional[_Path] = None, *, points: Optional[_Path] = None,
              dt: Union[float, str, None] = None, progress: Optional[bool] = None, force: bool = False,
              resume: bool = False, step_check: Optional[bool] = None, chunk: Optional[int] = None,
              verify: Optional[int] = None, full_record: bool = False) -> Any:
        """As :func:`sweep`, on this simulator's engine."""
        return _sweep_on(
            self._engine, config_path, out, points=points, dt=dt, progress=progress, force=force,
            resume=resume, step_check=self.step_check if step_check is None else step_check, chunk=chunk,
            verify=self.verify if verify is None else verify, full_record=full_record,
        )

    def simulate(self, config: ConfigLike = None, *, trace_every: Optional[int] = None,
                 **overrides: Union[float, int, str]) -> Dict[str, Any]:
        """As :func:`simulate` (one robot on the f64 reference), from this
        simulator's config."""
        return simulate(self.config if config is None else config, trace_every=trace_every, **overrides)

    def traces(self, points: Any, config: ConfigLike = None, *, every: int = 1,
               columns: Optional[Sequence[str]] = None, dt: Union[float, str, None] = None,
               passthrough: Optional[Sequence[Any]] = None) -> Any:
        """As :func:`traces`, from this simulator's config (its threads'
        cores)."""
        cfg = self.config if config is None else config
        return _traces_on(self._engine, points, cfg, every=every, columns=columns, dt=dt,
                          passthrough=passthrough)


def sweep(
    config_path: _Path,
    out: Optional[_Path] = None,
    *,
    points: Optional[_Path] = None,
    backend: str = "auto",
    precision: str = "f32",
    dt: Union[float, str, None] = None,
    threads: Optional[int] = None,
    progress: Optional[bool] = None,
    force: bool = False,
    resume: bool = False,
    step_check: bool = True,
    chunk: Optional[int] = None,
    verify: int = DEFAULT_VERIFY,
    full_record: bool = False,
) -> Any:
    """Runs a config's ``[sweep]`` table (or the rows of a ``points`` CSV).

    Without ``out`` the sweep runs in memory (as :func:`run`, the step check
    included). With ``out`` (a folder) it runs through the library's sweep
    runner, exactly as ``hexsweep sweep CONFIG -o OUT``: durable chunks,
    results.csv, manifest.json, the plots and the step check
    (``step_check=False`` is ``--no-step-check``); ``force`` (bool)
    replaces an earlier run, ``resume`` (bool) continues an interrupted
    one, ``chunk`` (int, 1 or more; None: about a second of work) is the
    instances per durable chunk. Ctrl-C stops it within a second
    (KeyboardInterrupt), leaving nothing that looks complete: no
    manifest.json (a run is complete only with it), and results.csv only
    once every row is written and proven (a stop during the checks);
    continue with ``resume=True`` (what is proven is not computed again);
    ``resume=True`` of a folder this very run already finished computes
    nothing and returns its results, read back from results.csv and
    manifest.json (the same columns; ``df.attrs["already_complete"]`` is
    True, its times are those of the run that finished it), as
    ``hexsweep sweep --resume`` exits 0. ``backend``,
    ``precision``, ``dt``, ``threads``, ``progress``, ``verify`` and
    ``full_record`` are those of :func:`run`. Returns the same DataFrame as
    :func:`run` (its index ``id``); with ``out``, ``df.attrs["out"]`` is the
    folder, and ``full_record=True`` puts manifest.json in
    ``df.attrs["manifest"]``.
    """
    engine = _default_engine(backend, precision, threads)
    return _sweep_on(engine, config_path, out, points=points, dt=dt, progress=progress, force=force,
                     resume=resume, step_check=step_check, chunk=chunk, verify=verify,
                     full_record=full_record)


def simulate(config: ConfigLike = None, *, trace_every: Optional[int] = None,
             **overrides: Union[float, int, str]) -> Dict[str, Any]:
    """Simulates one robot on the f64 reference (as ``hexsweep simulate``).

    ``config`` is a path, a dict of overrides or a :class:`Config`;
    keyword overrides take the first dot as ``_`` (``control_kp=1500``).
    ``trace_every`` (int, 1 or more; None: no trace) keeps every N-th step.
    Ctrl-C stops it within a millisecond of work (KeyboardInterrupt). As
    the CLI, it warns (:class:`StabilityWarning`) when ``sim.dt`` is above
    the robot's stability limit, and (:class:`UnreliableWarning`) when the
    refinement of ``sim.dt = "auto"`` ends not within ``sim.rtol``.

    Returns a dict: the eight indices (NaN when stopped), ``status``
    ("ok", "diverged" or "fallen"), ``stopped_at`` (s, NaN for ok),
    ``min_clearance`` (m), ``dt``, ``wall_s``, ``step_ladder`` (the
    refinement of ``sim.dt = "auto"``, else None). With ``trace_every=N``
    it also holds ``"trace"``: a DataFrame of every N-th step (the columns
    of ``hexsweep simulate --trace``, :data:`TRACE_COLUMNS`): ``t`` (s),
    then per leg i = 0..5 ``xHd_i, yHd_i`` desired hip (m), ``xH_i, yH_i``
    hip (m), ``xFd_i, yFd_i`` desired foot (m), ``xF_i, yF_i`` foot (m),
    ``th1d_i, th2d_i`` desired joint angles (rad), ``th1_i, th2_i`` joint
    angles (rad), ``tauC1_i, tauC2_i`` demanded torques (N·m), ``taum1_i,
    taum2_i`` applied torques (N·m), ``Fx_i, Fy_i`` ground force (N),
    ``contact_i`` (1 in contact). Units also in :data:`TRACE_UNITS`. For
    many robots at once, :func:`traces`.
    """
    cfg = _as_config(config)
    if overrides:
        cfg = cfg.with_(**overrides)
    every = _count("trace_every", trace_every, of="steps", none="no trace")
    r = dict(_native.simulate(cfg._native, every))
    for kind, message in r.pop("__warnings__", []):
        _warnings.warn(message, _WARNING_CLASSES.get(kind, HexsweepWarning), stacklevel=2)
    if "trace" in r:
        cols = list(r.pop("trace_columns"))
        arr = r.pop("trace")
        if _pd is not None:
            r["trace"] = _pd.DataFrame(arr, columns=cols)
        else:
            r["trace"] = {c: arr[:, i] for i, c in enumerate(cols)}
    return r


def traces(
    points: Any,
    config: ConfigLike = None,
    *,
    every: int = 1,
    columns: Optional[Sequence[str]] = None,
    backend: str = "auto",
    precision: str = "f32",
    threads: Optional[int] = None,
    dt: Union[float, str, None] = None,
    passthrough: Optional[Sequence[Any]] = None,
) -> Any:
    """The time series of many robots: one per point, each bit for bit the
    trace :func:`simulate` gives of that robot alone (the same config and
    the point's values as overrides).

    Parameters
    ----------
    points : dict or pandas.DataFrame
        As :func:`run` (a DataFrame's index becomes the ``instance``
        coordinate; its other columns are ignored, but one whose name
        resembles a config key is an error, as in :func:`run`).
    config : str, os.PathLike, dict or Config, optional
        As :func:`run`.
    every : int
        Keep every N-th step (1 or more; default 1, every step), as
        ``simulate(trace_every=N)``.
    columns : sequence of str, optional
        What to keep: ``"t"``, a per-leg quantity of :data:`LEG_QUANTITIES`
        (``"xH"``: one variable over the six legs) or one leg's column of
        :data:`TRACE_COLUMNS` (``"xH_0"``). Default: ``t`` and every
        per-leg quantity.
    backend, precision, threads : as :func:`run`
        The engine whose cores compute it. Every backend gives the same
        numbers: the traces are stepped on the f64 reference, as
        :func:`simulate` steps them (the batched cpu lanes and the GPU
        round differently, so their traces could not be bit-identical),
        the robots in parallel on ``threads`` cores (default all).
    dt : float or "auto", optional
        Overrides ``sim.dt`` (``"auto"``: each robot refined first, as
        :func:`simulate` does).
    passthrough : list, optional
        As :func:`run`.

    Returns
    -------
    xarray.Dataset
        Dims ``instance`` × ``time`` (and ``leg`` for a per-leg
        quantity); coordinates ``instance`` (the points' index), ``time``
        (s; present when every robot has the same step), ``step`` (the
        step index k of each time) and each point key along ``instance``;
        variables the columns (with ``units``), ``dt``, ``status``,
        ``stopped_at``, ``samples`` (the kept steps of each robot: a robot
        that stops, or whose windows are shorter, is NaN after them); with
        ``sim.dt = "auto"`` also each robot's refinement verdict
        ``accuracy`` (within_rtol, needs_finer_step, erratic),
        ``err_est``, ``err_index``, ``nonconv``, ``dt_needed`` and each
        index's ``<index>_verdict`` and ``<index>_err`` (as a sweep's rows) and
        their counts in the attrs, and an :class:`UnreliableWarning`
        naming the rows not within ``sim.rtol`` (as :func:`simulate`).
        Without xarray: a dict of NumPy arrays of shape (instances,
        times[, legs]) and ``instance``, ``step``, ``time``, ``dt``,
        ``status``, ``stopped_at``, ``samples`` (and the verdict's).

    Memory: instances × steps/every × columns × 8 bytes (all columns of
    10k steps for 256 robots every step: 2.4 GB); a call over half the
    available memory is a :class:`ConfigError`. Time: that of
    :func:`simulate` per robot, divided by the cores. Ctrl-C stops it
    within a second.
    """
    engine = _default_engine(backend, precision, threads)
    return _traces_on(engine, points, config, every=every, columns=columns, dt=dt,
                      passthrough=passthrough)
