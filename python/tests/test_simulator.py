"""A reusable simulator: one adapter probe, warnings as warnings."""

import warnings

import numpy as np
import pytest

import hexsweep
from hexsweep import _native

SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 1}


def test_a_simulator_probes_the_adapters_once_and_is_reused():
    sim = hexsweep.Simulator(SMALL, backend="auto", threads=1)
    probes = _native.probe_count()
    first = sim.run({"control.kf_low": [0.5]}, progress=False, step_check=False)
    for _ in range(20):
        df = sim.run({"control.kf_low": [0.5]}, progress=False, step_check=False)
    assert _native.probe_count() == probes, "a call after the first probed the adapters"
    assert np.array_equal(df["E_av"].to_numpy(), first["E_av"].to_numpy())


def test_the_module_functions_share_a_cached_engine():
    hexsweep.run({"control.kf_low": [0.5]}, SMALL, backend="auto", progress=False, step_check=False)
    probes = _native.probe_count()
    for _ in range(5):
        hexsweep.run({"control.kf_low": [0.5]}, SMALL, backend="auto", progress=False, step_check=False)
    assert _native.probe_count() == probes


def test_a_step_above_the_stability_limit_warns_and_can_be_silenced():
    # the case: dt = 5e-3 is above every robot's limit, and they fall
    pts = {"ground.ky": [1e6, 1e8]}
    cfg = dict(SMALL, **{"sim.dt": 5e-3})
    with pytest.warns(hexsweep.StabilityWarning, match="stability limit"):
        df = hexsweep.run(pts, cfg, backend="cpu", progress=False, step_check=False)
    assert list(df["status"].astype(str)) == ["fallen", "fallen"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", hexsweep.HexsweepWarning)
        hexsweep.run(pts, cfg, backend="cpu", progress=False, step_check=False)
    assert issubclass(hexsweep.StabilityWarning, UserWarning)


def test_an_unconverged_step_check_is_a_not_converged_warning():
    with pytest.warns(hexsweep.NotConvergedWarning, match="step check"):
        hexsweep.run({"control.kf_low": np.linspace(0.1, 0.9, 8)}, SMALL, backend="cpu", progress=False)
    rec = hexsweep.last_run()
    assert rec is not None and rec["instances"] == 8 and rec["step_check"]["converged"] is False
