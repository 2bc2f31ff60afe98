"""hexsweep from Python: NumPy in, pandas out, the same numbers as the CLI.

Batched simulation of planar hexapod robots under cascade control (the model
of docs/MODEL.md), on every CPU core, on the GPU through wgpu, or on the f64
reference. The functions call the Rust library in-process (never the
``hexsweep`` binary) and release the GIL while they compute.

    >>> import numpy as np, hexsweep
    >>> df = hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 8)},
    ...                   {"sim.dt": 1e-4}, backend="cpu")
    >>> df[["control.kf_low", "E_av", "status"]]

Functions: :func:`run` (arrays of parameters), :func:`sweep` (a config's
``[sweep]`` table, optionally into an output folder like ``hexsweep sweep``),
:func:`simulate` (one robot, optionally its trace), :func:`keys`,
:func:`backends`; the :class:`Config` class; the :class:`ConfigError`
exception (a ``ValueError`` whose message is the CLI's one-line message).
"""

from __future__ import annotations

import json
import os
import sys
import warnings as _warnings
from typing import Any, Dict, Mapping, Optional, Union

import numpy as np

from . import _native
from ._keys import KEY_DOCS
from ._native import ConfigError, IntegrityError

__all__ = [
    "run",
    "sweep",
    "simulate",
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
]

__version__ = "0.1.0"

#: The eight indices of docs/MODEL.md section 9, in results.csv's order.
INDEX_NAMES = tuple(_native.INDEX_NAMES)
#: The columns of a refined run (``sim.dt = "auto"``): the step each row was
#: computed at, its accuracy verdict, the largest estimated relative error of
#: its indices and which index, the non-convergent indices.
EVIDENCE_COLUMNS = ("dt", "accuracy", "err_est", "err_index", "nonconv")

#: The accuracy verdicts of a refined row (the categories of ``accuracy``).
ACCURACIES = ("within_rtol", "unconverged", "non_convergent")

#: The statuses an instance ends with (the categories of the ``status`` column).
STATUSES = ("ok", "diverged", "fallen")
_SECTIONS = ("robot", "body", "ground", "gait", "control", "sim")
_KEY_KINDS = {k: kind for k, kind, _ in _native.keys()}

try:  # pandas is optional: without it, results are dicts of NumPy arrays
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None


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

_LAST_RUN: Dict[str, Any] = {}


def last_run() -> Optional[Dict[str, Any]]:
    """The full record of the last :func:`run` or :func:`sweep` of this
    process (what manifest.json holds), or None before the first."""
    m = _LAST_RUN.get("manifest")
    return None if m is None else json.loads(m)


def _finish(raw: Dict[str, Any]) -> None:
    """Pops the record and the warnings of a native call's dict: the record
    kept for :func:`last_run`, each warning raised with ``warnings.warn``."""
    _LAST_RUN["manifest"] = raw.pop("__manifest__", None)
    for kind, message in raw.pop("__warnings__", []):
        _warnings.warn(message, _WARNING_CLASSES.get(kind, HexsweepWarning), stacklevel=4)


# ---------------------------------------------------------------- Config


def _dotted(name: str) -> str:
    """``control_kp`` -> ``control.kp`` (a dotted key is kept)."""
    if "." in name:
        return name
    section, sep, rest = name.partition("_")
    if sep and section in _SECTIONS:
        return f"{section}.{rest}"
    return name


def _assignment(key: str, value: Any) -> str:
    """A ``KEY=VALUE`` override as the CLI's ``--set`` takes it."""
    if isinstance(value, str):
        return f"{key}={value}"
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{key}: expected a number, got {value!r}")
    if isinstance(value, (int, np.integer)):
        return f"{key}={int(value)}"
    if isinstance(value, (float, np.floating)):
        return f"{key}={float(value)!r}"
    raise TypeError(f"{key}: expected a number or a string, got {type(value).__name__}")


