"""A finished sweep folder read back: :func:`load` (the DataFrame
``sweep(config, out=DIR)`` returned) and :func:`iter_chunks` (the same rows,
a chunk at a time).

The folder is verified by the library as ``plot``, ``animate DIR`` and
``serve`` verify it (``hexsweep::open_finished``): no run holds its lock,
none is unfinished there, its manifest.json is hexsweep's, results.csv
matches the checksum the manifest records, and its points and config give
the recorded fingerprint. The rows are then read by one function,
:func:`read_rows`, which hashes the bytes it parses and refuses them if they
are not the bytes verified (a file changed while it was read).

A folder written with ``output_format="parquet"`` holds results.parquet
instead of results.csv: the same columns, every cell the same value.
:func:`read_rows` reads it with pyarrow where it is installed, else through
the library's own reader (the rows as results.csv's text, parsed as one),
and gives the same frames either way: pyarrow stays optional.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from typing import Any, Dict, Iterator, List, NamedTuple, Optional

import numpy as np

from . import _native
from ._config import Config
from ._finished import OLD_WORDS, header_ok
from ._finished import manifest_attrs
from ._frame import ACCURACIES, INDEX_NAMES, STATUSES
from ._frame import _dtype
from ._points import KEY_KINDS

try:
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

#: The rows :func:`iter_chunks` yields at a time when the manifest records no
#: chunk size (a folder of an older version).
DEFAULT_ROWS = 65536


class Folder(NamedTuple):
    """A finished folder, as the library verified it."""

    path: str
    manifest: Dict[str, Any]
    config: Config
    keys: List[str]
    instances: int
    chunk: Optional[int]
    sha256: Optional[str]
    #: The results file: results.csv, or results.parquet.
    results: str


def open_folder(path: Any) -> Folder:
    """The finished folder at ``path``, verified by the library
    (FileNotFoundError for no folder or no manifest.json,
    :class:`IntegrityError` for a run in progress or interrupted there, a
    changed results.csv, a foreign manifest)."""
    d = os.fspath(path)
    if not isinstance(d, str):
        raise TypeError(f"dir: expected a folder's path, got {type(path).__name__}")
    raw = dict(_native.finished(d))
    with open(os.path.join(d, "manifest.json"), encoding="utf-8") as f:
        manifest = json.load(f)
    cfg = Config.__new__(Config)
    cfg._native = raw["config"]
    return Folder(d, manifest, cfg, list(raw["keys"]), int(raw["instances"]), raw["chunk"], raw["sha256"],
                  os.path.join(d, raw["results"]))


class _Hashing:
    """A binary file that hashes what is read from it."""

    def __init__(self, f: Any, h: Any) -> None:
        self._f, self._h = f, h

    def read(self, n: int = -1) -> bytes:
        b = self._f.read(n)
        self._h.update(b)
        return b

    def readline(self) -> bytes:
        b = self._f.readline()
        self._h.update(b)
        return b

    def __iter__(self) -> "_Hashing":  # pandas takes a file with read() and __iter__
        return self

    def __next__(self) -> bytes:
        b = self.readline()
        if not b:
            raise StopIteration
        return b


def _integrity(path: str, message: str) -> Exception:
    return _native.IntegrityError(f"{path}: {message}")


def _read_options(header: List[str], keys: List[str]) -> Dict[str, Any]:
    """read_csv's options for results.csv's columns: numbers as float64
    (an empty cell, or NaN, is NaN), the words as strings (an empty cell
    stays empty), ``id`` and ``instance_steps`` as integers."""
    text = {"status", "accuracy", "err_index", "nonconv"}
    text.update(k for k in keys if KEY_KINDS.get(k) == "profile")
    text.update(c for c in header if c.endswith("_verdict"))
    dtype: Dict[str, Any] = {}
    na: Dict[str, List[str]] = {}
    for c in header:
        if c in text:
            dtype[c] = str
        elif c in ("id", "instance_steps"):
            dtype[c] = np.uint64
        else:
            dtype[c] = np.float64
            na[c] = ["", "NaN"]
    opts: Dict[str, Any] = dict(header=None, names=header, dtype=dtype, na_values=na, keep_default_na=False)
    if int(_pd.__version__.split(".")[0]) < 3:
        opts["float_precision"] = "round_trip"  # pandas 3 parses shortest round-trip text exactly
    return opts


def _categorical(col: Any, name: str, categories: Any, path: str, words: Optional[Dict[str, str]] = None) -> Any:
    """A column of words as the categorical a sweep returns; a word that is
    not one of them is refused."""
    v = col.to_numpy(dtype=object)
    if words:
        old = np.isin(v, list(words))
        if old.any():
            v = v.copy()
            v[old] = [words[x] for x in v[old]]
    c = _pd.Categorical(v, dtype=_dtype(_pd, name, categories))
    bad = np.flatnonzero(c.codes < 0)
    if bad.size:
        raise _integrity(path, f"column {col.name}: {v[bad[0]]!r} is not one of {', '.join(categories)}")
    return c


def _typed(raw: Any, keys: List[str], start: int, path: str) -> Any:
    """A parsed block of results.csv as the frame a sweep returns: its ids
    checked (``start``, ``start + 1``, ...), made the index, the words
    categoricals (an older version's verdicts in today's words)."""
    ids = raw.pop("id").to_numpy()
    if not np.array_equal(ids, np.arange(start, start + len(ids), dtype=ids.dtype)):
        raise _integrity(path, f"expected the ids {start}..{start + len(ids) - 1} of the sweep in order")
    for c in list(raw.columns):
        if c == "status":
            raw[c] = _categorical(raw[c], "status", STATUSES, path)
        elif c == "accuracy" or c.endswith("_verdict"):
            raw[c] = _categorical(raw[c], "accuracy", ACCURACIES, path, OLD_WORDS)
        elif KEY_KINDS.get(c) == "profile" and c in keys:
            raw[c] = _categorical(raw[c], "profile", ("cycloid", "sinusoid"), path)
    raw.index = _pd.RangeIndex(start, start + len(ids), name="id")
    return raw


def read_rows(folder: Folder, rows: Optional[int]) -> Iterator[Any]:
    """The one reader of a folder's rows: its results file streamed in
    blocks of ``rows`` (None: all in one), each the frame a sweep returns;
    the bytes hashed (results.csv's as they are parsed, results.parquet's
    once read) and, at the end, checked against the checksum the library
    verified (IntegrityError if the file changed meanwhile), the count of
    rows against the manifest's."""
    path = folder.results
    h = hashlib.sha256()
    done = 0
    blocks = _parquet_blocks(folder, rows) if path.endswith(".parquet") else _csv_blocks(folder, rows, h)
    for raw in blocks:
        if len(raw) == 0:
            continue
        yield _typed(raw, folder.keys, done, path)
        done += len(raw)
    if path.endswith(".parquet"):
        h = _hash_file(path)
    if folder.sha256 and h.hexdigest() != folder.sha256:
        raise _integrity(path, "changed while it was read (its checksum no longer matches manifest.json)")
    if done != folder.instances:
        raise _integrity(path, f"holds {done} rows, its manifest.json {folder.instances}")


