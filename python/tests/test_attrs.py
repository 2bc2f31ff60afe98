"""df.attrs: a small flat summary (pandas copies it with every derived
frame); the full record on request or from last_run()."""

import json

import numpy as np
import pytest

import hexsweep

SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.5}


def _attrs(df):
    return df.attrs if hasattr(df, "attrs") else df["__attrs__"]


def test_attrs_are_a_small_flat_summary():
    pytest.importorskip("pandas")
    df = hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 16)}, SMALL, backend="cpu", progress=False)
    a = df.attrs
    text = json.dumps(a)
    assert len(text) < 1500, (len(text), text)
    # flat: scalars, and the config as one level of key -> value
    for k, v in a.items():
        if k == "config":
            assert all(isinstance(x, (int, float, str)) for x in v.values()), v
        else:
            assert v is None or isinstance(v, (bool, int, float, str)), (k, v)
    assert a["backend"] == "cpu" and a["engine"].startswith("cpu (") and a["precision"] == "f64"
    assert a["dt"] == a["dt_min"] == a["dt_max"] == 1e-4
    assert a["instances"] == 16 and a["ok"] + a["diverged"] + a["fallen"] == 16
    assert a["ok"] == int((df["status"] == "ok").sum())
    assert a["step_check_converged"] in (True, False) and a["verify_within_tolerance"] is None
    assert a["config"]["sim.dt"] == 1e-4 and a["config"]["control.kp"] == hexsweep.Config()["control.kp"]
    assert a["config"]["sim.eval_cycles"] == 0.5 and a["config_file"] is None
    assert a["version"] == hexsweep.__version__
    assert "manifest" not in a and "step_check" not in a


def test_wall_s_covers_the_step_check_and_the_throughput_uses_it():
    pytest.importorskip("pandas")
    pts = {"control.kf_low": np.linspace(0.2, 0.9, 4)}
    df = hexsweep.run(pts, SMALL, backend="cpu", threads=1, progress=False)
    a = df.attrs
    # the check reruns the 4 points at dt/2 and dt/4: 6 times the run's work
    assert a["wall_s"] > 3 * a["compute_wall_s"], a
    # the rate is over the call's computing: its wall less the engine's set-up
    assert a["instance_steps_per_s"] == pytest.approx(a["instance_steps"] / (a["wall_s"] - a["setup_s"]), rel=1e-12)
    rec = hexsweep.last_run()
    assert rec["instance_steps"] == a["instance_steps"]


def test_the_full_record_on_request_and_from_last_run():
    pytest.importorskip("pandas")
    pts = {"control.kf_low": np.linspace(0.25, 0.65, 5)}
    df = hexsweep.run(pts, SMALL, backend="cpu", progress=False, full_record=True)
    m = df.attrs["manifest"]
    assert m == hexsweep.last_run()
    assert m["step_check"]["dts"] == [1e-4, 5e-5, 2.5e-5] and m["step_check"]["ids"] == [0, 1, 2, 3, 4]
    assert m["instances"] == 5


def test_a_refined_run_counts_its_verdicts_and_its_steps():
    pytest.importorskip("pandas")
    cfg = dict(SMALL, **{"sim.dt": "auto", "sim.dt_min": 2.5e-5, "sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.25})
    df = hexsweep.run({"control.kf_low": np.linspace(0.06, 0.9, 6)}, cfg, backend="cpu", progress=False)
    a = df.attrs
    acc = df["accuracy"].astype(str).tolist()
    assert a["dt"] is None and a["config"]["sim.dt"] == "auto"
    assert (a["within_rtol"], a["needs_finer_step"], a["erratic"]) == tuple(acc.count(x) for x in hexsweep.ACCURACIES)
    assert a["dt_min"] == df["dt"].min() and a["dt_max"] == df["dt"].max()


def test_arithmetic_on_a_result_does_not_copy_a_big_record():
    pd = pytest.importorskip("pandas")
    df = hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 64)}, SMALL, backend="cpu", progress=False)
    # pandas deep-copies attrs into every derived frame: keep them small
    doubled = df["E_av"] * 2
    assert doubled.attrs == df.attrs
    assert len(json.dumps(doubled.attrs)) < 1500
    assert np.array_equal(doubled.to_numpy(), df["E_av"].to_numpy() * 2)
