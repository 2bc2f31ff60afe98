"""Points from Python (a dict of arrays or a DataFrame) as the library takes
them, and the counts the functions take (``threads``, ``every``, ...):
every mistake a :class:`ConfigError` naming the argument."""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass, field
from typing import Any, Dict, Iterator, List, Mapping, Optional, Union

import numpy as np

from . import _native
from ._config import SECTIONS
from ._native import ConfigError

KEY_KINDS = {k: kind for k, kind, *_ in _native.keys()}


#: The largest count a function takes (the library's counts are 64-bit).
MAX_COUNT = 2**63 - 1


def count(name: str, value: Any, *, of: str, minimum: int = 1, none: Optional[str] = None,
          maximum: int = MAX_COUNT) -> Optional[int]:
    """``value`` as a count of ``of`` (an int from ``minimum`` to
    ``maximum``); None stays None where ``none`` says what it means.
    Anything else (a negative, zero or huge count, a float, a bool) is a
    :class:`ConfigError` naming the argument."""
    if value is None and none is not None:
        return None
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not ok or not minimum <= int(value) <= maximum:
        also = f" (None: {none})" if none else ""
        raise ConfigError(
            f"{name}={value!r}: expected a whole number of {of}, {minimum} or more (at most {maximum}){also}"
        )
    return int(value)


def flag(name: str, value: Any, *, none: Optional[str] = None) -> Optional[bool]:
    """``value`` as a flag: True or False (a NumPy bool too); None stays
    None where ``none`` says what it means. Anything else (``1``, ``-1``,
    ``"yes"``, ``2.5``) is a :class:`ConfigError` naming the argument."""
    if value is None and none is not None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    also = f" (or None: {none})" if none else ""
    raise ConfigError(f"{name}={value!r}: expected True or False{also}")


def is_missing(x: Any) -> bool:
    """None, a float NaN, pandas' NA or NaT: a missing value."""
    if x is None:
        return True
    if isinstance(x, (float, np.floating)):
        return bool(np.isnan(x))
    return type(x).__name__ in ("NAType", "NaTType")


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
    #: The input's column labels in order (keys and passed-through alike;
    #: a passed-through label keeps its type, such as an int).
    order: List[Any] = field(default_factory=list)
    #: Passed-through columns by label, untouched (pandas arrays).
    passthrough: Dict[Any, Any] = field(default_factory=dict)
    #: The input DataFrame's index (None for a dict).
    index: Any = None


def resembled(name: str) -> Optional[str]:
    """What to say of a column whose name resembles a config key (another
    case, an underscore for its dot, no section, the paper's symbol, a near
    miss: the library's one rule), else None."""
    r = _native.resembled_key(name)
    if r is None:
        return None
    key, why = r
    said = f'points: column "{name}" looks like the key "{key}" ({why})'
    if KEY_KINDS.get(key) == "global":
        return f"{said}: {key} is global, set it in the config (or rename the column to keep it as a label)"
    return f'{said}: rename it to sweep that key, or pass passthrough=["{name}"] to keep it as a label'


def _labels(passthrough: Any, columns: List[Any]) -> set:
    """The ``passthrough=`` labels, each a column of the frame."""
    if passthrough is None:
        return set()
    if isinstance(passthrough, (str, bytes)) or not isinstance(passthrough, (list, tuple, set, frozenset)):
        raise ConfigError(f"passthrough={passthrough!r}: expected a list of column labels")
    for c in passthrough:
        if c not in columns:
            shown = ", ".join(str(x) for x in columns)
            raise ConfigError(f"passthrough: {c!r} is not a column of the points (columns: {shown})")
        if isinstance(c, str) and c in KEY_KINDS:
            raise ConfigError(f'passthrough: "{c}" is a config key: it is swept, not passed through')
    return set(passthrough)


def _frame_items(points: Any, result_names: Any, passthrough_labels: Any = None):
    """(items, order, passthrough, index) of a DataFrame: the key columns
    by name, the others passed through under their own labels (an int
    label stays an int). A column that resembles a key is an error unless
    ``passthrough_labels`` names it: a misnamed key would otherwise run
    every robot at the key's default."""
    labels = list(points.columns)
    if points.columns.has_duplicates:
        c = points.columns[points.columns.duplicated()][0]
        raise ConfigError(f'points: column "{c}" appears twice')
    forced = _labels(passthrough_labels, labels)
    items, passthrough = [], {}
    for c in labels:
        col = points[c]
        name = c if isinstance(c, str) else None
        if name is not None and name in result_names:
            raise ConfigError(f'points: column "{name}" is a result column of its own: rename it to pass it through')
        if c in forced:
            passthrough[c] = col.array
            continue
        why = resembled(name) if name is not None and not is_key_like(name) else None
        if why is not None:
            raise ConfigError(why)
        if name is not None and is_key_like(name):
            if col.dtype.kind in "iuf" or str(col.dtype) in ("Float64", "Float32", "Int64", "Int32"):
                items.append((name, col.to_numpy(dtype=np.float64, na_value=np.nan)))
            else:
                items.append((name, col.to_numpy()))
        else:
            passthrough[c] = col.array
    if not items:
        shown = ", ".join(str(c) for c in labels) or "none"
        raise ConfigError(f"points: no column is a config key (columns: {shown})")
    return items, labels, passthrough, points.index