def _csv_blocks(folder: Folder, rows: Optional[int], h: Any) -> Iterator[Any]:
    """results.csv's rows parsed in blocks, every byte hashed into ``h``."""
    path = folder.results
    with open(path, "rb") as f:
        src = _Hashing(f, h)
        header = src.readline().decode("utf-8").rstrip("\r\n").split(",")
        _check_header(header, folder)
        opts = _read_options(header, folder.keys)
        try:
            blocks = [_pd.read_csv(src, **opts)] if rows is None else _pd.read_csv(src, chunksize=rows, **opts)
            yield from blocks
        except ValueError as e:
            raise _integrity(path, f"not a results.csv hexsweep reads: {e}") from e
        while src.read(1 << 20):
            pass


def _check_header(header: List[str], folder: Folder) -> None:
    if not header_ok(header, folder.keys):
        name = os.path.basename(folder.results)
        raise _integrity(folder.results, f"header {','.join(header)} is not that of this sweep's {name}")


def _hash_file(path: str) -> Any:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while True:
            b = f.read(1 << 20)
            if not b:
                return h
            h.update(b)


def _parquet_blocks(folder: Folder, rows: Optional[int]) -> Iterator[Any]:
    """results.parquet's rows in blocks, as :func:`_csv_blocks` gives
    results.csv's: with pyarrow, its columns cast to read_csv's dtypes
    (an empty cell of a text column is ``""``, as read_csv leaves it);
    without, the library's reader's CSV text parsed as results.csv's."""
    path = folder.results
    try:
        import pyarrow.parquet as pq
    except ImportError:
        pq = None
    if pq is None:
        rd = _native.ResultsReader(path)
        header = list(rd.header)
        _check_header(header, folder)
        opts = _read_options(header, folder.keys)
        while True:
            block = rd.csv(rows or (1 << 62))
            if block is None:
                return
            yield _pd.read_csv(io.BytesIO(block), **opts)
    try:
        pf = pq.ParquetFile(path)
    except Exception as e:  # pyarrow's errors have no common base but Exception
        raise _integrity(path, f"not a results.parquet hexsweep reads: {e}") from e
    header = list(pf.schema_arrow.names)
    _check_header(header, folder)
    dtype = _read_options(header, folder.keys)["dtype"]
    batches = [pf.read()] if rows is None else pf.iter_batches(batch_size=rows)
    for b in batches:
        yield _cast(b.to_pandas(), dtype)


