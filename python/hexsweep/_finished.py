"""A finished sweep folder read back (``sweep(..., resume=True)`` of a run
that is already complete, as ``hexsweep sweep --resume`` exits 0): its
results.csv and manifest.json as the native result of a fresh sweep."""

from __future__ import annotations

import csv
import io
import json
import os
from typing import Any, Dict, List

import numpy as np

from . import _native

from ._frame import ACCURACIES, EVIDENCE_COLUMNS, INDEX_EVIDENCE, INDEX_NAMES, STATUSES

#: The verdicts of folders written before per-index verdicts, as read now
#: (the library's `Accuracy::parse` maps them alike).
OLD_WORDS = {"unconverged": "needs_finer_step", "non_convergent": "erratic"}


def _num(text: str) -> float:
    """A results.csv number (an empty cell: NaN)."""
    return float(text) if text else float("nan")


def header_ok(header: List[str], keys: List[str]) -> bool:
    """Whether ``header`` is that of a results.csv of a sweep of ``keys``:
    ``id``, the keys, the results, and a refined run's evidence (a
    results.csv of an earlier version has no per-index evidence, and one
    earlier still no instance_steps beside dt)."""
    want = ["id", *keys, *INDEX_NAMES, "status", "stopped_at", "min_clearance"]
    row_only = [c for c in EVIDENCE_COLUMNS if c not in INDEX_EVIDENCE]
    earlier = [row_only, [c for c in row_only if c != "instance_steps"]]
    return header[: len(want)] == want and header[len(want):] in ([], list(EVIDENCE_COLUMNS), *earlier)


def results_file(m: Dict[str, Any]) -> str:
    """The results file a manifest lists: results.parquet (``sweep(...,
    output_format="parquet")``), else results.csv."""
    return "results.parquet" if "results.parquet" in (m.get("files") or []) else "results.csv"


def _cells(path: str) -> List[List[str]]:
    """The rows of a results file, its header first, as text: results.csv
    read as it is, results.parquet through the library's reader (the same
    text, cell for cell)."""
    if not path.endswith(".parquet"):
        with open(path, newline="", encoding="utf-8") as f:
            return list(csv.reader(f))
    rd = _native.ResultsReader(path)
    rows: List[List[str]] = [list(rd.header)]
    while True:
        block = rd.csv(65536)
        if block is None:
            return rows
        rows.extend(csv.reader(io.StringIO(block.decode("utf-8"), newline="")))


def _columns(path: str, keys: List[str], n: int) -> Dict[str, List[str]]:
    """The results file's cells by column, its header and ids checked
    (``id``, the keys, the results; ids 0..n-1 in order)."""
    rows = _cells(path)
    header = rows[0] if rows else []
    if not header_ok(header, keys):
        raise RuntimeError(f"{path}: header {','.join(header)} is not that of this sweep's results.csv")
    body = rows[1:]
    if len(body) != n or any(r[0] != str(i) for i, r in enumerate(body)):
        raise RuntimeError(f"{path}: expected the ids 0..{n - 1} of this sweep in order")
    return {name: [r[j] for r in body] for j, name in enumerate(header)}


def _attrs(m: Dict[str, Any], cols: Dict[str, Any], n: int) -> Dict[str, Any]:
    """The summary ``df.attrs`` of a fresh sweep, from the manifest (the
    wall times and throughput are those of the run that finished it)."""
    a = manifest_attrs(m, n)
    dts = cols.get("dt")
    if dts is not None:
        a["dt_min"] = float(np.min(dts)) if n else None
        a["dt_max"] = float(np.max(dts)) if n else None
    if "accuracy" in cols:
        a.update(_verdict_counts(cols))
    a["already_complete"] = True
    return a


