"""The words, labels and scales of :func:`hexsweep.plot`, as the CLI's
figures have them (src/report/plot: the colours of style.rs, the titles,
the bands of line.rs, the colour scale of a heat map), and the frame's
columns read as the plots need them."""

from __future__ import annotations

import difflib
import math
import textwrap
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import _native
from ._frame import INDEX_NAMES, INDEX_UNITS
from ._native import ConfigError
from ._points import KEY_KINDS

#: The colours of src/report/plot/style.rs: fallen (dark grey), diverged
#: (light grey), not within rtol (red), and the curves (Okabe–Ito).
FALLEN = (95 / 255, 95 / 255, 95 / 255)
DIVERGED = (190 / 255, 190 / 255, 190 / 255)
FLAGGED = (200 / 255, 0.0, 0.0)
PALETTE = ("#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000", "#f0e442")
#: Curves of at most this many points get markers (as the CLI's).
MARKERS_UP_TO = 40
#: A y axis is logarithmic when its positive values span more than this.
LOG_RATIO = 30.0
#: The percentiles a clipped colour scale spans.
CLIP_PERCENTILES = (0.02, 0.98)
#: The label of the step map (``index="dt"`` of a refined frame).
DT_LABEL = "step dt chosen per instance (s)"
#: The words of results written before the per-index verdicts.
_OLD_WORDS = {"unconverged": "needs_finer_step", "non_convergent": "erratic"}
NOT_WITHIN = ("needs_finer_step", "erratic")
_KEY_LABELS: Dict[str, str] = {}


# ---------------------------------------------------------------- the frame


class Frame:
    """The columns of a result: a DataFrame of :func:`hexsweep.run` or
    :func:`hexsweep.sweep` (or one read back from results.csv), or the
    dict of arrays of a run without pandas."""

    def __init__(self, df: Any) -> None:
        if isinstance(df, Mapping):
            self.columns = [c for c in df if c != "__attrs__"]
            self.attrs = dict(df.get("__attrs__") or {})
        elif hasattr(df, "columns"):
            self.columns = list(df.columns)
            self.attrs = dict(getattr(df, "attrs", None) or {})
        else:
            raise ConfigError(f"plot(df): expected a DataFrame of hexsweep.run or hexsweep.sweep, got {type(df).__name__}")
        self._df = df
        self.n = len(np.asarray(df[self.columns[0]])) if self.columns else 0

    def has(self, name: Any) -> bool:
        """Whether the frame has column ``name``."""
        return name in self.columns

    def numbers(self, arg: str, name: Any) -> np.ndarray:
        """Column ``name`` as float64 (NaN for a missing value)."""
        col = self._df[name]
        try:
            if hasattr(col, "to_numpy"):
                return col.to_numpy(dtype=np.float64, na_value=np.nan)
            return np.asarray(col, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"plot({arg}={name!r}): the column is not numeric") from None

    def words(self, name: Any) -> np.ndarray:
        """Column ``name`` as str ("" for a missing value)."""
        vals = np.asarray(self._df[name], dtype=object)
        return np.array(["" if _missing(v) else str(v) for v in vals], dtype=object)


def _missing(v: Any) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v)) or type(v).__name__ in ("NAType", "NaTType")


def _closest(name: Any, names: Sequence[Any]) -> List[str]:
    """The names closest to ``name``: the config key it resembles (the
    library's rule), then the near misses."""
    names = [str(c) for c in names]
    out: List[str] = []
    r = _native.resembled_key(str(name))
    if r is not None and r[0] in names:
        out.append(r[0])
    out += [c for c in difflib.get_close_matches(str(name), names, n=4, cutoff=0.5) if c not in out]
    if not out:
        out = [c for c in names if str(name).lower() in c.lower()]
    return out[:3]


def _unknown(arg: str, name: Any, names: Sequence[Any], what: str) -> ConfigError:
    close = _closest(name, names)
    hint = f"; closest: {', '.join(close)}" if close else ""
    return ConfigError(f"plot({arg}={name!r}): {what}{hint}")


