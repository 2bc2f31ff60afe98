"""traces(): the time series of many robots, each bit for bit simulate()'s trace."""

import numpy as np
import pytest

import hexsweep
from hexsweep import _traces

SHORT = {"sim.dt": 1e-4, "sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.25}
# three robots: two of different walking speeds (different window lengths,
# so different trace lengths) and one that falls early (no low-force gain)
POINTS = {
    "control.kf_low": np.array([0.3, 0.6, 0.0]),
    "gait.velocity": np.array([1.0, 1.4, 1.0]),
}


def _simulated(i, every, cfg=SHORT):
    over = {k.replace(".", "_", 1): float(v[i]) for k, v in POINTS.items()}
    return hexsweep.simulate(cfg, trace_every=every, **over)


@pytest.mark.parametrize("backend", ["cpu", "reference"])
def test_traces_equal_simulate_bit_for_bit(backend):
    every = 7
    ds = hexsweep.traces(POINTS, SHORT, every=every, backend=backend, columns=["t", "xH", "Fy", "contact", "th1_3"])
    assert ds["xH"].dims == ("instance", "time", "leg") and ds["t"].dims == ("instance", "time")
    assert ds.sizes["instance"] == 3 and ds.sizes["leg"] == 6
    samples = ds["samples"].to_numpy()
    lengths = []
    for i in range(3):
        sim = _simulated(i, every)
        tr = sim["trace"]
        m = len(tr)
        lengths.append(m)
        assert samples[i] == m
        assert str(ds["status"].to_numpy()[i]) == sim["status"]
        assert ds["dt"].to_numpy()[i] == sim["dt"]
        t = ds["t"].to_numpy()[i]
        assert np.array_equal(t[:m].view(np.int64), tr["t"].to_numpy().view(np.int64))
        # NaN after the robot's last kept step
        assert np.isnan(t[m:]).all()
        for leg in range(6):
            for q in ("xH", "Fy", "contact"):
                got = ds[q].to_numpy()[i, :m, leg]
                want = tr[f"{q}_{leg}"].to_numpy()
                assert np.array_equal(got.view(np.int64), want.view(np.int64)), (i, q, leg)
        assert np.array_equal(ds["th1_3"].to_numpy()[i, :m], tr["th1_3"].to_numpy())
    # the fallen robot's trace is the shortest; the faster walker's windows are shorter
    assert str(ds["status"].to_numpy()[2]) == "fallen", ds["status"].to_numpy()
    assert lengths[2] < lengths[1] < lengths[0], lengths
    # one step for all: the time coordinate is the trace's t, k·dt
    assert np.array_equal(ds["time"].to_numpy(), ds["t"].to_numpy()[0])
    assert list(ds["step"].to_numpy()[:3]) == [0, 7, 14]
    assert list(ds["control.kf_low"].to_numpy()) == [0.3, 0.6, 0.0]
    assert ds["xH"].attrs["units"] == "m"


def test_traces_default_columns_and_a_refined_step_match_simulate():
    cfg = dict(SHORT, **{"sim.dt": "auto", "sim.dt_max": 2e-4, "sim.dt_min": 5e-5})
    pts = {k: v[:2] for k, v in POINTS.items()}
    ds = hexsweep.traces(pts, cfg, every=50, backend="cpu")
    assert set(ds.data_vars) >= {"t", *hexsweep.LEG_QUANTITIES, "dt", "status", "stopped_at", "samples"}
    for i in range(2):
        sim = _simulated(i, 50, cfg)
        tr = sim["trace"]
        assert ds["dt"].to_numpy()[i] == sim["dt"]
        m = len(tr)
        for name in tr.columns:
            q, _, leg = name.rpartition("_")
            got = ds[name].to_numpy()[i, :m] if name == "t" else ds[q].to_numpy()[i, :m, int(leg)]
            assert np.array_equal(got, tr[name].to_numpy()), name


def test_a_simulator_traces_without_xarray_as_arrays(monkeypatch):
    pd = pytest.importorskip("pandas")
    sim = hexsweep.Simulator(SHORT, backend="cpu", threads=1)
    frame = pd.DataFrame({k: v for k, v in POINTS.items()}, index=pd.Index([10, 20, 30], name="run"))
    monkeypatch.setattr(_traces, "_xarray", lambda: None)
    d = sim.traces(frame, every=25, columns=["xF", "t"])
    assert d["xF"].shape == (3, d["t"].shape[1], 6) and d["t"].ndim == 2
    assert list(d["instance"]) == [10, 20, 30]
    tr = _simulated(1, 25)["trace"]
    m = len(tr)
    assert np.array_equal(d["xF"][1, :m, 4], tr["xF_4"].to_numpy())
    assert list(d["status"]) == ["ok", "ok", "fallen"]


def test_bad_trace_arguments_are_named_config_errors():
    with pytest.raises(hexsweep.ConfigError, match=r'columns: "xh" is not a trace column \(did you mean "xH"\?\)'):
        hexsweep.traces(POINTS, SHORT, columns=["xh"], backend="cpu")
    for bad in (0, -3, 2.5, True):
        with pytest.raises(hexsweep.ConfigError, match=r"^every=.*: expected a whole number of steps, 1 or more"):
            hexsweep.traces(POINTS, SHORT, every=bad, backend="cpu")
    with pytest.raises(hexsweep.ConfigError, match='columns: "t" appears twice'):
        hexsweep.traces(POINTS, SHORT, columns=["t", "t"], backend="cpu")