def points_of(points: Any, pd: Any, result_names: Any = (), passthrough_labels: Any = None) -> Points:
    """The points of ``points`` (a dict of key -> array or scalar, or a
    DataFrame); shapes, lengths, dtypes and masks checked. A dict's keys
    are all config keys (a dict has no labels); ``passthrough_labels``
    names a DataFrame's label columns that resemble a key."""
    order: List[Any] = []
    passthrough: Dict[Any, Any] = {}
    index = None
    if pd is not None and isinstance(points, pd.DataFrame):
        items, order, passthrough, index = _frame_items(points, set(result_names), passthrough_labels)
    elif isinstance(points, Mapping):
        if passthrough_labels:
            raise ConfigError("passthrough: a dict of points has no labels (every key is a config key)")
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
        a = _as_array(k, v)
        if a.ndim != 1:
            raise ConfigError(f'points["{k}"] has shape {a.shape}: expected a 1-D array or a scalar')
        if n is None:
            n = len(a)
        elif len(a) != n:
            raise ConfigError(f'points["{k}"] has {len(a)} rows, the others {n}')
        arrays.append((k, a, False))
    n = 1 if n is None else n
    keys, columns = [], []
    with labelled_rows(index):
        for k, v, scalar in arrays:
            columns.append(_column(k, v, scalar, n))
            keys.append(k)
    return Points(keys, columns, n, order, passthrough, index)


_ROW = re.compile(r"\(row (\d+)([,)])")


@contextlib.contextmanager
def labelled_rows(index: Any) -> Iterator[None]:
    """A ConfigError raised inside that names a row by its position,
    ``(row 3)``, names it by the DataFrame's index label too, ``(row 3,
    index 'p3')``, when the frame's index is not the positions themselves."""
    try:
        yield
    except ConfigError as e:
        if index is None or _is_positions(index):
            raise
        msg = str(e)

        def named(m: Any) -> str:
            i = int(m.group(1))
            if not 0 <= i < len(index):
                return m.group(0)
            label = index[i]
            label = label.item() if isinstance(label, np.generic) else label  # 20, not np.int64(20)
            return f"(row {i}, index {label!r}{m.group(2)}"

        e.args = (_ROW.sub(named, msg),)
        raise


def _is_positions(index: Any) -> bool:
    """Whether a pandas index is 0, 1, ..., n-1 (a fresh frame's RangeIndex)."""
    return type(index).__name__ == "RangeIndex" and index.start == 0 and index.step == 1


def _as_array(k: str, v: Any) -> np.ndarray:
    """A column as an array; a ``gait.profile`` sequence keeps its objects
    (NumPy would make ``["cycloid", nan, 3]`` strings, hiding a missing
    value or a number)."""
    if KEY_KINDS.get(k) == "profile" and isinstance(v, (list, tuple)):
        if any(isinstance(x, (list, tuple, np.ndarray)) for x in v):
            return np.asarray(v, dtype=object)  # nested: not 1-D, refused as such
        a = np.empty(len(v), dtype=object)
        a[:] = list(v)
        return a
    return np.asarray(v)


def _column(k: str, v: Any, scalar: bool, n: int) -> Union[np.ndarray, List[str]]:
    """One key's column: float64 numbers, or strings (``gait.profile``, or
    an unknown key's values, which the library names). A missing value
    (None, NaN, pandas' NA) of a profile, or of a column of objects, is a
    :class:`ConfigError` naming the key, the row and that it is missing."""
    if KEY_KINDS.get(k) == "profile":
        vals = [v] * n if scalar else list(v.tolist())
        _check_values(k, vals, str, '"cycloid" or "sinusoid"')
        return vals
    if scalar:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            if k in KEY_KINDS:
                if is_missing(v):
                    raise ConfigError(f'points["{k}"] is missing ({v!r}): expected a number')
                raise ConfigError(f'points["{k}"] is {v!r} ({type(v).__name__}): expected a number')
            return [str(v)] * n
        return np.full(n, float(v), dtype=np.float64)
    if v.dtype.kind in "iuf":
        return np.ascontiguousarray(v, dtype=np.float64)
    if k not in KEY_KINDS:
        # an unknown key: the library names it (with a did-you-mean)
        return [str(x) for x in v.tolist()]
    if v.dtype.kind == "O":
        vals = v.tolist()
        _check_values(k, vals, (int, float, np.integer, np.floating), "a number")
        return np.asarray(vals, dtype=np.float64)
    raise ConfigError(f'points["{k}"] has dtype {v.dtype}: expected numbers (float or int)')


def _check_values(k: str, vals: List[Any], types: Any, expected: str) -> None:
    """Each of ``vals`` one of ``types`` (not a bool): else a
    :class:`ConfigError` naming the key and the row (its position from 0,
    as ``df.iloc``), and saying when the value is missing."""
    for row, x in enumerate(vals):
        if is_missing(x):
            raise ConfigError(f'points["{k}"] (row {row}) is missing ({x!r}): expected {expected}')
        if isinstance(x, types) and not isinstance(x, (bool, np.bool_)):
            continue
        raise ConfigError(
            f'points["{k}"] has a value of type {type(x).__name__} (row {row}, {x!r}): expected {expected}'
        )