def column(fr: Frame, arg: str, name: Any) -> None:
    """Checks that argument ``arg``'s column ``name`` is in the frame."""
    if not fr.has(name):
        raise _unknown(arg, name, fr.columns, "no such column in the frame")


def index_of(fr: Frame, index: Any) -> str:
    """The plotted index, checked: one of INDEX_NAMES (or ``"dt"``, the
    step map of a refined frame), a column of the frame."""
    allowed = list(INDEX_NAMES) + (["dt"] if fr.has("dt") else [])
    if index not in allowed:
        raise _unknown("index", index, allowed, f"not an index (expected one of {', '.join(allowed)})")
    if not fr.has(index):
        raise _unknown("index", index, fr.columns, "the frame has no such column")
    return str(index)


# ---------------------------------------------------------------- labels


def is_key(name: Any) -> bool:
    """Whether ``name`` is a config key."""
    return str(name) in KEY_KINDS


def label(name: Any) -> str:
    """An axis label as the CLI's: an index's symbol and unit (``τ_p
    (N·m)``), a key's symbol, name and unit from the key table
    (``K_p (control.kp, N·m/rad)``), else the name."""
    if name in INDEX_UNITS:
        return f"{INDEX_UNITS[name].symbol} ({INDEX_UNITS[name].unit})"
    if name == "dt":
        return DT_LABEL
    if not _KEY_LABELS:
        _KEY_LABELS.update(_native.key_labels())
    return _KEY_LABELS.get(str(name), str(name))


def symbol(name: Any) -> str:
    """An index's symbol (``τ_p``), else the name."""
    return INDEX_UNITS[name].symbol if name in INDEX_UNITS else str(name)


def _exp(x: float) -> str:
    """``x`` as Rust's ``{:e}`` writes it (``2.5e-5``)."""
    return np.format_float_scientific(x, trim="-", exp_digits=1)


def plain(x: float) -> str:
    """``x`` as Rust's ``{}`` writes it (``0.0001``)."""
    return np.format_float_positional(float(x), trim="-")


def percent(x: float) -> str:
    """A tolerance as the CLI writes it (``1 %``, ``0.40 %``)."""
    p = 100.0 * x
    if p == 0:
        return "0 %"
    if p >= 10:
        return f"{p:.0f} %"
    if p >= 0.01:
        return f"{p:.2f} %".replace(".00 ", " ")
    return f"{np.format_float_scientific(p, precision=0, trim='-', exp_digits=1)} %"


# ---------------------------------------------------------------- evidence


def _accuracy(words: np.ndarray) -> np.ndarray:
    return np.array([_OLD_WORDS.get(w, w) for w in words], dtype=object)


def verdicts(fr: Frame, index: str) -> Optional[np.ndarray]:
    """Per row, the plotted index's verdict by the CLI's rule (an index is
    within rtol when its row is, or its own ``<index>_verdict`` is; for
    results before per-index verdicts, the indices ``nonconv`` names are
    erratic and the others of a flagged row need a finer step); "" where
    a row has none; None for a frame without evidence (a fixed step)."""
    if not fr.has("accuracy"):
        return None
    row = _accuracy(fr.words("accuracy"))
    if index == "dt":
        return row
    if fr.has(f"{index}_verdict"):
        own = _accuracy(fr.words(f"{index}_verdict"))
    else:
        named = np.array([index in w.split() for w in fr.words("nonconv")] if fr.has("nonconv")
                         else [False] * fr.n, dtype=bool)
        own = np.where(named, "erratic", np.where(row == "within_rtol", "within_rtol", "needs_finer_step"))
    return np.where((row == "within_rtol") | (row == ""), row, own).astype(object)


def _rtol(fr: Frame) -> str:
    r = (fr.attrs.get("config") or {}).get("sim.rtol")
    return percent(float(r)) if isinstance(r, (int, float)) else "rtol"


def _step_check(fr: Frame) -> Optional[str]:
    sc = (fr.attrs.get("manifest") or {}).get("step_check")
    if isinstance(sc, dict) and sc.get("verdict"):
        return str(sc["verdict"])
    ok = fr.attrs.get("step_check_converged")
    if ok is None:
        return None
    dt = fr.attrs.get("dt")
    at = f" at dt = {plain(dt)} s" if isinstance(dt, (int, float)) else ""
    return "step check: converged" if ok else f"step check: not converged{at}"


