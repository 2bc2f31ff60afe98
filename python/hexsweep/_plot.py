"""``hexsweep.plot``: a result frame drawn with the CLI's conventions.

As ``hexsweep sweep`` draws its figures (src/report): the axis labels
carry the symbols and units (an index's from :data:`INDEX_UNITS`, a key's
from :func:`hexsweep.keys`); a row without a value is never dropped
silently: a robot that fell is a dark grey band at its x (a dark grey cell
of a heat map), one that diverged a light grey one; a row whose plotted
index is not within ``sim.rtol`` is ringed in red (crossed on a heat map);
the title counts them and names the step and the verdict.

The artists carry gids, for tests and restyling: ``hexsweep.values`` (one
Line2D per curve; the QuadMesh of a heat map; the PathCollection of
scattered samples), ``hexsweep.fallen`` and ``hexsweep.diverged`` (a
PolyCollection of bands or cells; a PathCollection of scattered samples),
``hexsweep.not_within_rtol`` (a PathCollection of open rings, one offset
per row; on a heat map a LineCollection, two strokes per cell).
"""

from __future__ import annotations

from typing import Any, List, Optional, Tuple

import numpy as np

from . import _plot_style as st
from ._native import ConfigError

GID_VALUES = "hexsweep.values"
GID_FALLEN = "hexsweep.fallen"
GID_DIVERGED = "hexsweep.diverged"
GID_NOT_WITHIN = "hexsweep.not_within_rtol"


def _pyplot() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - exercised only without matplotlib
        raise ImportError("hexsweep.plot needs matplotlib: pip install matplotlib") from e
    return plt


def plot(df: Any, x: str, index: str, *, ax: Any = None, hue: Optional[str] = None, y: Optional[str] = None,
         logx: Optional[bool] = None, logy: Optional[bool] = None) -> Any:
    """Draws one index of a result frame as the CLI draws its figures.

    Parameters
    ----------
    df : pandas.DataFrame
        A frame of :func:`run` or :func:`sweep`, or one read back from
        results.csv (``pandas.read_csv``); without pandas, the dict of
        arrays of :func:`run`.
    x : str
        The column along x (a config key such as ``"control.kf_low"``).
    index : str
        The index drawn, one of :data:`INDEX_NAMES` (or ``"dt"``: the step
        each row of a refined frame was computed at).
    ax : matplotlib Axes, optional
        Where to draw (default: a new figure).
    hue : str, optional
        A second column: one curve per value, each in its colour.
    y : str, optional
        A second column along y: a heat map over ``x`` × ``y`` (cells of a
        grid; scattered samples coloured by value when the rows do not
        fill one), with a colour bar. Not with ``hue``.
    logx, logy : bool, optional
        Logarithmic axes (default, as the CLI: x when its values are
        evenly spaced in log, a sweep axis of ``scale = "log"``; an index
        when its values all are positive and span more than 30 times, the
        step always).

    Returns the Axes. The labels carry the symbols and units (``τ_p
    (N·m)``, ``control.kp (N·m/rad)``); a fallen robot is a dark grey band
    at its x (its index is NaN; a dark grey cell on a heat map), a diverged
    one a light grey band; with evidence (``sim.dt = "auto"``) each row
    whose plotted index is not within rtol (its ``<index>_verdict``) is
    ringed in red, on the bottom edge where it has no value (crossed on a
    heat map). The title counts the rows fallen, diverged and not within
    rtol, and names the step, the plotted index's rows per verdict and the
    refinement's verdict (at a fixed step, the step check's). The artists'
    gids: ``hexsweep.values``, ``hexsweep.fallen``, ``hexsweep.diverged``,
    ``hexsweep.not_within_rtol``.

    Raises :class:`ConfigError` for a column the frame lacks (naming the
    argument and the closest names), a non-numeric ``x`` or ``y``, a row
    without an ``x``, and rows sharing a heat map's cell. Needs matplotlib
    (``pip install matplotlib``).
    """
    plt = _pyplot()
    fr = st.Frame(df)
    st.column(fr, "x", x)
    index = st.index_of(fr, index)
    for arg, name in (("y", y), ("hue", hue)):
        if name is not None:
            st.column(fr, arg, name)
    if y is not None and hue is not None:
        raise ConfigError("plot(hue=..., y=...): a heat map has no hue: draw one map per value instead")
    if not fr.has("status"):
        raise ConfigError("plot(df): the frame has no status column (a frame of hexsweep.run or hexsweep.sweep, "
                          "or results.csv, has one)")
    d = _Data(fr, index, _placed(fr, "x", x))
    if ax is None:
        _, ax = plt.subplots(figsize=(8.0, 5.0) if y is None else (8.0, 6.4), layout="constrained")
    if y is None:
        head = _lines(ax, fr, d, x, hue, logx, logy)
    else:
        head = _map(ax, fr, d, x, y, _placed(fr, "y", y), logx, logy)
    st.set_title(ax, head, st.subtitle(fr, index, d.verdict))
    return ax