class Config:
    """A hexsweep configuration (the keys of docs/MODEL.md section 12).

    ``Config()`` holds the defaults (the paper's robot); ``Config(path)`` or
    ``Config.load(path)`` reads and validates a TOML file exactly as the CLI
    does. Configs are immutable: :meth:`with_` returns a changed copy.

    >>> cfg = hexsweep.Config.load("configs/paper.toml").with_(control_kp=1500)
    >>> cfg = cfg.with_({"sim.dt": 1e-4, "gait.profile": "sinusoid"})
    >>> cfg["control.kp"], cfg.to_dict()["sim.dt"]
    """

    __slots__ = ("_native",)

    def __init__(self, path: Union[str, os.PathLike, None] = None):
        self._native = (
            _native.NativeConfig() if path is None else _native.NativeConfig.load(os.fspath(path))
        )

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> "Config":
        """Reads and validates a TOML config; raises :class:`ConfigError`."""
        return cls(path)

    @classmethod
    def from_toml(cls, text: str, file: str = "<string>") -> "Config":
        """Parses and validates TOML text; ``file`` names it in errors."""
        c = cls.__new__(cls)
        c._native = _native.NativeConfig.from_toml(text, file)
        return c

    def with_(self, overrides: Optional[Mapping[str, Any]] = None, /, **kw: Any) -> "Config":
        """A copy with overrides: a dict of dotted keys and/or keywords with
        the first dot written as ``_`` (``control_kp=1500`` is
        ``control.kp``). Applied and validated as the CLI's ``--set`` (the
        same error messages); ``sim_dt="auto"`` refines each instance on its own evidence."""
        items = list((overrides or {}).items()) + [(_dotted(k), v) for k, v in kw.items()]
        sets = [_assignment(k, v) for k, v in items]
        c = Config.__new__(Config)
        c._native = self._native.with_sets(sets)
        return c

    def validate(self) -> "Config":
        """Validates the config (raises :class:`ConfigError`); returns it."""
        self._native.validate()
        return self

    def to_dict(self) -> Dict[str, Union[float, str]]:
        """Every key and its value (``sim.dt`` is ``"auto"`` for per-instance refinement)."""
        return dict(self._native.to_dict())

    def __getitem__(self, key: str) -> Union[float, str]:
        return self._native.get(_dotted(key))

    @property
    def file(self) -> Optional[str]:
        """The file the config was read from (None for the defaults)."""
        return self._native.file

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Config) and self._native == other._native

    def __repr__(self) -> str:
        return f"hexsweep.Config({self.file!r})" if self.file else "hexsweep.Config()"


def _as_config(config: Any) -> Config:
    if config is None:
        return Config()
    if isinstance(config, Config):
        return config
    if isinstance(config, (str, os.PathLike)):
        return Config.load(config)
    if isinstance(config, Mapping):
        return Config().with_(dict(config))
    raise TypeError(
        f"config: expected a path, a dict of overrides or a hexsweep.Config, got {type(config).__name__}"
    )


def _with_dt(cfg: Config, dt: Any) -> Config:
    return cfg if dt is None else cfg.with_({"sim.dt": dt})


# ---------------------------------------------------------------- keys, backends


def keys() -> "Any":
    """Every config key with its kind, default, unit, meaning and rule (a
    DataFrame indexed by key; a list of dicts without pandas)."""
    rows = []
    for k, kind, default in _native.keys():
        unit, meaning, rule = KEY_DOCS.get(k, ("", "", ""))
        rows.append(
            {"key": k, "kind": kind, "default": default, "unit": unit, "meaning": meaning, "rule": rule}
        )
    if _pd is None:
        return rows
    return _pd.DataFrame(rows).set_index("key")


def backends() -> list:
    """The backends and the GPU adapters wgpu finds: a list of dicts with
    ``kind`` (``cpu``, ``reference`` or ``gpu``, the values ``backend=``
    takes) and ``name``; a GPU adapter's dict also holds what ``hexsweep
    info --json`` reports (index, backend, device_type, shader_f64, ...)."""
    out = [{"kind": "cpu", "name": "cpu"}, {"kind": "reference", "name": "reference"}]
    for a in json.loads(_native.adapters_json()):
        out.append({"kind": "gpu", **a})
    return out


