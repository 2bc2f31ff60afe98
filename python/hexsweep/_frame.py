"""A run's columns as a DataFrame (or a dict of arrays without pandas), with
the input's passed-through columns and index, and the lean ``df.attrs``."""

from __future__ import annotations

import json
from typing import Any, Dict, List, NamedTuple, Optional

import numpy as np

from . import _native
from ._config import Config
from ._points import KEY_KINDS, Points

#: The eight indices of docs/MODEL.md section 9, in results.csv's order.
INDEX_NAMES = tuple(_native.INDEX_NAMES)


class IndexUnit(NamedTuple):
    """An index's symbol and unit, as the CLI's plots label it (``τ_p``,
    ``N·m``)."""

    symbol: str
    unit: str


#: Each index's symbol and unit (docs/MODEL.md section 9): name ->
#: ``IndexUnit(symbol, unit)``, in the order of :data:`INDEX_NAMES`; the
#: library's own table (``hexsweep::INDEX_UNITS``), not a copy.
INDEX_UNITS: Dict[str, IndexUnit] = {str(n): IndexUnit(str(s), str(u)) for n, s, u in _native.INDEX_UNITS}
#: Each index's verdict and estimate in a refined run: ``dt_needed`` (a
#: ``sim.dt_min`` that would likely resolve the indices that need a finer
#: step), ``<index>_verdict`` and ``<index>_err`` (docs/MODEL.md section 11).
INDEX_EVIDENCE = (("dt_needed",) + tuple(f"{n}_verdict" for n in INDEX_NAMES)
                  + tuple(f"{n}_err" for n in INDEX_NAMES))
#: The columns of a refined run (``sim.dt = "auto"``).
EVIDENCE_COLUMNS = ("dt", "instance_steps", "accuracy", "err_est", "err_index", "nonconv") + INDEX_EVIDENCE
#: The accuracy verdicts of a refined row or index (the categories of
#: ``accuracy`` and of each ``<index>_verdict``), best first.
ACCURACIES = ("within_rtol", "needs_finer_step", "erratic")
#: The statuses an instance ends with (the categories of the ``status`` column).
STATUSES = ("ok", "diverged", "fallen")
#: The columns a run adds after the keys (a passed-through column may not
#: have one of these names).
RESULT_NAMES = INDEX_NAMES + ("status", "stopped_at", "min_clearance") + EVIDENCE_COLUMNS


_DTYPES: Dict[str, Any] = {}


def _dtype(pd: Any, name: str, categories: Any) -> Any:
    """A categorical dtype made once (validating categories costs more
    than the rest of a small call's frame)."""
    key = f"{id(pd)}:{name}"
    d = _DTYPES.get(key)
    if d is None:
        d = _DTYPES[key] = pd.CategoricalDtype(list(categories))
    return d


def ordered(keys: List[str], key_cols: List[Any], raw: Dict[str, Any], pd: Any) -> Dict[str, Any]:
    """The columns of results.csv after ``id``: the keys, the indices,
    status, stopped_at, min_clearance, and a refined run's evidence."""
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
            verdict = (name == "accuracy" or name.endswith("_verdict")) and pd is not None
            cols[name] = pd.Categorical(v, dtype=_dtype(pd, "accuracy", ACCURACIES)) if verdict else v
    return cols


def attrs_of(raw: Dict[str, Any], cfg: Config, manifest: Optional[str], full_record: bool,
             version: str) -> Dict[str, Any]:
    """The lean ``df.attrs``: the native summary (flat scalars), the
    resolved config as a flat dict, the version; the manifest only with
    ``full_record``."""
    attrs = dict(raw.pop("__attrs__"))
    attrs["config"] = cfg.to_dict()
    attrs["config_file"] = cfg.file
    attrs["version"] = version
    if full_record and manifest is not None:
        attrs["manifest"] = json.loads(manifest)
    return attrs


def frame(columns: Dict[str, Any], attrs: Dict[str, Any], pd: Any, pts: Optional[Points] = None) -> Any:
    """A DataFrame of ``columns``, status as a categorical; from a
    DataFrame's points, its columns first in their order (the keys and the
    passed-through columns, untouched), then the results, on its index.
    Without pandas, a dict of NumPy arrays with ``"__attrs__"``."""
    if pd is None:
        out: Dict[str, Any] = {}
        for k, v in columns.items():
            if k == "status":
                v = np.asarray(STATUSES)[v]
            elif isinstance(v, list):
                v = np.asarray(v, dtype=str)
            out[k] = v
        out["__attrs__"] = attrs
        return out
    codes = columns.pop("status")
    data: Dict[str, Any] = {}
    for k, v in columns.items():
        if k == "stopped_at":
            data["status"] = pd.Categorical.from_codes(codes.astype(np.int8), dtype=_dtype(pd, "status", STATUSES))
        if isinstance(v, list) and KEY_KINDS.get(k) == "profile":
            v = pd.Categorical(v, dtype=_dtype(pd, "profile", ("cycloid", "sinusoid")))
        data[k] = v
    index = None
    if pts is not None and pts.order:
        first = {name: pts.passthrough[name] if name in pts.passthrough else data[name] for name in pts.order}
        first.update((k, v) for k, v in data.items() if k not in first)
        data = first
        index = pts.index.copy()
    df = pd.DataFrame(data, index=index)
    if index is None:
        df.index.name = "id"
    df.attrs.update(attrs)
    return df