class _Data:
    """What a figure draws of each row: its x, its value, its status and
    whether its plotted index is not within rtol."""

    def __init__(self, fr: st.Frame, index: str, x: np.ndarray) -> None:
        self.index = index
        self.x = x
        self.v = fr.numbers("index", index)
        self.status = fr.words("status")
        self.verdict = st.verdicts(fr, index)
        n = fr.n
        self.flagged = np.zeros(n, bool) if self.verdict is None else np.isin(self.verdict, st.NOT_WITHIN)


def _placed(fr: st.Frame, arg: str, name: str) -> np.ndarray:
    v = fr.numbers(arg, name)
    bad = np.flatnonzero(~np.isfinite(v))
    if len(bad):
        raise ConfigError(f"plot({arg}={name!r}): row {bad[0]} has no finite value (every row needs its place)")
    return v


# ---------------------------------------------------------------- lines


def _lines(ax: Any, fr: st.Frame, d: _Data, x: str, hue: Optional[str], logx: Optional[bool],
           logy: Optional[bool]) -> str:
    """A line figure (the CLI's line.rs): a curve per value of ``hue``,
    the bands of the fallen and diverged rows, the rings; returns the
    title's first line."""
    logx = st.geometric(d.x) if logx is None else bool(logx)
    logy = (d.index == "dt" or st.wants_log(d.v)) if logy is None else bool(logy)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    fallen = d.status == "fallen"
    diverged = (d.status != "ok") & ~fallen
    groups = _groups(fr, hue)
    for i, (name, m) in enumerate(groups):
        _curve(ax, d.x[m], d.v[m], st.PALETTE[i % len(st.PALETTE)], name, logy)
    for mask, colour, what, gid in ((fallen, st.FALLEN, "fallen", GID_FALLEN),
                                    (diverged, st.DIVERGED, "diverged", GID_DIVERGED)):
        _bands(ax, d.x, np.unique(d.x[mask]), colour, what, gid, logx)
    y0, y1 = st.padded(*st.extent(d.v, logy), logy)
    v = d.v[d.flagged]
    drawn = np.isfinite(v) & ((v > 0) if logy else True)
    _rings(ax, d.x[d.flagged], np.where(drawn, v, y0), s=90)
    ax.set_xlim(*st.x_range(d.x, logx))
    ax.set_ylim(y0, y1)
    ax.set_xlabel(st.label(x))
    ax.set_ylabel(st.label(d.index) + (" — log scale" if logy else ""))
    ax.grid(True, color="#eeeeee", linewidth=0.8)
    ax.set_axisbelow(True)
    if hue is not None or fallen.any() or diverged.any() or d.flagged.any():
        ax.legend(loc="best", fontsize=8, framealpha=0.85, title=None if hue is None else st.label(hue))
    return st.headline(f"{st.symbol(d.index)} vs {x}", fr.n, int(fallen.sum()), int(diverged.sum()),
                       int(d.flagged.sum()))