# ---------------------------------------------------------------- grids


def grid(axes: Mapping[str, Any]) -> Dict[str, np.ndarray]:
    """The points of the product of ``axes`` (config key -> values), the
    first axis varying slowest as in a ``[sweep]`` grid: a dict of 1-D
    arrays for :func:`run`, e.g. ``grid({"control.kf_low": a,
    "control.kf_high": b})``."""
    if not axes:
        raise ValueError("grid: expected at least one axis")
    keys = [str(k) for k in axes]
    values = [np.asarray(v).ravel() for v in axes.values()]
    for k, v in zip(keys, values):
        if v.size == 0:
            raise ValueError(f'grid: axis "{k}" has no values')
    mesh = np.meshgrid(*values, indexing="ij")
    return {k: m.ravel() for k, m in zip(keys, mesh)}


def to_xarray(df: Any, dims: Any):
    """A result back on its grid: an ``xarray.Dataset`` with ``dims`` (the
    grid's keys, e.g. ``["control.kf_low", "control.kf_high"]``) as
    coordinates and every other column as a variable, for
    ``plt.pcolormesh``. Without xarray, a dict of NumPy arrays: each
    ``dims`` key's sorted values, and each other column shaped by them
    (NaN, or None for text, where the grid has no row)."""
    dims = [dims] if isinstance(dims, str) else list(dims)
    missing = [d for d in dims if d not in df.columns]
    if missing:
        raise ValueError(f"to_xarray: no column {missing[0]!r} in the result")
    try:
        import xarray  # type: ignore  # noqa: F401

        return df.reset_index().set_index(dims).to_xarray()
    except ImportError:
        pass
    coords = [np.unique(df[d].to_numpy()) for d in dims]
    shape = tuple(len(c) for c in coords)
    at = tuple(np.searchsorted(c, df[d].to_numpy()) for c, d in zip(coords, dims))
    out: Dict[str, Any] = {d: c for d, c in zip(dims, coords)}
    for col in df.columns:
        if col in dims:
            continue
        v = df[col].to_numpy()
        numeric = v.dtype.kind in "fiub"
        a = np.full(shape, np.nan if numeric else None, dtype=np.float64 if numeric else object)
        a[at] = v
        out[col] = a
    return out


# ---------------------------------------------------------------- points


def _points_columns(points: Any):
    """(keys, columns, n): one float64 array or list of str per key."""
    if _pd is not None and isinstance(points, _pd.DataFrame):
        items = [(str(c), points[c].to_numpy()) for c in points.columns]
    elif isinstance(points, Mapping):
        items = [(str(k), v) for k, v in points.items()]
    else:
        raise TypeError(
            f"points: expected a dict of config key -> array or a DataFrame, got {type(points).__name__}"
        )
    if not items:
        raise ValueError("points: expected at least one config key")
    arrays = []
    n = None
    first = None
    for k, v in items:
        profile = _KEY_KINDS.get(k) == "profile"
        if isinstance(v, str) or (not isinstance(v, np.ndarray) and np.ndim(v) == 0):
            arrays.append((k, v, True))
            continue
        a = np.asarray(v)
        if a.ndim != 1:
            raise ValueError(f'points["{k}"] has shape {a.shape}: expected a 1-D array or a scalar')
        if n is None:
            n, first = len(a), k
        elif len(a) != n:
            raise ValueError(f'points["{k}"] has {len(a)} rows, the others {n}')
        arrays.append((k, a, False))
    n = 1 if n is None else n
    keys, columns = [], []
    for k, v, scalar in arrays:
        profile = _KEY_KINDS.get(k) == "profile"
        a = np.full(n, v, dtype=object) if scalar else v
        kind = np.asarray(a).dtype.kind if not scalar else None
        if profile:
            vals = [x for x in (a.tolist() if hasattr(a, "tolist") else list(a))]
            bad = [x for x in vals if not isinstance(x, str)]
            if bad:
                raise ValueError(
                    f'points["{k}"] has a value of type {type(bad[0]).__name__}: expected "cycloid" or "sinusoid"'
                )
            columns.append(vals)
        else:
            if scalar:
                if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
                    if k in _KEY_KINDS:
                        raise ValueError(f'points["{k}"] is {v!r} ({type(v).__name__}): expected a number')
                    columns.append([str(v)] * n)
                    keys.append(k)
                    continue
                col = np.full(n, float(v), dtype=np.float64)
            elif kind in "iuf":
                col = np.ascontiguousarray(a, dtype=np.float64)
            elif k not in _KEY_KINDS:
                # an unknown key: the library names it (with a did-you-mean)
                col = [str(x) for x in a.tolist()]
            else:
                raise ValueError(f'points["{k}"] has dtype {a.dtype}: expected numbers (float or int)')
            columns.append(col)
        keys.append(k)
    return keys, columns, n


