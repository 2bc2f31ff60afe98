"""Warnings in loops (the notebook issue, item 3): one stable text per kind,
so "once" and "default" merge the repeats of a loop whose gains change; the
variable parts are the warning's attributes; the pointer is Python's."""

import warnings

import numpy as np
import pytest

import hexsweep

SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 1}
RUN = dict(backend="cpu", progress=False)


def _loop(n):
    """n calls of a Nelder-Mead-like loop: other gains each time, a step
    check that does not converge (as the issue's 10 evaluations)."""
    for i in range(n):
        hexsweep.run({"control.kf_low": np.linspace(0.1 + 0.01 * i, 0.9, 8)}, SMALL, **RUN)


@pytest.mark.parametrize("action", ["default", "once"])
def test_repeats_of_a_loop_merge_into_one_warning(action):
    with warnings.catch_warnings(record=True) as got:
        warnings.onceregistry.clear()
        warnings.simplefilter(action)
        _loop(4)
    mine = [w for w in got if issubclass(w.category, hexsweep.HexsweepWarning)]
    if action == "once":
        assert len(mine) == 1, [str(w.message) for w in mine]
    else:
        # "default" keys on the line too, and Python forgets it whenever a
        # filter changes: pandas' own catch_warnings (pandas_dtype) does so
        # now and then, so a repeat may show again; never one per call
        assert 1 <= len(mine) < 4, [str(w.message) for w in mine]
    # and every call did warn: with "always" there are four, of one text
    with warnings.catch_warnings(record=True) as every:
        warnings.simplefilter("always")
        _loop(4)
    texts = {str(w.message) for w in every if issubclass(w.category, hexsweep.NotConvergedWarning)}
    details = [w.message.detail for w in every if issubclass(w.category, hexsweep.NotConvergedWarning)]
    assert len(details) == 4 and len(texts) == 1
    assert len(set(details)) > 1, "the details name each call's own rows and errors"


def test_the_variable_parts_are_attributes_and_the_pointer_is_pythons():
    with pytest.warns(hexsweep.NotConvergedWarning) as got:
        _loop(1)
    w = got[0].message
    assert w.kind == "not_converged"
    text = str(w)
    assert "step check" in text and not any(c.isdigit() for c in text.replace("last_run()", ""))
    assert w.detail.startswith("step check at dt = 0.0001 s")
    assert "manifest.json" not in w.detail and 'hexsweep.last_run()["step_check"]' in w.detail
    rec = hexsweep.last_run()
    assert rec["step_check"]["converged"] is False
    assert any(w.detail.split(" (details")[0] in m for m in rec["warnings"])


def test_a_stability_warning_is_one_text_over_steps_and_rows():
    texts, details = set(), set()
    for dt, ky in ((6e-3, 1e6), (7e-3, 1e8), (8e-3, 1e7)):
        with pytest.warns(hexsweep.HexsweepWarning) as got:
            hexsweep.run({"ground.ky": [ky, 2 * ky]}, dict(SMALL, **{"sim.dt": dt}), step_check=False, **RUN)
        (w,) = [g.message for g in got if g.category is hexsweep.StabilityWarning]
        texts.add(str(w))
        details.add(w.detail)
        diverged = [g.message for g in got if g.message.kind == "unreliable"]
        assert all(str(d).startswith("some rows diverged") for d in diverged), diverged
    assert len(texts) == 1 and len(details) == 3
    assert all("stability limit" in d and "sim.dt = " in d for d in details)
