"""hexsweep's warnings: one stable text per kind (so Python's ``"once"`` and
``"default"`` filters merge the repeats of a loop), the variable parts as
attributes of the warning.

A warning's ``str()`` never holds a row number, a gain or a step: those are
in ``w.detail`` (the text the CLI prints after ``warning:``) and
``w.kind``; ``hexsweep.last_run()["warnings"]`` keeps every warning of the
last call in the same words."""

from __future__ import annotations

import warnings as _warnings
from typing import Dict, Optional

#: Where a Python user finds the whole of a warning (the CLI's text points
#: to manifest.json, which run() does not write): a call with a record
#: (run, sweep) keeps it in last_run(); simulate and traces keep none.
WHERE = {
    True: 'details: the warning\'s .detail, or hexsweep.last_run()["warnings"]',
    False: "details: the warning's .detail",
}


class HexsweepWarning(UserWarning):
    """A warning of hexsweep. ``str(w)`` is the same for every warning of a
    kind (and case); ``w.kind`` names the kind (``stability_limit``,
    ``not_converged``, ``unreliable``, ``f32_verify``, ``recovery``,
    ``fallback``, ``plot``) and ``w.detail`` is the whole text, the rows,
    values and steps included (what the CLI prints after ``warning:``)."""

    def __init__(self, message: str, kind: Optional[str] = None, detail: Optional[str] = None) -> None:
        super().__init__(message)
        self.kind = kind
        self.detail = message if detail is None else detail


class StabilityWarning(HexsweepWarning):
    """``sim.dt`` is above some instance's explicit stability limit."""


class NotConvergedWarning(HexsweepWarning):
    """Rows not within ``sim.rtol`` (the refinement), or a step check that did not converge."""


class UnreliableWarning(HexsweepWarning):
    """Indices that are not to be trusted (a robot's refinement that did not converge)."""


class F32VerifyWarning(HexsweepWarning):
    """The f32 spot checks differ from f64 beyond their tolerance."""


CLASSES = {
    "stability_limit": StabilityWarning,
    "not_converged": NotConvergedWarning,
    "unreliable": UnreliableWarning,
    "f32_verify": F32VerifyWarning,
}

#: The stable text of each kind (a kind with two cases: by the detail's
#: opening words).
SUMMARIES: Dict[str, str] = {
    "stability_limit": "sim.dt is at or above the explicit stability limit of some rows: they may diverge",
    "not_converged": "some rows are not within sim.rtol on every index (the accuracy and <index>_verdict columns mark them)",
    "step_check": "the step check did not converge: the indices may change with a smaller sim.dt",
    "unreliable": "a robot's refinement did not converge within sim.rtol: its indices are not to be trusted",
    "diverged": "some rows diverged: they report no indices and are marked diverged (status column)",
    "f32_verify": "the f32 results differ from their f64 spot checks beyond the tolerance",
    "recovery": "a resumed run recomputes what it could not prove",
    "fallback": "an engine failed and another took over the remaining chunks",
    "plot": "a plot could not be drawn (the results are complete)",
}

#: The CLI's pointer to the record, and the Python one it becomes.
_CLI_RECORD = "(details: manifest.json step_check)"
_PY_RECORD = '(details: hexsweep.last_run()["step_check"])'


def detail_of(message: str) -> str:
    """The library's text in Python's words: the record it points to is
    :func:`hexsweep.last_run`, not manifest.json."""
    return message.replace(_CLI_RECORD, _PY_RECORD)


def warning_of(kind: str, message: str, record: bool = True) -> HexsweepWarning:
    """The warning of a native call's (kind, message); ``record``: the call
    keeps a record for :func:`hexsweep.last_run`."""
    detail = detail_of(message)
    case = kind
    if kind == "not_converged" and detail.startswith("step check"):
        case = "step_check"
    elif kind == "unreliable" and " diverged " in detail.split(":")[0]:
        case = "diverged"
    summary = SUMMARIES.get(case, f"hexsweep warning ({kind})")
    return CLASSES.get(kind, HexsweepWarning)(f"{summary} ({WHERE[record]})", kind, detail)


def warn(kind: str, message: str, stacklevel: int, record: bool = True) -> None:
    """Raises a native call's warning with ``warnings.warn`` (its stable
    text, the detail as an attribute); ``stacklevel`` as warnings.warn's,
    counted from the caller of this function; ``record`` as
    :func:`warning_of`'s."""
    _warnings.warn(warning_of(kind, message, record), stacklevel=stacklevel + 1)