def _cast(raw: Any, dtype: Dict[str, Any]) -> Any:
    """A frame pyarrow read, in read_csv's dtypes for results.csv."""
    for c, t in dtype.items():
        col = raw[c]
        if t is str:
            # read_csv's dtype=str: object in pandas 2, the string dtype in 3
            raw[c] = col.astype(object).where(col.notna(), "").astype(str)
        elif col.dtype != t:
            raw[c] = col.astype(t)
    return raw


def _row_attrs(df: Any) -> Dict[str, Any]:
    """What ``df.attrs`` counts over the rows: the rows' steps, and for a
    refined run the rows per verdict and the (row, index) pairs."""
    a: Dict[str, Any] = {}
    if "dt" in df:
        dt = df["dt"].to_numpy()
        a["dt_min"] = float(dt.min()) if len(dt) else None
        a["dt_max"] = float(dt.max()) if len(dt) else None
    if "accuracy" in df:
        counts = df["accuracy"].value_counts()
        for acc in ACCURACIES:
            a[acc] = int(counts.get(acc, 0))
        if all(f"{k}_verdict" in df for k in INDEX_NAMES):
            ok = (df["status"] == "ok").to_numpy()
            a["pairs"] = int(ok.sum()) * len(INDEX_NAMES)
            a["pairs_within_rtol"] = sum(
                int(((df[f"{k}_verdict"] == "within_rtol").to_numpy() & ok).sum()) for k in INDEX_NAMES
            )
    return a


def _combine(a: Dict[str, Any], b: Dict[str, Any]) -> Dict[str, Any]:
    """Two blocks' :func:`_row_attrs` as one's."""
    out = dict(a)
    for k, v in b.items():
        if k not in out or out[k] is None:
            out[k] = v
        elif k == "dt_min" and v is not None:
            out[k] = min(out[k], v)
        elif k == "dt_max" and v is not None:
            out[k] = max(out[k], v)
        elif k not in ("dt_min", "dt_max"):
            out[k] = out[k] + v
    return out


def folder_attrs(folder: Folder, rows: Dict[str, Any], full_record: bool) -> Dict[str, Any]:
    """``df.attrs`` of the sweep that wrote the folder: the manifest's
    summary (its times those of the run that finished it) with the counts
    over the rows (``rows``: :func:`_row_attrs`), the config, the folder."""
    a = manifest_attrs(folder.manifest, folder.instances)
    a.update(rows)
    a["config"] = folder.config.to_dict()
    a["config_file"] = folder.manifest.get("config_file") or None
    a["version"] = folder.manifest.get("hexsweep_version")
    if full_record:
        a["manifest"] = folder.manifest
    a["out"] = folder.path
    return a


def _need_pandas(what: str) -> None:
    if _pd is None:
        raise ImportError(f"hexsweep.{what} needs pandas (pip install pandas)")


