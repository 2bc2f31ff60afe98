"""hexsweep.run runs the step-size check of the CLI's sweeps: its verdict in
df.attrs, its report in the full record."""

import numpy as np
import pytest

import hexsweep


def test_run_reports_the_step_check_and_can_skip_it():
    pts = {"control.kf_low": np.linspace(0.25, 0.65, 5)}
    cfg = {"sim.dt": 2e-4, "sim.warmup_cycles": 0.5, "sim.eval_cycles": 0.5}
    df = hexsweep.run(pts, cfg, backend="cpu", progress=False, full_record=True)
    attrs = df.attrs if hasattr(df, "attrs") else df["__attrs__"]
    sc = attrs["manifest"]["step_check"]
    assert sc == hexsweep.last_run()["step_check"]
    assert sc["dt"] == 2e-4
    assert sc["dts"] == [2e-4, 1e-4, 5e-5]
    assert sc["ids"] == [0, 1, 2, 3, 4]
    assert [ix["index"] for ix in sc["indices"]] == [
        "E_av", "T_L", "F_L", "tau_p", "eps_xH", "eps_yH", "eps_xF", "eps_yF",
    ]
    assert all(len(ix["estimates"]) == 5 for ix in sc["indices"])
    assert isinstance(sc["converged"], bool)
    assert sc["verdict"].startswith("step check")
    # dt = 2e-4 is too coarse for 1 % here (tests/suite/step_check.rs; at
    # 1e-4 event location keeps every index within 0.5 %)
    assert sc["converged"] is False and attrs["step_check_converged"] is False
    off = hexsweep.run(pts, cfg, backend="cpu", progress=False, step_check=False)
    attrs = off.attrs if hasattr(off, "attrs") else off["__attrs__"]
    assert attrs["step_check_converged"] is None and hexsweep.last_run()["step_check"] is None
    # the check does not change the run's own results
    np.testing.assert_array_equal(np.asarray(df["E_av"]), np.asarray(off["E_av"]))
