"""A config given as a dict of TOML tables, as the TOML text it stands for.

``{"sim": {"dt": 1e-4}, "control": {"kp": 1500}, "sweep": {"axes":
{"control.kf_low": {"start": 0.2, "stop": 0.9, "steps": 8}}}}`` is the
file ``[sim] dt = 1e-4 [control] kp = 1500 [sweep.axes] "control.kf_low" =
{ start = 0.2, stop = 0.9, steps = 8 }``: the library reads the text exactly
as it reads a file (the same validation, the same messages), its errors
naming :data:`DICT_FILE` instead of a path. A top-level dotted key
(``"control.kp": 1500``, ``"sweep.axes": {...}``) is its section's key. Only
the spelling is done here: what a key or value means is the library's.
"""

from __future__ import annotations

import json
import math
from typing import Any, Dict, List, Mapping

import numpy as np

from . import _native

#: What a config made from a dict is called in messages, as a file is by its path.
DICT_FILE = "<dict>"


def _bad(where: str, value: Any, message: str) -> Exception:
    """A ConfigError as the library words one: ``<dict>: KEY = VALUE: message``."""
    return _native.ConfigError(f"{DICT_FILE}: {where} = {value!r}: {message}")


def _string(s: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's; DEL escaped too)."""
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(v: Any, where: str) -> str:
    """One value as TOML: a number, a bool, a string, a list or a table."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, Mapping):
        return _table(v, where)
    if isinstance(v, (list, tuple, np.ndarray)):
        items = list(v.tolist()) if isinstance(v, np.ndarray) else list(v)
        return "[" + ", ".join(_value(x, f"{where}[{i}]") for i, x in enumerate(items)) + "]"
    if v is None:
        raise _bad(where, v, "no value (TOML has no null: leave the key out for its default)")
    raise _bad(where, v, f"expected a number, a string, a bool, a list or a dict, got {type(v).__name__}")


def _table(t: Mapping, where: str) -> str:
    """A table as an inline TOML table (``{ "k" = v, ... }``)."""
    parts = []
    for k, v in t.items():
        if not isinstance(k, str):
            raise _bad(f"{where}.{k!r}" if where else repr(k), v, "a key must be a string")
        parts.append(f"{_string(k)} = {_value(v, f'{where}.{k}' if where else k)}")
    return "{ " + ", ".join(parts) + " }" if parts else "{}"


def _sections(d: Mapping) -> Dict[str, Any]:
    """The dict's top level with each dotted key in its section
    (``"control.kp"`` -> ``control`` -> ``kp``); a key given twice (as
    ``"control.kp"`` and in ``"control"``) is refused."""
    out: Dict[str, Any] = {}
    for k, v in d.items():
        if not isinstance(k, str):
            raise _bad(repr(k), v, "a key must be a string")
        section, dot, rest = k.partition(".")
        if not dot:
            if k in out:
                if isinstance(out[k], dict) and isinstance(v, Mapping):
                    _merge(out[k], v, k)
                    continue
                raise _bad(k, v, "given twice")
            out[k] = dict(v) if isinstance(v, Mapping) else v
            continue
        table = out.setdefault(section, {})
        if not isinstance(table, dict):
            raise _bad(k, v, f"{section} is given as a value and as a table")
        _merge(table, {rest: v}, section)
    return out


def _merge(into: Dict[str, Any], more: Mapping, where: str) -> None:
    for k, v in more.items():
        if k in into:
            raise _bad(f"{where}.{k}", v, "given twice")
        into[k] = v


def toml_text(d: Mapping) -> str:
    """The TOML document a dict of tables stands for (one ``key = value``
    line per top-level entry, tables inline)."""
    lines: List[str] = []
    for k, v in _sections(d).items():
        lines.append(f"{_string(k)} = {_value(v, k)}")
    return "\n".join(lines) + "\n"


def is_document(d: Mapping) -> bool:
    """Whether a dict is a document of tables (a section, a ``[sweep]``,
    a list of axis values) rather than flat ``key -> scalar`` overrides."""
    return any(isinstance(v, (Mapping, list, tuple, np.ndarray)) for v in d.values())