def _verdict_counts(cols: Dict[str, Any]) -> Dict[str, Any]:
    """The rows per verdict, and the (row, index) pairs of the rows with
    values and those within rtol."""
    a: Dict[str, Any] = {}
    for acc in ACCURACIES:
        a[acc] = sum(1 for v in cols["accuracy"] if v == acc)
    if all(f"{k}_verdict" in cols for k in INDEX_NAMES):
        ok = [s == 0 for s in cols["status"]]
        verdicts = [cols[f"{k}_verdict"] for k in INDEX_NAMES]
        a["pairs"] = sum(ok) * len(INDEX_NAMES)
        a["pairs_within_rtol"] = sum(1 for v in verdicts for i, x in enumerate(v) if ok[i] and x == "within_rtol")
    return a


def manifest_attrs(m: Dict[str, Any], n: int) -> Dict[str, Any]:
    """The part of the summary ``df.attrs`` a manifest holds (of ``n``
    rows): the engine, the step, the counts by status, the checks'
    verdicts, the warnings, the times of the run that finished it; a
    refined run's ``dt_min``/``dt_max`` are its rows' (None here)."""
    engine = str(m.get("backend", ""))
    kind = engine.split(" ", 1)[0] if engine.split(" ", 1)[0] in ("cpu", "gpu", "reference") else None
    dt = m.get("dt")
    a: Dict[str, Any] = {
        "backend": kind,
        "engine": engine,
        "precision": "f32" if kind == "gpu" and "f32" in engine else "f64",
        "dt": dt,
        "dt_min": dt,
        "dt_max": dt,
        "instances": n,
        "ok": n - int(m.get("diverged", 0)) - int(m.get("fallen", 0)),
        "diverged": int(m.get("diverged", 0)),
        "fallen": int(m.get("fallen", 0)),
    }
    check, verify = m.get("step_check"), m.get("verify")
    a["step_check_converged"] = check.get("converged") if isinstance(check, dict) else None
    a["verify_within_tolerance"] = verify.get("within_tolerance") if isinstance(verify, dict) else None
    a["warnings"] = len(m.get("warnings") or [])
    a["wall_s"] = m.get("wall_s")
    a["compute_wall_s"] = m.get("wall_s")
    a["instance_steps"] = m.get("instance_steps")
    a["instance_steps_per_s"] = m.get("instance_steps_per_s")
    return a


def finished(out: str, keys: List[str], n: int) -> Dict[str, Any]:
    """The native result of a sweep whose folder ``out`` is already
    complete (verified by the library against its checksum): the result
    columns of its results.csv (status as codes), ``__attrs__``, its
    manifest as ``__manifest__``; no warnings (the run that finished it
    gave them; ``df.attrs["warnings"]`` counts them)."""
    with open(os.path.join(out, "manifest.json"), encoding="utf-8") as f:
        text = f.read()
    m = json.loads(text)
    cells = _columns(os.path.join(out, results_file(m)), keys, n)
    raw: Dict[str, Any] = {}
    for name in (*INDEX_NAMES, "stopped_at", "min_clearance"):
        raw[name] = np.array([_num(x) for x in cells[name]], dtype=np.float64)
    raw["status"] = np.array([STATUSES.index(x) for x in cells["status"]], dtype=np.uint8)
    if "accuracy" in cells:
        raw["dt"] = np.array([_num(x) for x in cells["dt"]], dtype=np.float64)
        if "instance_steps" in cells:
            raw["instance_steps"] = np.array([int(x) for x in cells["instance_steps"]], dtype=np.uint64)
        raw["err_est"] = np.array([_num(x) for x in cells["err_est"]], dtype=np.float64)
        for name in ("accuracy", "err_index", "nonconv"):
            raw[name] = list(cells[name])
        # a folder of an earlier version speaks the old words
        raw["accuracy"] = [OLD_WORDS.get(v, v) for v in raw["accuracy"]]
        # each index's verdict and estimate (a folder of an earlier version lacks them)
        for name in INDEX_EVIDENCE:
            if name in cells:
                verdict = name.endswith("_verdict")
                raw[name] = list(cells[name]) if verdict else np.array([_num(x) for x in cells[name]], dtype=np.float64)
    raw["__attrs__"] = _attrs(m, raw, n)
    raw["__manifest__"] = text
    raw["__warnings__"] = []
    return raw
