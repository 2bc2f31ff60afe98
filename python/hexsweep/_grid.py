"""Grids: the points of a product (:func:`grid`), and a result back on its
grid (:func:`to_xarray`)."""

from __future__ import annotations

from typing import Any, Dict, Mapping, Sequence, Union

import numpy as np


def grid(axes: Mapping[str, Union[Sequence[float], Sequence[str], np.ndarray]]) -> Dict[str, np.ndarray]:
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