#: A call shows progress (by default) only once it has run this long, so a
#: loop of small calls prints nothing.
PROGRESS_AFTER_S = 2.0


def _progress_callback(progress: Optional[bool], total_label: str = "instance-steps"):
    """A callable(done, total) and a closer, or (None, noop). With the
    default (``progress=None`` in a terminal or notebook) nothing is shown
    until the call has run :data:`PROGRESS_AFTER_S` seconds; ``True`` shows
    it at once. The total grows as the refinement and the checks announce
    their work, so the bar covers the whole call."""
    explicit = progress is True
    if progress is None:
        progress = _interactive()
    if not progress:
        return None, lambda: None
    import time

    t0 = time.perf_counter()
    state: Dict[str, Any] = {}

    def due() -> bool:
        return explicit or time.perf_counter() - t0 >= PROGRESS_AFTER_S

    try:
        from tqdm.auto import tqdm  # type: ignore

        def cb(done, total):
            if "b" not in state:
                if not due():
                    return
                state["b"] = tqdm(total=total, unit="step", unit_scale=True, desc="hexsweep")
            b = state["b"]
            if b.total != total:
                b.total = total
            b.update(done - b.n)

        def close():
            if "b" in state:
                state["b"].close()

        return cb, close
    except ImportError:

        def cb(done, total):
            if not due():
                return
            state["shown"] = True
            sys.stderr.write(f"\rhexsweep: {100.0 * done / max(total, 1):5.1f} % of {total} {total_label}")
            sys.stderr.flush()

        def close():
            if state.get("shown"):
                sys.stderr.write("\n")

        return cb, close


def _interactive() -> bool:
    if "ipykernel" in sys.modules:
        return True
    try:
        return sys.stderr.isatty()
    except Exception:  # pragma: no cover
        return False


def _frame(columns: Dict[str, Any], attrs: Dict[str, Any]):
    """A DataFrame (or a dict of arrays without pandas) of results.csv's
    columns, status as a categorical."""
    if _pd is None:
        out = {}
        for k, v in columns.items():
            if k == "status":
                v = np.asarray(STATUSES)[v]
            elif isinstance(v, list):
                v = np.asarray(v, dtype=str)
            out[k] = v
        out["__attrs__"] = attrs
        return out
    codes = columns.pop("status")
    data = {}
    for k, v in columns.items():
        if isinstance(v, list):
            data[k] = _pd.Categorical(v, categories=["cycloid", "sinusoid"]) if _KEY_KINDS.get(k) == "profile" else v
        else:
            data[k] = v
    status = _pd.Categorical.from_codes(codes.astype(np.int8), categories=list(STATUSES))
    df = _pd.DataFrame(data)
    pos = list(df.columns).index("stopped_at")
    df.insert(pos, "status", status)
    df.index.name = "id"
    df.attrs.update(attrs)
    return df


