"""Progress of a call: nothing for a short call, a bar (tqdm) or a line
once a call has run :data:`PROGRESS_AFTER_S` seconds."""

from __future__ import annotations

import sys
from typing import Any, Callable, Dict, Optional, Tuple

#: A progress callback (done, total) and the closer of what it shows.
Progress = Tuple[Optional[Callable[[int, int], None]], Callable[[], None]]


#: A call shows progress (by default) only once it has run this long, so a
#: loop of small calls prints nothing.
PROGRESS_AFTER_S = 2.0


def progress_callback(progress: Optional[bool], total_label: str = "instance-steps") -> Progress:
    """A callable(done, total) and a closer, or (None, noop). With the
    default (``progress=None`` in a terminal or notebook) nothing is shown
    until the call has run :data:`PROGRESS_AFTER_S` seconds; ``True`` shows
    it at once. The total grows as the refinement and the checks announce
    their work, so the bar covers the whole call."""
    explicit = progress is True
    if progress is None:
        progress = interactive()
    if not progress:
        return None, lambda: None
    import time

    t0 = time.perf_counter()
    state: Dict[str, Any] = {}

    def due() -> bool:
        return explicit or time.perf_counter() - t0 >= _after()

    try:
        from tqdm.auto import tqdm  # type: ignore

        def cb(done, total):
            if "b" not in state:
                if not due():
                    return
                state["b"] = tqdm(total=total, unit="step", unit_scale=True, desc="hexsweep")
            b = state["b"]
            if b.total != total:
                b.total = total
            b.update(done - b.n)

        def close():
            if "b" in state:
                state["b"].close()

        return cb, close
    except ImportError:

        def cb(done, total):
            if not due():
                return
            state["shown"] = True
            sys.stderr.write(f"\rhexsweep: {100.0 * done / max(total, 1):5.1f} % of {total} {total_label}")
            sys.stderr.flush()

        def close():
            if state.get("shown"):
                sys.stderr.write("\n")

        return cb, close


def interactive() -> bool:
    if "ipykernel" in sys.modules:
        return True
    try:
        return sys.stderr.isatty()
    except Exception:  # pragma: no cover
        return False



def _after() -> float:
    """:data:`PROGRESS_AFTER_S` as the package holds it now (it may be set)."""
    return float(getattr(sys.modules.get(__package__ or "hexsweep"), "PROGRESS_AFTER_S", PROGRESS_AFTER_S))