def _groups(fr: st.Frame, hue: Optional[str]) -> List[Tuple[str, np.ndarray]]:
    """The rows of each curve: one per value of ``hue`` (numbers in order,
    words as they come), named by the value as the CLI's legend."""
    if hue is None:
        return [("", np.ones(fr.n, bool))]
    try:
        v = fr.numbers("hue", hue)
    except ConfigError:
        w = fr.words(hue)
        return [(u or "(none)", w == u) for u in dict.fromkeys(w.tolist())]
    out = [(st.plain(u), v == u) for u in np.unique(v[np.isfinite(v)])]
    if not np.isfinite(v).all():
        out.append(("(none)", ~np.isfinite(v)))
    return out


def _curve(ax: Any, x: np.ndarray, v: np.ndarray, colour: str, name: str, logy: bool) -> None:
    """One curve, sorted by x, broken where a row has no value (a marker
    on each point of a short curve, and on a point standing alone)."""
    o = np.argsort(x, kind="stable")
    xs, ys = x[o], v[o]
    ok = np.isfinite(ys) & ((ys > 0) if logy else True)
    ys = np.where(ok, ys, np.nan)
    n = len(xs)
    lone = np.flatnonzero(ok & ~np.r_[False, ok[:-1]] & ~np.r_[ok[1:], False]).tolist()
    markers = n <= st.MARKERS_UP_TO
    ax.plot(xs, ys, color=colour, linewidth=0.8 if n > 500 else 1.5,
            marker="o" if markers or lone else "", markersize=3.5, markevery=None if markers else lone,
            label=name or "_nolegend_", gid=GID_VALUES, zorder=2)


def _bands(ax: Any, all_x: np.ndarray, at: np.ndarray, colour: Any, what: str, gid: str, log: bool) -> None:
    """The bands of the rows at ``at`` over the whole height, named in the
    legend with their count (of x positions, as the CLI's)."""
    if not len(at):
        return
    from matplotlib.collections import PolyCollection

    verts = [[(lo, 0.0), (lo, 1.0), (hi, 1.0), (hi, 0.0)] for lo, hi in st.bands(all_x, at, log)]
    pc = PolyCollection(verts, transform=ax.get_xaxis_transform(), facecolors=[colour], edgecolors="none",
                        alpha=0.6, zorder=1, label=f"{what} ({len(at)})")
    pc.set_gid(gid)
    ax.add_collection(pc, autolim=False)


def _rings(ax: Any, x: np.ndarray, y: np.ndarray, s: float) -> None:
    """Red open rings, one per row not within rtol, named with their count."""
    if not len(x):
        return
    ax.scatter(x, y, s=s, facecolors="none", edgecolors=[st.FLAGGED], linewidths=1.5, zorder=3,
               clip_on=False, label=f"not within rtol ({len(x)})", gid=GID_NOT_WITHIN)


# ---------------------------------------------------------------- maps


def _map(ax: Any, fr: st.Frame, d: _Data, x: str, y: str, yv: np.ndarray, logx: Optional[bool],
         logy: Optional[bool]) -> str:
    """A heat map over ``x`` × ``y`` (the CLI's heatmap.rs) when the rows
    fill a grid, else a colour scatter of the samples (scatter.rs); a
    colour bar either way. Returns the title's first line."""
    logx = st.geometric(d.x) if logx is None else bool(logx)
    logy = st.geometric(yv) if logy is None else bool(logy)
    has = np.isfinite(d.v)
    fallen = (d.status == "fallen") & ~has
    diverged = ~has & ~fallen
    xs, ys = np.unique(d.x), np.unique(yv)
    cells = len(np.unique(np.stack([d.x, yv], axis=1), axis=0)) if fr.n else 0
    if cells < fr.n:
        vary = [c for c in fr.columns if c not in (x, y) and st.is_key(c) and len(set(fr.words(c))) > 1]
        more = f"; {', '.join(map(str, vary))} vary too: select one value of each first" if vary else ""
        raise ConfigError(f"plot(x={x!r}, y={y!r}): {fr.n - cells} rows share a cell with another row "
                          f"(a map holds one value per cell){more}")
    norm, suffix, extend = st.colour_scale(d.v)
    base = f"{st.symbol(d.index)} over {x} × {y}"
    if len(xs) * len(ys) <= 2 * fr.n:
        art = _heat(ax, d, yv, xs, ys, (fallen, diverged), norm, (logx, logy))
    else:
        art = _samples(ax, d, yv, (fallen, diverged), norm, (logx, logy))
        base += f" ({fr.n} samples)"
    bar = ax.figure.colorbar(art, ax=ax, extend=extend)
    bar.set_label(st.label(d.index) + suffix)
    ax.set_xlabel(st.label(x))
    ax.set_ylabel(st.label(y))
    return st.headline(base, fr.n, int(fallen.sum()), int(diverged.sum()), int(d.flagged.sum()))