def _ordered(keys, key_cols, raw):
    cols: Dict[str, Any] = {}
    for k, c in zip(keys, key_cols):
        cols[k] = c
    for name in INDEX_NAMES:
        cols[name] = raw[name]
    cols["status"] = raw["status"]
    cols["stopped_at"] = raw["stopped_at"]
    cols["min_clearance"] = raw["min_clearance"]
    # sim.dt = "auto": each row's step and accuracy evidence (as results.csv)
    for name in EVIDENCE_COLUMNS:
        if name in raw:
            v = raw[name]
            cols[name] = _pd.Categorical(v, categories=list(ACCURACIES)) if name == "accuracy" and _pd is not None else v
    return cols


# ---------------------------------------------------------------- run


def run(
    points: Any,
    config: Any = None,
    *,
    backend: str = "auto",
    precision: str = "f32",
    dt: Union[float, str, None] = None,
    threads: Optional[int] = None,
    progress: Optional[bool] = None,
    step_check: bool = True,
):
    """Simulates one instance per point and returns results.csv's columns.

    Parameters
    ----------
    points : dict or pandas.DataFrame
        Config key -> 1-D array (all of one length) or scalar (broadcast),
        e.g. ``{"control.kf_low": np.linspace(0.2, 0.9, 64), "control.kp":
        1500}``; or a DataFrame whose columns are config keys. Numbers must
        be finite; ``gait.profile`` takes "cycloid"/"sinusoid" strings;
        ``sim.*`` keys are global and go in ``config``.
    config : str, os.PathLike, dict or Config, optional
        A TOML file, a dict of dotted-key overrides of the defaults, or a
        :class:`Config` (default: the paper's robot).
    backend : {"auto", "cpu", "gpu", "reference"}
        As the CLI's ``--backend``: ``auto`` takes a hardware GPU when one
        exists, else the CPU backend.
    precision : {"f32", "f64"}
        The GPU engine's arithmetic.
    dt : float or "auto", optional
        Overrides ``sim.dt`` (``"auto"``: the step ladder on a sample).
    threads : int, optional
        CPU threads of the cpu backend (default: all cores).
    progress : bool, optional
        A progress bar (tqdm when installed); default on in a terminal or
        notebook.
    step_check : bool
        The step-size check of the CLI's sweeps (default on): 32 sampled
        points rerun at dt/2 and dt/4; its report (per index the estimated
        relative error per sampled id, the non-convergent pairs, the status
        changes, ``converged``, ``verdict``) goes to ``df.attrs["step_check"]``
        as manifest.json's ``step_check`` (docs/MODEL.md §11).

    Returns
    -------
    pandas.DataFrame
        Index ``id`` (the row of ``points``); the given keys (float64, or a
        categorical for ``gait.profile``); the eight indices ``E_av`` (J/m),
        ``T_L`` (N·m·s^½/m), ``F_L`` (N·s^½/m), ``tau_p`` (N·m), ``eps_xH``,
        ``eps_yH``, ``eps_xF``, ``eps_yF`` (m), NaN for stopped instances;
        ``status`` (categorical: ok, diverged, fallen); ``stopped_at`` (s,
        NaN for ok); ``min_clearance`` (m). All float64, the same values as
        ``hexsweep sweep --points`` writes to results.csv. ``df.attrs``:
        backend, dt, wall_s, instances, instance_steps,
        instance_steps_per_s, step_ladder, step_check. Without pandas: a dict of NumPy
        arrays (``status`` as strings) with ``"__attrs__"``.

    Raises
    ------
    ConfigError
        A bad key or value (the CLI's one-line message; rows are numbered as
        the lines of a points CSV: row i is ``line i+2``).
    ValueError
        Arrays of different lengths, not 1-D, or of a non-numeric dtype.
    KeyboardInterrupt
        Ctrl-C, within about a second (the run is checked between chunks).
    """
    sim = _default_engine(backend, precision, threads)
    return _run_on(sim, points, config, dt=dt, progress=progress, step_check=step_check)


def _run_on(engine, points, config, *, dt, progress, step_check):
    cfg = _with_dt(_as_config(config), dt)
    keys, columns, n = _points_columns(points)
    cb, close = _progress_callback(progress)
    try:
        raw = dict(
            _native.run(
                engine,
                cfg._native,
                keys,
                columns,
                n,
                cb,
                32 if step_check else 0,
            )
        )
    finally:
        close()
    _finish(raw)
    attrs = dict(raw.pop("__attrs__"))
    attrs["config"] = cfg.file
    return _frame(_ordered(keys, columns, raw), attrs)


