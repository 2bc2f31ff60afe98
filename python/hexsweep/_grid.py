"""Grids: the points of a product (:func:`grid`), and a result back on its
grid (:func:`to_xarray`)."""

from __future__ import annotations

import math
from typing import Any, Dict, List, Mapping, Sequence, Union

import numpy as np

from ._native import ConfigError
from ._points import count, is_missing

#: The most values of a range axis (the library's most instances of a sweep).
MAX_STEPS = 50_000_000
#: The fields of a range axis, as a TOML ``[sweep]`` range has them.
RANGE_FIELDS = ("start", "stop", "steps", "scale")
_ACCEPTED = ("an axis is a 1-D sequence or array of numbers (or of profile names), a scalar, "
             "or a range dict {start, stop, steps[, scale: \"linear\" or \"log\"]}")


def _round12(v: float) -> float:
    """``v`` rounded to 12 significant digits (as the library's ranges)."""
    return float(f"{v:.11e}")


def linspace(key: str, r: Mapping[str, Any]) -> np.ndarray:
    """A range dict ``{start, stop, steps[, scale]}`` as its values: the
    meaning of a TOML ``[sweep]`` range (inclusive, the ends exact, the
    interior rounded to 12 significant digits, geometric with ``scale =
    "log"``). Bad fields, and values that collide after the rounding, are
    a :class:`ConfigError` naming the axis."""
    at = f'grid: axis "{key}"'
    unknown = [str(k) for k in r if k not in RANGE_FIELDS]
    if unknown:
        raise ConfigError(f'{at}: unknown range field "{unknown[0]}" (expected start, stop, steps, scale)')
    ends = []
    for f in ("start", "stop"):
        v = r.get(f)
        if v is None:
            raise ConfigError(f"{at}: a range needs start, stop and steps ({f} is missing)")
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(v)):
            raise ConfigError(f"{at}: {f}={v!r}: expected a finite number")
        ends.append(float(v))
    if r.get("steps") is None:
        raise ConfigError(f"{at}: a range needs start, stop and steps (steps is missing)")
    steps = count(f"{at}: steps", r["steps"], of="values", maximum=MAX_STEPS)
    scale = r.get("scale", "linear")
    if scale not in ("linear", "lin", "log"):
        raise ConfigError(f'{at}: scale={scale!r}: expected "linear" or "log"')
    start, stop = ends
    if scale == "log" and (start <= 0 or stop <= 0):
        raise ConfigError(f"{at}: a log-scaled axis needs start > 0 and stop > 0")
    f = np.arange(steps, dtype=np.float64) / max(steps - 1, 1)
    if scale == "log":
        v = np.exp(math.log(start) + (math.log(stop) - math.log(start)) * f)
    else:
        v = start + (stop - start) * f
    out = np.array([_round12(x) for x in v.tolist()], dtype=np.float64)
    out[0], out[-1] = start, stop
    return out


def _axis(key: str, v: Any) -> np.ndarray:
    """One axis's values: a range dict expanded, else a 1-D array of
    numbers or strings; anything else a :class:`ConfigError`."""
    if isinstance(v, Mapping):
        a = linspace(key, v)
        _distinct(key, a)
        return a
    try:
        a = np.asarray(v)
    except (ValueError, TypeError) as e:
        raise ConfigError(f'grid: axis "{key}" is not an array ({e}); {_ACCEPTED}') from None
    a = a.ravel()
    if a.dtype.kind == "O":
        for i, x in enumerate(a.tolist()):
            if is_missing(x):
                raise ConfigError(f'grid: axis "{key}" value {i} is missing ({x!r})')
            if isinstance(x, Mapping) or not isinstance(x, (str, int, float, np.integer, np.floating)) \
                    or isinstance(x, (bool, np.bool_)):
                raise ConfigError(f'grid: axis "{key}" value {i} is {x!r} ({type(x).__name__}); {_ACCEPTED}')
    elif a.dtype.kind not in "iufU":
        raise ConfigError(f'grid: axis "{key}" has dtype {a.dtype}; {_ACCEPTED}')
    if a.size == 0:
        raise ConfigError(f'grid: axis "{key}" has no values')
    _distinct(key, a)
    return a


def _distinct(key: str, a: np.ndarray) -> None:
    """No value twice on an axis (a point run twice), as a range whose
    values collide is refused."""
    values = a.tolist()
    if a.dtype.kind in "iuf":
        if len(np.unique(a)) == len(a):
            return  # the common case, without a loop in Python
    seen: Dict[Any, int] = {}
    for i, x in enumerate(values):
        if x in seen:
            raise ConfigError(
                f'grid: axis "{key}" has the value {x!r} twice (values {seen[x]} and {i}): each point '
                "would run twice (for a range: use fewer steps or a wider one)"
            )
        seen[x] = i


def grid(axes: Mapping[str, Union[Sequence[float], Sequence[str], np.ndarray, Mapping[str, Any]]]) -> Dict[str, np.ndarray]:
    """The points of the product of ``axes`` (config key -> values), the
    first axis varying slowest as in a ``[sweep]`` grid: a dict of 1-D
    arrays for :func:`run`, e.g. ``grid({"control.kf_low": a,
    "control.kf_high": b})``.

    An axis is a 1-D sequence or array of numbers (or of ``gait.profile``
    names), a scalar, or a range dict ``{"start": 0.2, "stop": 0.9,
    "steps": 8}`` (optionally ``"scale": "log"``), with the meaning of a
    TOML ``[sweep]`` range (inclusive linspace, the interior rounded to 12
    significant digits). No axis may hold a value twice. Bad input is a
    :class:`ConfigError` naming the axis."""
    if not isinstance(axes, Mapping):
        raise ConfigError(f"grid: expected a dict of config key -> values, got {type(axes).__name__}")
    if not axes:
        raise ConfigError("grid: expected at least one axis")
    keys = [str(k) for k in axes]
    values = [_axis(k, v) for k, v in zip(keys, axes.values())]
    mesh = np.meshgrid(*values, indexing="ij")
    return {k: m.ravel() for k, m in zip(keys, mesh)}


def to_xarray(df: Any, dims: Union[str, Sequence[str]]) -> Any:
    """A result back on its grid: an ``xarray.Dataset`` with ``dims`` (the
    grid's keys, e.g. ``["control.kf_low", "control.kf_high"]``) as
    coordinates and every other column as a variable, for
    ``plt.pcolormesh``. Without xarray, a dict of NumPy arrays: each
    ``dims`` key's sorted values, and each other column shaped by them
    (NaN, or None for text, where the grid has no row)."""
    dims = [dims] if isinstance(dims, str) else list(dims)
    missing = [d for d in dims if d not in df.columns]
    if missing:
        raise ConfigError(f"to_xarray: no column {missing[0]!r} in the result")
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

