"""A reusable simulator: one adapter probe, warnings as warnings."""

import re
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
    # the case: a dt above every robot's limit, and they fall (7e-3:
    # with event location the paper's robot still walks a cycle at 5e-3)
    pts = {"ground.ky": [1e6, 1e8]}
    cfg = dict(SMALL, **{"sim.dt": 7e-3})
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


def test_a_hundred_small_calls_on_cpu_probe_nothing_after_the_first():
    # the loop: N = 1 for 1000 steps, 100 times, on one simulator
    cycle = hexsweep.Config()["gait.step_length"] / hexsweep.Config()["gait.velocity"]
    cfg = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 1000 * 1e-4 / cycle}
    sim = hexsweep.Simulator(cfg, backend="cpu", step_check=False)
    first = sim.run({"control.kf_low": [0.5]}, progress=False)
    assert first.attrs["instance_steps"] == 1000
    probes = _native.probe_count()
    values = []
    for i in range(99):
        df = sim.run({"control.kf_low": [0.3 + 0.004 * i]}, progress=False)
        values.append(df["E_av"].iloc[0])
    assert _native.probe_count() == probes
    assert len(set(values)) == 99 and all(np.isfinite(values))


def test_an_auto_simulator_probes_once_when_made():
    before = _native.probe_count()
    sim = hexsweep.Simulator(SMALL, backend="auto")
    assert _native.probe_count() == before + 1
    sim.run({"control.kf_low": [0.5]}, progress=False, step_check=False)
    sim.simulate()
    assert _native.probe_count() == before + 1


def test_an_unreliable_refinement_of_simulate_warns_and_can_be_silenced():
    # three steps only (dt_max .. dt_max/4) and a tight rtol: not within it
    cfg = {"sim.dt": "auto", "sim.dt_max": 2e-4, "sim.dt_min": 5e-5, "sim.rtol": 1e-6,
           "sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.25}
    with pytest.warns(hexsweep.UnreliableWarning, match="refinement did not converge") as got:
        r = hexsweep.simulate(cfg)
    assert re.search(r"not within sim.rtol = .* on every index", got[0].message.detail)
    assert r["dt"] == 5e-5
    assert "needs_finer_step" in r["step_ladder"] or "erratic" in r["step_ladder"], r["step_ladder"]
    # the row's verdict and each index's, with its estimate
    assert r["accuracy"] in ("needs_finer_step", "erratic")
    verdicts = [r[f"{n}_verdict"] for n in hexsweep.INDEX_NAMES]
    assert all(v in hexsweep.ACCURACIES for v in verdicts) and "within_rtol" != r["accuracy"]
    assert any(v != "within_rtol" for v in verdicts)
    assert all(r[f"{n}_err"] >= 0 or r[f"{n}_err"] != r[f"{n}_err"] for n in hexsweep.INDEX_NAMES)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", category=hexsweep.HexsweepWarning)
        hexsweep.simulate(cfg)


def test_simulate_above_the_stability_limit_warns():
    with pytest.warns(hexsweep.StabilityWarning, match="stability limit"):
        r = hexsweep.simulate(dict(SMALL, **{"sim.dt": 5e-3}), ground_ky=1e8)
    assert r["status"] in ("fallen", "diverged")


def test_an_f32_run_is_spot_checked_on_f64():
    gpus = [b for b in hexsweep.backends() if b["kind"] == "gpu"]
    if not gpus:
        pytest.skip("no GPU adapter (install mesa-vulkan-drivers for lavapipe)")
    pts = {"control.kf_low": np.linspace(0.2, 0.9, 8)}
    df = hexsweep.run(pts, SMALL, backend="gpu", progress=False, step_check=False, full_record=True)
    assert df.attrs["precision"] == "f32" and df.attrs["backend"] == "gpu"
    assert df.attrs["verify_within_tolerance"] in (True, False)
    assert df.attrs["manifest"]["verify"]["ids"], df.attrs["manifest"]["verify"]
    off = hexsweep.run(pts, SMALL, backend="gpu", progress=False, step_check=False, verify=0)
    assert off.attrs["verify_within_tolerance"] is None


def test_every_hexsweep_warning_is_silenced_by_one_filter():
    pts = {"control.kf_low": np.linspace(0.1, 0.9, 8)}
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        hexsweep.run(pts, SMALL, backend="cpu", progress=False)
        hexsweep.run({"ground.ky": [1e8]}, dict(SMALL, **{"sim.dt": 5e-3}), backend="cpu", progress=False,
                     step_check=False)
    kinds = {type(w.message) for w in seen}
    assert {hexsweep.NotConvergedWarning, hexsweep.StabilityWarning} <= kinds, kinds
    assert all(issubclass(k, hexsweep.HexsweepWarning) and issubclass(k, UserWarning) for k in kinds)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        warnings.filterwarnings("ignore", category=hexsweep.HexsweepWarning)
        hexsweep.run(pts, SMALL, backend="cpu", progress=False)
        hexsweep.run({"ground.ky": [1e8]}, dict(SMALL, **{"sim.dt": 5e-3}), backend="cpu", progress=False,
                     step_check=False)
    assert seen == []


def test_f32_spot_checks_beyond_tolerance_are_an_f32_verify_warning():
    gpus = [b for b in hexsweep.backends() if b["kind"] == "gpu"]
    if not gpus:
        pytest.skip("no GPU adapter")
    # robots near the fall: f32 rounding moves their indices by ~0.5 %,
    # beyond the spot check's 0.2 % (on llvmpipe; an adapter's f32 is its own)
    pts = {"control.kf_low": np.linspace(0.0, 0.12, 16)}
    cfg = {"sim.dt": 1e-4, "sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.25}
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        df = hexsweep.run(pts, cfg, backend="gpu", progress=False, step_check=False, verify=16)
    f32 = [w for w in seen if issubclass(w.category, hexsweep.F32VerifyWarning)]
    assert bool(f32) == (df.attrs["verify_within_tolerance"] is False)
    if any(g["name"].startswith("llvmpipe") for g in gpus):
        assert df.attrs["verify_within_tolerance"] is False
        assert "f32" in str(f32[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", category=hexsweep.HexsweepWarning)
        hexsweep.run(pts, cfg, backend="gpu", progress=False, step_check=False, verify=16)
