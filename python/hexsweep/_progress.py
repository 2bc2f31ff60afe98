"""Progress of a call: one display that updates in place, shown only once
a call has run :data:`PROGRESS_AFTER_S` seconds.

- With tqdm installed, ``tqdm.auto``: a widget in a notebook (with
  ipywidgets; without it, as without tqdm), a bar on a terminal.
- Without it, one line: in a notebook a single output updated in place
  (``IPython.display`` with a display id), on a terminal a line rewritten
  with ``\\r``; at most :data:`REDRAW_S` apart.
- In a run without a terminal or notebook (a script's output to a file, a
  CI log), nothing, unless ``progress=True``.

The total is the most the call can take (the library's bound: a refined
run's every level down to ``sim.dt_min``, the step check included), known
from the start, so the share never goes back; the label names the stage
(``level 2/5 (dt 5.000e-05 s)``, ``step check``). A call that succeeds
ends at 100 % (a refined run usually takes less than its bound); only a
call that fails or is interrupted leaves the display short of it (red,
in a notebook)."""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, Dict, Optional, Tuple

#: A progress callback (done, total, stage) and the closer of what it shows
#: (called in a ``finally``: it tells success from failure by the exception
#: being raised, if any).
Progress = Tuple[Optional[Callable[..., None]], Callable[[], None]]

#: A call shows progress (by default) only once it has run this long, so a
#: loop of small calls prints nothing.
PROGRESS_AFTER_S = 2.0

#: Without tqdm, the line is redrawn at most this often (seconds).
REDRAW_S = 0.25


def progress_callback(progress: Optional[bool], total_label: str = "instance-steps") -> Progress:
    """A callable(done, total, stage="") and a closer, or (None, noop).
    ``progress=None``: in a terminal or notebook, shown once the call has
    run :data:`PROGRESS_AFTER_S` seconds; ``True``: at once, wherever
    stderr goes; ``False``: never."""
    explicit = progress is True
    if progress is None:
        progress = interactive()
    if not progress:
        return None, lambda: None
    t0 = time.perf_counter()

    def due() -> bool:
        return explicit or time.perf_counter() - t0 >= after()

    if in_notebook() and not _has("ipywidgets"):
        # tqdm.auto would warn (stderr) and draw a text bar: one display instead
        return _line(due, total_label)
    try:
        from tqdm.auto import tqdm  # type: ignore
    except ImportError:
        return _line(due, total_label)
    return _bar(tqdm, due)


def _has(module: str) -> bool:
    """Whether ``module`` can be imported (without importing it)."""
    import importlib.util

    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def _failing() -> bool:
    """Whether the closer runs while an exception propagates (a failed or
    interrupted call)."""
    return sys.exc_info()[0] is not None


def _bar(tqdm: Any, due: Callable[[], bool]) -> Progress:
    """tqdm.auto's display: its total the call's bound, its label the stage."""
    state: Dict[str, Any] = {}

    def cb(done: int, total: int, stage: str = "") -> None:
        if "b" not in state:
            if not due():
                return
            state["b"] = tqdm(total=total, unit="step", unit_scale=True, desc="hexsweep")
        b = state["b"]
        if total > (b.total or 0):
            b.total = total
        if stage and stage != state.get("stage"):
            state["stage"] = stage
            b.set_postfix_str(stage, refresh=False)
        b.update(max(done - b.n, 0))

    def close() -> None:
        b = state.get("b")
        if b is None:
            return
        if not _failing():
            b.update(max((b.total or b.n) - b.n, 0))
        b.close()

    return cb, close


def _line(due: Callable[[], bool], total_label: str) -> Progress:
    """One line updated in place: a notebook's display, or a terminal's
    line rewritten; throttled to one redraw per :data:`REDRAW_S`."""
    state: Dict[str, Any] = {"at": 0.0}
    out = Line()

    def text(done: int, total: int, stage: str) -> str:
        pct = 100.0 * done / max(total, 1)
        label = f", {stage}" if stage else ""
        return f"hexsweep: {pct:5.1f} % of at most {total:.3g} {total_label}{label}"

    def cb(done: int, total: int, stage: str = "") -> None:
        now = time.perf_counter()
        if not due() or now - state["at"] < REDRAW_S:
            return
        state.update(at=now, total=total)
        out.show(text(done, total, stage))

    def close() -> None:
        if not out.shown:
            return
        if _failing():
            out.show("hexsweep: stopped", final=True)
        else:
            out.show(f"hexsweep: 100.0 % (done; the bound was {state['total']:.3g} {total_label})", final=True)

    return cb, close


class Line:
    """One line shown and updated in place: a notebook's display, updated
    through its id, or a terminal's line rewritten with ``\\r``; ``final``
    ends it (a newline on a terminal)."""

    def __init__(self) -> None:
        self._notebook = in_notebook()
        self._handle: Any = None
        self.shown = False

    def show(self, line: str, final: bool = False) -> None:
        if self._notebook:
            from IPython.display import display  # type: ignore

            if self._handle is None:
                self._handle = display({"text/plain": line}, raw=True, display_id=True)
            else:
                self._handle.update({"text/plain": line}, raw=True)
        else:
            sys.stderr.write("\r" + line + ("\n" if final else ""))
            sys.stderr.flush()
        self.shown = True


def in_notebook() -> bool:
    """Whether this process is a Jupyter kernel (IPython's shell of an
    IPKernelApp; ipykernel merely imported is not one)."""
    ipython = sys.modules.get("IPython")
    try:
        shell = ipython.get_ipython() if ipython is not None else None
    except Exception:  # pragma: no cover
        return False
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def interactive() -> bool:
    """A notebook's kernel, or stderr on a terminal."""
    if in_notebook():
        return True
    try:
        return sys.stderr.isatty()
    except Exception:  # pragma: no cover
        return False


def after() -> float:
    """:data:`PROGRESS_AFTER_S` as the package holds it now (it may be set)."""
    return float(getattr(sys.modules.get(__package__ or "hexsweep"), "PROGRESS_AFTER_S", PROGRESS_AFTER_S))