def _heat(ax: Any, d: _Data, yv: np.ndarray, xs: np.ndarray, ys: np.ndarray, stopped: Tuple[np.ndarray, np.ndarray],
          norm: Any, logs: Tuple[bool, bool]) -> Any:
    """The cells: coloured by value, dark grey where the robot fell, light
    grey where it diverged, crossed in red where the index is not within
    rtol (thin on a dense grid); a cell without a row stays blank."""
    from matplotlib.collections import LineCollection, PolyCollection

    ix, iy = np.searchsorted(xs, d.x), np.searchsorted(ys, yv)
    z = np.full((len(ys), len(xs)), np.nan)
    ok = np.isfinite(d.v)
    z[iy[ok], ix[ok]] = d.v[ok]
    xe, ye = st.cell_edges(xs, logs[0]), st.cell_edges(ys, logs[1])
    for log, axis in zip(logs, ("x", "y")):
        if log:
            getattr(ax, f"set_{axis}scale")("log")
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(z), cmap="viridis", norm=norm)
    mesh.set_gid(GID_VALUES)

    def box(k: int) -> Tuple[float, float, float, float]:
        return xe[ix[k]], xe[ix[k] + 1], ye[iy[k]], ye[iy[k] + 1]

    for mask, colour, what, gid in zip(stopped, (st.FALLEN, st.DIVERGED), ("fallen", "diverged"),
                                       (GID_FALLEN, GID_DIVERGED)):
        ks = np.flatnonzero(mask)
        if len(ks):
            verts = [[(l, b), (r, b), (r, t), (l, t)] for l, r, b, t in map(box, ks)]
            pc = PolyCollection(verts, facecolors=[colour], edgecolors="none", label=f"{what} ({len(ks)})")
            pc.set_gid(gid)
            ax.add_collection(pc, autolim=False)
    ks = np.flatnonzero(d.flagged)
    if len(ks):
        segs = [seg for l, r, b, t in map(box, ks) for seg in (((l, b), (r, t)), ((l, t), (r, b)))]
        lc = LineCollection(segs, colors=[st.FLAGGED], linewidths=0.8 if max(len(xs), len(ys)) > 40 else 1.5,
                            label=f"not within rtol ({len(ks)})")
        lc.set_gid(GID_NOT_WITHIN)
        ax.add_collection(lc, autolim=False)
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    return mesh


def _samples(ax: Any, d: _Data, yv: np.ndarray, stopped: Tuple[np.ndarray, np.ndarray], norm: Any,
             logs: Tuple[bool, bool]) -> Any:
    """Scattered samples: coloured by value, dark grey where the robot
    fell, light grey where it diverged, ringed in red where the index is
    not within rtol."""
    for log, axis in zip(logs, ("x", "y")):
        if log:
            getattr(ax, f"set_{axis}scale")("log")
    ok = np.isfinite(d.v)
    art = ax.scatter(d.x[ok], yv[ok], c=d.v[ok], cmap="viridis", norm=norm, s=30, zorder=2, gid=GID_VALUES)
    for mask, colour, what, gid in zip(stopped, (st.FALLEN, st.DIVERGED), ("fallen", "diverged"),
                                       (GID_FALLEN, GID_DIVERGED)):
        if mask.any():
            ax.scatter(d.x[mask], yv[mask], color=[colour], s=30, zorder=2, label=f"{what} ({int(mask.sum())})",
                       gid=gid)
    _rings(ax, d.x[d.flagged], yv[d.flagged], s=130)
    ax.set_xlim(*st.padded(*st.extent(d.x, logs[0]), logs[0]))
    ax.set_ylim(*st.padded(*st.extent(yv, logs[1]), logs[1]))
    return art
