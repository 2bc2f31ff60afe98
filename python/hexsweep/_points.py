"""Points from Python (a dict of arrays or a DataFrame) as the library takes
them, and the counts the functions take (``threads``, ``every``, ...):
every mistake a :class:`ConfigError` naming the argument."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Union

import numpy as np

from . import _native
from ._config import SECTIONS
from ._native import ConfigError

KEY_KINDS = {k: kind for k, kind, _ in _native.keys()}


def count(name: str, value: Any, *, of: str, minimum: int = 1, none: Optional[str] = None) -> Optional[int]:
    """``value`` as a count of ``of`` (an int, at least ``minimum``); None
    stays None where ``none`` says what it means. Anything else (a
    negative or zero count, a float, a bool) is a :class:`ConfigError`
    naming the argument."""
    if value is None and none is not None:
        return None
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not ok or int(value) < minimum:
        also = f" (None: {none})" if none else ""
        raise ConfigError(f"{name}={value!r}: expected a whole number of {of}, {minimum} or more{also}")
    return int(value)


def is_key_like(name: str) -> bool:
    """A config key, or a name that looks like one (``section.rest``, a
    misspelt key the library names with a did-you-mean)."""
    return name in KEY_KINDS or ("." in name and name.partition(".")[0] in SECTIONS)


@dataclass
class Points:
    """The points of a call: the keys and their columns (a float64 array,
    or a list of str for ``gait.profile``), the rows, and from a DataFrame
    its other columns (passed through) and its index."""

    keys: List[str]
    columns: List[Any]
    n: int
    #: The input's column names in order (keys and passed-through alike).
    order: List[str] = field(default_factory=list)
    #: Passed-through columns by name, untouched (pandas arrays).
    passthrough: Dict[str, Any] = field(default_factory=dict)
    #: The input DataFrame's index (None for a dict).
    index: Any = None


def _frame_items(points: Any, result_names: Any):
    """(items, order, passthrough, index) of a DataFrame."""
    names = [str(c) for c in points.columns]
    seen = set()
    for c in names:
        if c in seen:
            raise ConfigError(f'points: column "{c}" appears twice')
        seen.add(c)
    items, passthrough = [], {}
    for c, name in zip(points.columns, names):
        col = points[c]
        if is_key_like(name):
            if col.dtype.kind in "iuf" or str(col.dtype) in ("Float64", "Float32", "Int64", "Int32"):
                items.append((name, col.to_numpy(dtype=np.float64, na_value=np.nan)))
            else:
                items.append((name, col.to_numpy()))
        elif name in result_names:
            raise ConfigError(f'points: column "{name}" is a result column of its own: rename it to pass it through')
        else:
            passthrough[name] = col.array
    if not items:
        raise ConfigError(f"points: no column is a config key (columns: {', '.join(names) or 'none'})")
    return items, names, passthrough, points.index


def points_of(points: Any, pd: Any, result_names: Any = ()) -> Points:
    """The points of ``points`` (a dict of key -> array or scalar, or a
    DataFrame); shapes, lengths, dtypes and masks checked."""
    order: List[str] = []
    passthrough: Dict[str, Any] = {}
    index = None
    if pd is not None and isinstance(points, pd.DataFrame):
        items, order, passthrough, index = _frame_items(points, set(result_names))
    elif isinstance(points, Mapping):
        items = [(str(k), v) for k, v in points.items()]
    else:
        raise TypeError(
            f"points: expected a dict of config key -> array or a DataFrame, got {type(points).__name__}"
        )
    if not items:
        raise ConfigError("points: expected at least one config key")
    arrays = []
    n = None
    for k, v in items:
        if isinstance(v, np.ma.MaskedArray):
            raise ConfigError(
                f'points["{k}"] is a masked array: masked values cannot be simulated '
                "(drop those rows, or give a.filled(value))"
            )
        if isinstance(v, str) or (not isinstance(v, np.ndarray) and np.ndim(v) == 0):
            arrays.append((k, v, True))
            continue
        a = np.asarray(v)
        if a.ndim != 1:
            raise ConfigError(f'points["{k}"] has shape {a.shape}: expected a 1-D array or a scalar')
        if n is None:
            n = len(a)
        elif len(a) != n:
            raise ConfigError(f'points["{k}"] has {len(a)} rows, the others {n}')
        arrays.append((k, a, False))
    n = 1 if n is None else n
    keys, columns = [], []
    for k, v, scalar in arrays:
        columns.append(_column(k, v, scalar, n))
        keys.append(k)
    return Points(keys, columns, n, order, passthrough, index)


def _column(k: str, v: Any, scalar: bool, n: int) -> Union[np.ndarray, List[str]]:
    """One key's column: float64 numbers, or strings (``gait.profile``, or
    an unknown key's values, which the library names)."""
    if KEY_KINDS.get(k) == "profile":
        vals = [v] * n if scalar else list(v.tolist())
        bad = [x for x in vals if not isinstance(x, str)]
        if bad:
            raise ConfigError(
                f'points["{k}"] has a value of type {type(bad[0]).__name__}: expected "cycloid" or "sinusoid"'
            )
        return vals
    if scalar:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            if k in KEY_KINDS:
                raise ConfigError(f'points["{k}"] is {v!r} ({type(v).__name__}): expected a number')
            return [str(v)] * n
        return np.full(n, float(v), dtype=np.float64)
    if v.dtype.kind in "iuf":
        return np.ascontiguousarray(v, dtype=np.float64)
    if k not in KEY_KINDS:
        # an unknown key: the library names it (with a did-you-mean)
        return [str(x) for x in v.tolist()]
    raise ConfigError(f'points["{k}"] has dtype {v.dtype}: expected numbers (float or int)')