def subtitle(fr: Frame, index: str, verdict: Optional[np.ndarray]) -> str:
    """The title's second part, as the CLI's subtitles: the step, the
    step check's or the refinement's verdict, and the plotted index's
    counts per verdict."""
    if verdict is None:
        dt = fr.attrs.get("dt")
        step = f"dt = {plain(dt)} s" if isinstance(dt, (int, float)) else "dt fixed (not recorded in the frame)"
        check = _step_check(fr)
        return f"{step}; {check if check else 'no per-row verdict'}"
    pc = _rtol(fr)
    dts = fr.numbers("dt", "dt") if fr.has("dt") else np.array([])
    dts = np.unique(dts[np.isfinite(dts) & (dts > 0)])[::-1]
    step = "dt auto"  # the steps rows were reported at, as the CLI's step_label
    if len(dts) == 1:
        step += f" {_exp(dts[0])} s"
    elif len(dts) > 1:
        step += f" {_exp(dts[0])} … {_exp(dts[-1])} s"
    row = _accuracy(fr.words("accuracy"))
    flagged = int(np.isin(row, NOT_WITHIN).sum())
    if flagged == 0:
        whole = f"dt auto: every row within {pc}"
    else:
        whole = f"dt auto: {flagged} of {fr.n} rows not within {pc} on every index (marked where the plotted index is not)"
    n = {a: int((verdict == a).sum()) for a in ("within_rtol",) + NOT_WITHIN}
    own = f"{symbol(index)}: {n['within_rtol']} of {fr.n} rows within {pc}"
    if n["needs_finer_step"]:
        own += f", {n['needs_finer_step']} {'needs' if n['needs_finer_step'] == 1 else 'need'} a finer step"
    if n["erratic"]:
        own += f", {n['erratic']} erratic"
    return f"{step}; {own}; {whole}"


def headline(base: str, n: int, fallen: int, diverged: int, flagged: int) -> str:
    """The CLI's title: ``base``, then the rows without a value and those
    not within rtol, each with its colour, ``of`` the rows."""
    parts = []
    if fallen:
        parts.append(f"dark grey: fallen ({fallen})")
    if diverged:
        parts.append(f"light grey: diverged ({diverged})")
    if flagged:
        parts.append(f"red ×/ring: not within rtol ({flagged})")
    return f"{base} — {', '.join(parts)} of {n}" if parts else base


def set_title(ax: Any, head: str, sub: str) -> None:
    """The title and the subtitle as one title, wrapped to the Axes."""
    lines = textwrap.wrap(head, 110) + textwrap.wrap(sub, 120)
    ax.set_title("\n".join(lines), fontsize=9)


# ---------------------------------------------------------------- scales


def geometric(v: np.ndarray) -> bool:
    """Whether the distinct values (three or more, all positive) are
    evenly spaced in log but not linearly: a sweep axis of ``scale = "log"``."""
    u = np.unique(v[np.isfinite(v)])
    if len(u) < 3 or u[0] <= 0:
        return False
    d, dl = np.diff(u), np.diff(np.log(u))
    return bool(np.allclose(dl, dl[0], rtol=1e-6) and not np.allclose(d, d[0], rtol=1e-6))


def wants_log(v: np.ndarray, ratio: float = LOG_RATIO) -> bool:
    """The CLI's rule: all finite values positive, spanning more than ``ratio``."""
    f = v[np.isfinite(v)]
    return bool(len(f) and f.min() > 0 and f.max() / f.min() > ratio)