def load(dir: Any, *, full_record: bool = False) -> Any:
    """The DataFrame ``sweep(config, out=dir)`` returned, read back from
    its finished folder (or a merged one, ``hexsweep merge``, or one a
    ``hexsweep sweep`` wrote; its rows in results.csv, or in results.parquet
    for a sweep written with ``output_format="parquet"``, read with pyarrow
    if it is installed and without it otherwise): the same columns in the same order and
    dtypes (``status``, ``accuracy``, each ``<index>_verdict`` and
    ``gait.profile`` categoricals; a refined run's per-index evidence
    included; a folder of an older version's verdicts in today's words),
    the index ``id``, the same numbers bit for bit.

    The folder is verified first, by the library, as ``hexsweep plot`` and
    ``serve`` verify it: :class:`IntegrityError` for a run in progress there
    (its lock held, naming the pid) or interrupted (``progress.json``
    without a finished manifest: continue it with ``resume=True``), a
    results.csv changed after the run (its sha256 not the manifest's, or
    changed while it is read), a foreign manifest.json or one whose
    config and points no longer give the recorded fingerprint;
    FileNotFoundError for no such folder, or no manifest.json and no run.

    ``df.attrs`` is the sweep's small flat summary (``backend``, ``engine``,
    ``precision``, ``dt``/``dt_min``/``dt_max``, ``instances``, ``ok``,
    ``diverged``, ``fallen``, the verdict counts and ``pairs``,
    ``step_check_converged``, ``verify_within_tolerance``, ``warnings``,
    ``wall_s``, ``compute_wall_s``, ``instance_steps``,
    ``instance_steps_per_s`` (the times those of the run, from its
    manifest), ``config``, ``config_file``, ``version`` (the version that
    wrote the folder), ``out``); ``full_record=True`` adds manifest.json as
    ``df.attrs["manifest"]`` (off by default, as pandas copies attrs into
    every derived frame). Memory: the whole table (see
    :func:`iter_chunks` for a chunk at a time)."""
    _need_pandas("load")
    folder = open_folder(dir)
    frames = list(read_rows(folder, None))
    df = frames[0] if frames else _empty(folder)
    df.attrs.update(folder_attrs(folder, _row_attrs(df), full_record))
    return df


def _empty(folder: Folder) -> Any:
    """The frame of a folder of no rows (its header only)."""
    path = folder.results
    header = list(_native.ResultsReader(path).header)
    raw = _pd.DataFrame({c: _pd.Series([], dtype=t) for c, t in _read_options(header, folder.keys)["dtype"].items()})
    return _typed(raw, folder.keys, 0, path)


def iter_chunks(dir: Any, rows: Optional[int] = None) -> Iterator[Any]:
    """The rows of a finished sweep folder as DataFrames of at most
    ``rows`` rows each (default: the folder's chunk, the instances per
    durable chunk its manifest records), in id order: each as
    :func:`load`'s rows (the same columns and dtypes, the ids as the
    index, ``id``), so ``pandas.concat(iter_chunks(dir))`` equals
    ``load(dir)``'s rows. Memory is bounded by a chunk, for sweeps larger
    than memory (``sweep(config, out=dir, frame=False)``):

    >>> for block in hexsweep.iter_chunks("out"):
    ...     best = block.nsmallest(3, "E_av")

    The folder is verified as :func:`load` verifies it, before the first
    chunk (the library hashes results.csv against its manifest, streamed);
    the bytes are hashed again as they are read, and a file changed
    meanwhile raises :class:`IntegrityError` when the last chunk is read.
    ``rows`` is a whole number, 1 or more (else :class:`ConfigError`).
    The chunks carry no attrs (:func:`load`'s summary is the sweep's)."""
    _need_pandas("iter_chunks")
    if rows is not None and (isinstance(rows, bool) or not isinstance(rows, (int, np.integer)) or rows < 1):
        raise _native.ConfigError(f"rows={rows!r}: expected a whole number of rows, 1 or more (None: the folder's chunk)")
    folder = open_folder(dir)
    n = int(rows) if rows is not None else (folder.chunk or DEFAULT_ROWS)
    return read_rows(folder, n)


def summary(dir: Any, *, full_record: bool = False) -> Any:
    """The attrs :func:`load` gives, counted a chunk at a time (no rows
    kept), and the manifest."""
    _need_pandas("sweep(frame=False)")
    folder = open_folder(dir)
    counts: Dict[str, Any] = {}
    for block in read_rows(folder, folder.chunk or DEFAULT_ROWS):
        counts = _combine(counts, _row_attrs(block))
    return folder_attrs(folder, counts, full_record), folder.manifest
