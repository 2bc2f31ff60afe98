"""The time series of many robots (:func:`hexsweep.traces`): which trace
columns, and the native result as an ``xarray.Dataset`` or a dict of
NumPy arrays."""

from __future__ import annotations

import difflib
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _native
from ._frame import ACCURACIES, INDEX_EVIDENCE, STATUSES
from ._native import ConfigError
from ._points import Points

#: The trace's columns, as ``simulate(trace_every=N)["trace"]`` has them.
TRACE_COLUMNS: Tuple[str, ...] = tuple(_native.TRACE_COLUMNS)
#: The legs of the robot (the ``leg`` dimension).
N_LEGS = 6
#: The per-leg quantities, in a leg's order (``xH`` is ``xH_0 … xH_5``).
LEG_QUANTITIES: Tuple[str, ...] = tuple(c[: -len("_0")] for c in TRACE_COLUMNS[1:] if c.endswith("_0"))

#: Units of the trace columns (``<name>_<leg>``, legs 0-5).
TRACE_UNITS = {
    "t": "s",
    "xHd": "m", "yHd": "m", "xH": "m", "yH": "m",
    "xFd": "m", "yFd": "m", "xF": "m", "yF": "m",
    "th1d": "rad", "th2d": "rad", "th1": "rad", "th2": "rad",
    "tauC1": "N·m", "tauC2": "N·m", "taum1": "N·m", "taum2": "N·m",
    "Fx": "N", "Fy": "N", "contact": "0/1",
}

#: A variable of the result: its name, its columns' positions in
#: TRACE_COLUMNS, and whether it has the leg dimension.
Plan = List[Tuple[str, List[int], bool]]


def plan(columns: Optional[Sequence[str]]) -> Plan:
    """The variables of ``columns`` (None: ``t`` and every per-leg
    quantity): a per-leg name (``xH``) is one variable over the legs, a
    column of one leg (``xH_2``) or ``t`` one without."""
    if isinstance(columns, str):
        columns = [columns]
    names = ["t", *LEG_QUANTITIES] if columns is None else [str(c) for c in columns]
    if not names:
        raise ConfigError("columns: expected at least one trace column")
    out: Plan = []
    for name in names:
        if any(name == p[0] for p in out):
            raise ConfigError(f'columns: "{name}" appears twice')
        if name in LEG_QUANTITIES:
            first = TRACE_COLUMNS.index(f"{name}_0")
            step = len(LEG_QUANTITIES)
            out.append((name, [first + step * leg for leg in range(N_LEGS)], True))
        elif name in TRACE_COLUMNS:
            out.append((name, [TRACE_COLUMNS.index(name)], False))
        else:
            known = {c.lower(): c for c in reversed(["t", *LEG_QUANTITIES, *TRACE_COLUMNS])}
            near = difflib.get_close_matches(name.lower(), list(known), n=1)
            hint = f' (did you mean "{known[near[0]]}"?)' if near else ""
            raise ConfigError(
                f'columns: "{name}" is not a trace column{hint}; expected "t", a per-leg quantity '
                f"({', '.join(LEG_QUANTITIES)}) or one leg's column such as \"xH_0\""
            )
    return out


def _xarray() -> Any:
    """The xarray module, or None where it is not installed."""
    try:
        import xarray  # type: ignore

        return xarray
    except ImportError:
        return None


def result(raw: Dict[str, Any], p: Plan, pts: Points, every: int) -> Any:
    """The native traces as an ``xarray.Dataset`` (dims ``instance`` ×
    ``time``, and ``leg`` for a per-leg variable), or without xarray a dict
    of NumPy arrays of shape (instances, times[, legs])."""
    data = raw["data"]
    arrays: Dict[str, np.ndarray] = {}
    at = 0
    for name, pos, leg in p:
        block = data[:, :, at: at + len(pos)]
        arrays[name] = np.ascontiguousarray(block if leg else block[:, :, 0])
        at += len(pos)
    times = data.shape[1]
    step = np.arange(times, dtype=np.int64) * every
    per_instance = {
        "dt": np.asarray(raw["dt"]),
        "status": np.asarray(STATUSES)[np.asarray(raw["status"])],
        "stopped_at": np.asarray(raw["stopped_at"]),
        "samples": np.asarray(raw["rows"], dtype=np.int64),
    }
    # sim.dt = "auto": each robot's refinement verdict, as a sweep's rows
    if "accuracy" in raw:
        per_instance["accuracy"] = np.asarray(raw["accuracy"], dtype=str)
        per_instance["err_est"] = np.asarray(raw["err_est"], dtype=np.float64)
        per_instance["err_index"] = np.asarray(raw["err_index"], dtype=str)
        per_instance["nonconv"] = np.asarray(raw["nonconv"], dtype=str)
        for name in INDEX_EVIDENCE:
            verdict = name.endswith("_verdict")
            per_instance[name] = np.asarray(raw[name], dtype=str if verdict else np.float64)
    instance = np.arange(pts.n) if pts.index is None else np.asarray(pts.index)
    xr = _xarray()
    if xr is None:
        out: Dict[str, np.ndarray] = dict(arrays)
        out.update(per_instance, instance=instance, step=step)
        if raw["time"] is not None:
            out["time"] = np.asarray(raw["time"])
        return out
    dims = {True: ("instance", "time", "leg"), False: ("instance", "time")}
    data_vars: Dict[str, Any] = {}
    for name, pos, leg in p:
        unit = TRACE_UNITS.get(name.rsplit("_", 1)[0] if name not in TRACE_UNITS else name, "")
        data_vars[name] = (dims[leg], arrays[name], {"units": unit})
    units = {"dt": "s", "stopped_at": "s"}
    for k, v in per_instance.items():
        data_vars[k] = (("instance",), v, {"units": units[k]} if k in units else {})
    coords: Dict[str, Any] = {"instance": instance, "step": (("time",), step)}
    if raw["time"] is not None:
        coords["time"] = (("time",), np.asarray(raw["time"]), {"units": "s"})
    if any(leg for _, _, leg in p):
        coords["leg"] = np.arange(N_LEGS)
    for k, c in zip(pts.keys, pts.columns):
        coords[k] = (("instance",), np.asarray(c))
    attrs: Dict[str, Any] = {"every": every}
    if "accuracy" in per_instance:
        for acc in ACCURACIES:
            attrs[acc] = int(np.count_nonzero(per_instance["accuracy"] == acc))
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)