_ENGINES: Dict[Any, Any] = {}


def _default_engine(backend: str, precision: str, threads: Optional[int]):
    """The engine of (backend, precision, threads), made once per process
    (one adapter probe) and kept warm for the module-level functions."""
    key = (str(backend), str(precision), int(threads or 0))
    e = _ENGINES.get(key)
    if e is None:
        e = _native.NativeEngine(*key)
        _ENGINES[key] = e
    return e


class Simulator:
    """A reusable simulator: the engine chosen once (one probe of the GPU
    adapters), its GPU device and buffers or its thread pool kept warm, and
    a base config; call :meth:`run`, :meth:`sweep` and :meth:`simulate` as
    often as needed (an optimiser's loop, a notebook).

    Parameters
    ----------
    config : str, os.PathLike, dict or Config, optional
        The base config of every call (a call's own ``config`` replaces it).
    backend : {"auto", "cpu", "gpu", "reference"}
        As the CLI's ``--backend``.
    precision : {"f32", "f64"}
        The GPU engine's arithmetic.
    threads : int, optional
        CPU threads of the cpu backend (default: all cores).
    step_check : bool
        The sampled step check of a fixed ``sim.dt`` (32 points rerun at
        dt/2 and dt/4: about 7 times the cost of a small call); with
        ``sim.dt = "auto"`` every row has its own verdict instead.
    """

    def __init__(self, config: Any = None, *, backend: str = "auto", precision: str = "f32",
                 threads: Optional[int] = None, step_check: bool = True):
        self.config = _as_config(config)
        self.step_check = bool(step_check)
        self._engine = _native.NativeEngine(str(backend), str(precision), int(threads or 0))

    @property
    def backend(self) -> str:
        """The engine, in one line."""
        return self._engine.describe()

    def __repr__(self) -> str:
        return f"Simulator({self.backend})"

    def run(self, points: Any, config: Any = None, *, dt: Union[float, str, None] = None,
            progress: Optional[bool] = None, step_check: Optional[bool] = None):
        """As :func:`run`, on this simulator's engine and config."""
        check = self.step_check if step_check is None else bool(step_check)
        cfg = self.config if config is None else config
        return _run_on(self._engine, points, cfg, dt=dt, progress=progress, step_check=check)

    def sweep(self, config_path: Union[str, os.PathLike], out: Union[str, os.PathLike, None] = None, **kw: Any):
        """As :func:`sweep`, on this simulator's engine."""
        kw.setdefault("step_check", self.step_check)
        return _sweep_on(self._engine, config_path, out, **kw)

    def simulate(self, config: Any = None, *, trace_every: Optional[int] = None, **overrides: Any):
        """As :func:`simulate` (one robot on the f64 reference), from this
        simulator's config."""
        return simulate(self.config if config is None else config, trace_every=trace_every, **overrides)


def sweep(
    config_path: Union[str, os.PathLike],
    out: Union[str, os.PathLike, None] = None,
    *,
    points: Union[str, os.PathLike, None] = None,
    backend: str = "auto",
    precision: str = "f32",
    dt: Union[float, str, None] = None,
    threads: Optional[int] = None,
    progress: Optional[bool] = None,
    force: bool = False,
    resume: bool = False,
    step_check: bool = True,
    chunk: Optional[int] = None,
):
    """Runs a config's ``[sweep]`` table (or the rows of a ``points`` CSV).

    Without ``out`` the sweep runs in memory (as :func:`run`). With ``out``
    it runs through the library's sweep runner, exactly as ``hexsweep sweep
    CONFIG -o OUT``: durable chunks, results.csv, manifest.json, the plots
    and the step check (``step_check=False`` is ``--no-step-check``);
    ``force``/``resume``/``chunk`` are ``--force``/``--resume``/``--chunk``; Ctrl-C stops it after
    the current chunk (continue with ``resume=True``). Returns the same
    DataFrame as :func:`run`; with ``out``, ``df.attrs["manifest"]`` holds
    manifest.json.
    """
    engine = _default_engine(backend, precision, threads)
    return _sweep_on(engine, config_path, out, points=points, dt=dt, progress=progress, force=force,
                     resume=resume, step_check=step_check, chunk=chunk)