def padded(lo: float, hi: float, log: bool) -> Tuple[float, float]:
    """The CLI's padded range of ``lo..hi`` (5 %, or a factor on a log axis)."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return (0.1, 1.0) if log else (0.0, 1.0)
    if log:
        if hi <= lo:
            return lo / 2, lo * 2
        r = (hi / lo) ** 0.04
        return lo / r, hi * r
    if hi <= lo:
        d = 1.0 if lo == 0 else abs(lo) * 0.1
        return lo - d, hi + d
    d = (hi - lo) * 0.05
    return lo - d, hi + d


def extent(v: np.ndarray, log: bool) -> Tuple[float, float]:
    """The least and greatest finite values (positive ones on a log axis)."""
    f = v[np.isfinite(v) & ((v > 0) if log else True)]
    return (float(f.min()), float(f.max())) if len(f) else (math.nan, math.nan)


def x_range(v: np.ndarray, log: bool) -> Tuple[float, float]:
    """A line figure's x range: the values' extent, padded 2 % (as the CLI's)."""
    lo, hi = extent(v, log)
    if math.isfinite(lo) and hi > lo and not log:
        d = (hi - lo) * 0.02
        return lo - d, hi + d
    return padded(lo, hi, log)


def bands(all_x: np.ndarray, at: np.ndarray, log: bool) -> List[Tuple[float, float]]:
    """The CLI's bands around the x positions ``at``: from halfway to the
    previous x of the figure to halfway to the next (as wide again at an end)."""
    xs = np.unique(all_x[np.isfinite(all_x)])
    f = np.log if log else (lambda a: a)
    g = np.exp if log else (lambda a: a)
    fx = f(xs)
    out = []
    for d in at:
        i = int(np.searchsorted(xs, d))
        fd = f(d)
        left = fx[i - 1] if i > 0 else fd
        right = fx[i + 1] if i + 1 < len(xs) else fd
        hw = max(max(fd - left, right - fd) / 2, 1e-12)
        lo = (fd + left) / 2 if i > 0 else fd - hw
        hi = (fd + right) / 2 if i + 1 < len(xs) else fd + hw
        out.append((float(g(lo)), float(g(hi))))
    return out


def cell_edges(v: np.ndarray, log: bool) -> np.ndarray:
    """The CLI's cell edges of a heat map's axis: halfway between the
    values (in log on a log axis), as wide again at the ends."""
    f = np.log if log else (lambda a: a)
    g = np.exp if log else (lambda a: a)
    fv = f(np.asarray(v, dtype=np.float64))
    if len(fv) == 1:
        h = 0.1 if log else (0.5 if v[0] == 0 else abs(v[0]) * 0.1)
        return g(np.array([fv[0] - h, fv[0] + h]))
    mids = (fv[:-1] + fv[1:]) / 2
    return g(np.concatenate([[fv[0] - (fv[1] - fv[0]) / 2], mids, [fv[-1] + (fv[-1] - fv[-2]) / 2]]))


def colour_scale(values: np.ndarray) -> Tuple[Any, str, str]:
    """The CLI's colour scale (``ColourScale::choose``): log when all are
    positive and the 2nd–98th percentiles span more than a decade, else
    clipped to them when the values beyond would stretch the range by more
    than a quarter, else linear. Returns the norm, the colour bar label's
    suffix and the colour bar's ``extend``."""
    from matplotlib.colors import LogNorm, Normalize

    v = np.sort(values[np.isfinite(values)])
    if not len(v):
        return Normalize(0.0, 1.0), "", "neither"
    lo, hi = float(v[0]), float(v[-1])
    if hi <= lo:
        return Normalize(lo - 0.5, hi + 0.5), "", "neither"
    q = [float(v[int(math.floor((len(v) - 1) * f + 0.5))]) for f in CLIP_PERCENTILES]
    if lo > 0 and q[1] / q[0] > 10:
        return LogNorm(lo, hi), " — log scale", "neither"
    if q[1] > q[0] and (hi - lo) / (q[1] - q[0]) > 1.25:
        suffix = " — clipped to {:.0f}–{:.0f} %".format(*(100 * f for f in CLIP_PERCENTILES))
        beyond = [f"{n} ≥ {q[1]:.3g}" for n in [int((v > q[1]).sum())] if n]
        beyond += [f"{n} ≤ {q[0]:.3g}" for n in [int((v < q[0]).sum())] if n]
        return Normalize(q[0], q[1]), suffix + (f" ({', '.join(beyond)})" if beyond else ""), "both"
    return Normalize(lo, hi), "", "neither"
