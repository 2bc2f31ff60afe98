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
:func:`load` and :func:`iter_chunks` (a finished folder's rows, verified),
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
from typing import Any, Dict, List, Optional, Sequence, Union

from . import _native
from ._config import Config, ConfigLike
from ._frame import ACCURACIES, EVIDENCE_COLUMNS, INDEX_NAMES, STATUSES
from ._frame import INDEX_UNITS
from ._plot import plot
from ._grid import grid, to_xarray
from ._native import ConfigError, IntegrityError
from ._load import iter_chunks, load
from ._progress import PROGRESS_AFTER_S
from ._traces import LEG_QUANTITIES, TRACE_COLUMNS, TRACE_UNITS
from ._warning import F32VerifyWarning, HexsweepWarning, NotConvergedWarning, StabilityWarning, UnreliableWarning
from . import _engine as _engines
from ._estimate import estimate_on as _estimate_on
from ._calls import DEFAULT_VERIFY, STEP_CHECK_SAMPLES, last_run
from ._calls import run_on as _run_on
from ._calls import sweep_on as _sweep_on
from ._calls import traces_on as _traces_on
from ._calls import simulate_on as _simulate_on
from ._simulator import Simulator
from ._serve import Server, serve

__all__ = [
    "run",
    "estimate",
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
    "plot",
    "INDEX_UNITS",
    "load",
    "iter_chunks",
]

from ._version import __version__

try:  # pandas is optional: without it, results are dicts of NumPy arrays
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

if _pd is not None:  # df.hexsweep.reliable(), df.hexsweep.erratic()
    from ._accessor import register as _register_accessor

    _register_accessor(_pd)

_Path = Union[str, "os.PathLike[str]"]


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
    Probes the adapters (tens of milliseconds). ``software`` is True for an
    adapter that is a software rasteriser on the CPU (Mesa's llvmpipe, as
    lavapipe offers it): ``backend="auto"`` never takes one, and its dict
    has a ``note``."""
    _engines.quiet_probe()
    out = [{"kind": "cpu", "name": "cpu", "software": False},
           {"kind": "reference", "name": "reference", "software": False}]
    for a in json.loads(_native.adapters_json()):
        soft = _engines.software(a)
        note = {"note": "a software rasteriser on the CPU: backend='cpu' is faster"} if soft else {}
        out.append({"kind": "gpu", **a, "software": soft, **note})
    return out


# ---------------------------------------------------------------- engines

_engine_key = _engines.key_of
_default_engine = _engines.default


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
        ``wall_s`` (the whole call, checks included, and ``setup_s``, the
        engine's set-up when this call made it: 0 for a warm engine),
        ``engine_choice`` (what ``auto`` took, and why), ``compute_wall_s``
        (the chunks alone), ``instance_steps``, ``instance_steps_per_s``
        (over ``wall_s`` less ``setup_s``), ``step_ladder``, ``config`` (every key of the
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


def sweep(
    config: ConfigLike,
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
    frame: bool = True,
    output_format: Optional[str] = None,
) -> Any:
    """Runs a config's ``[sweep]`` table (or the rows of a ``points`` CSV).

    ``config`` is a TOML file, a :class:`Config` holding a ``[sweep]``
    table (``Config.load``, ``Config.from_toml``, ``Config.from_dict``), or
    a dict of the file's tables, read exactly as the file (the same
    validation; errors name the key and ``<dict>``, not a path):
    ``sweep({"sim": {"dt": 1e-4}, "sweep": {"axes": {"control.kf_low":
    {"start": 0.2, "stop": 0.9, "steps": 8}}}}, out="o")``. The folder's
    manifest records the resolved config and the sweep, so :func:`load`,
    ``resume=True`` (with the same dict), ``hexsweep serve`` and ``plot``
    work on it as on a file's.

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
    ``df.attrs["manifest"]``; :func:`load` reads the same DataFrame back
    from the folder later.

    ``frame=False`` (with ``out``; without, a :class:`ConfigError`) is for
    sweeps larger than memory: the run keeps a chunk at a time, as the
    CLI's, writes the same folder, and returns the summary alone, the dict
    ``df.attrs`` would be (counts by status and verdict, ``dt``/``dt_min``
    /``dt_max``, ``wall_s``, ``out``, ...); read the rows with
    :func:`iter_chunks` (a chunk at a time) or :func:`load`.

    ``output_format="parquet"`` (with ``out``) writes the rows as
    results.parquet instead of results.csv (``--output-format parquet``):
    the same columns, every cell the same value, written from the verified
    CSV once the run is complete, its checksum in the manifest; a fraction
    of the size for large sweeps, and read by ``pandas.read_parquet``.
    :func:`load`, :func:`iter_chunks`, ``resume``, ``hexsweep merge``,
    ``plot`` and ``serve`` read either; pyarrow is not needed to write it,
    nor to :func:`load` it. None: ``"csv"``, or with ``resume`` the
    interrupted run's.
    """
    engine = _default_engine(backend, precision, threads)
    return _sweep_on(engine, config, out, points=points, dt=dt, progress=progress, force=force,
                     resume=resume, step_check=step_check, chunk=chunk, verify=verify,
                     full_record=full_record, frame=frame, output_format=output_format)


def estimate(
    points: Any = None,
    config: ConfigLike = None,
    *,
    backend: str = "auto",
    precision: str = "f32",
    dt: Union[float, str, None] = None,
    threads: Optional[int] = None,
    step_check: bool = True,
    passthrough: Optional[Sequence[Any]] = None,
) -> Dict[str, Any]:
    """What :func:`run` of ``points`` (or, with ``points=None``,
    :func:`sweep` of the config's ``[sweep]`` table) would take on the
    engine, before it runs: the CLI's ``sweep --dry-run``. Computes none of
    the run: the engine's rate is measured on the first (at most 1024)
    rows for about 200 steps (a fraction of a second).

    Returns a dict: ``instances``; ``instance_steps_least`` and
    ``instance_steps_most`` (equal at a fixed step, the step check's reruns
    included in the most; with ``sim.dt = "auto"`` the three levels every
    row runs, and every level down to ``sim.dt_min``); the measured
    ``instance_steps_per_s``; ``seconds_least`` and ``seconds_most`` at
    that rate; ``engine`` and ``engine_choice`` (what ``auto`` took, and
    why); ``setup_s`` (the engine's set-up, when this call made it: not in
    the seconds). Arguments as :func:`run`'s."""
    engine = _default_engine(backend, precision, threads)
    return _estimate_on(engine, points, config, pd=_pd, dt=dt, step_check=step_check, passthrough=passthrough)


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
    return _simulate_on(config, trace_every, overrides)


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


def __dir__() -> List[str]:
    """``dir(hexsweep)``: the API (``__all__``), without the modules and
    names the package uses inside (``np``, ``os``, ``Any``...)."""
    return sorted(set(__all__) | {"__version__", "dask"})