def _sweep_on(engine, config_path, out=None, *, points=None, dt=None, progress=None, force=False,
              resume=False, step_check=True, chunk=None):
    cfg = _with_dt(Config.load(config_path), dt)
    cb, close = _progress_callback(progress)
    try:
        raw = dict(
            _native.sweep(
                engine,
                cfg._native,
                None if points is None else os.fspath(points),
                None if out is None else os.fspath(out),
                force,
                resume,
                step_check,
                cb,
                None if chunk is None else int(chunk),
            )
        )
    finally:
        close()
    _finish(raw)
    attrs = dict(raw.pop("__attrs__"))
    keys = list(raw.pop("__keys__"))
    pcols = dict(raw.pop("__points__"))
    attrs["config"] = cfg.file
    if out is not None:
        attrs["files"] = list(raw.pop("__files__"))
        attrs["notes"] = list(raw.pop("__notes__"))
        mpath = os.path.join(os.fspath(out), "manifest.json")
        if os.path.exists(mpath):
            with open(mpath) as f:
                attrs["manifest"] = json.load(f)
    return _frame(_ordered(keys, [pcols[k] for k in keys], raw), attrs)


#: Units of the trace columns (``<name>_<leg>``, legs 0-5), see
#: :func:`simulate`.
TRACE_UNITS = {
    "t": "s",
    "xHd": "m", "yHd": "m", "xH": "m", "yH": "m",
    "xFd": "m", "yFd": "m", "xF": "m", "yF": "m",
    "th1d": "rad", "th2d": "rad", "th1": "rad", "th2": "rad",
    "tauC1": "N·m", "tauC2": "N·m", "taum1": "N·m", "taum2": "N·m",
    "Fx": "N", "Fy": "N", "contact": "0/1",
}


def simulate(config: Any = None, *, trace_every: Optional[int] = None, **overrides: Any):
    """Simulates one robot on the f64 reference (as ``hexsweep simulate``).

    ``config`` is a path, a dict of overrides or a :class:`Config`;
    keyword overrides take the first dot as ``_`` (``control_kp=1500``).

    Returns a dict: the eight indices (NaN when stopped), ``status``
    ("ok", "diverged" or "fallen"), ``stopped_at`` (s, NaN for ok),
    ``min_clearance`` (m), ``dt``, ``wall_s``. With ``trace_every=N`` it
    also holds ``"trace"``: a DataFrame of every N-th step (the columns of
    ``hexsweep simulate --trace``): ``t`` (s), then per leg i = 0..5
    ``xHd_i, yHd_i`` desired hip (m), ``xH_i, yH_i`` hip (m), ``xFd_i,
    yFd_i`` desired foot (m), ``xF_i, yF_i`` foot (m), ``th1d_i, th2d_i``
    desired joint angles (rad), ``th1_i, th2_i`` joint angles (rad),
    ``tauC1_i, tauC2_i`` demanded torques (N·m), ``taum1_i, taum2_i``
    applied torques (N·m), ``Fx_i, Fy_i`` ground force (N), ``contact_i``
    (1 in contact). Units also in :data:`TRACE_UNITS`.
    """
    cfg = _as_config(config)
    if overrides:
        cfg = cfg.with_(**overrides)
    r = dict(_native.simulate(cfg._native, None if trace_every is None else int(trace_every)))
    if "trace" in r:
        cols = list(r.pop("trace_columns"))
        arr = r.pop("trace")
        if _pd is not None:
            r["trace"] = _pd.DataFrame(arr, columns=cols)
        else:
            r["trace"] = {c: arr[:, i] for i, c in enumerate(cols)}
    return r
