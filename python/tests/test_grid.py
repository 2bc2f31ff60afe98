"""grid() makes a product's points; to_xarray() puts the result back on it."""

import numpy as np
import pytest

import hexsweep


def test_a_grid_runs_and_comes_back_as_arrays_on_its_axes():
    pd = pytest.importorskip("pandas")
    a = np.array([0.3, 0.6, 0.9])
    b = np.array([0.5, 0.9])
    pts = hexsweep.grid({"control.kf_low": a, "control.kf_high": b})
    # the first axis varies slowest, as a [sweep] grid
    assert list(pts["control.kf_low"]) == [0.3, 0.3, 0.6, 0.6, 0.9, 0.9]
    assert list(pts["control.kf_high"]) == [0.5, 0.9] * 3
    df = hexsweep.run(pts, {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 1},
                      backend="cpu", progress=False, step_check=False)
    g = hexsweep.to_xarray(df, ["control.kf_low", "control.kf_high"])
    e = np.asarray(g["E_av"])
    assert e.shape == (3, 2)
    for i in range(3):
        for j in range(2):
            row = df[(df["control.kf_low"] == a[i]) & (df["control.kf_high"] == b[j])]
            assert e[i, j] == row["E_av"].iloc[0]
    with pytest.raises(ValueError, match="no column"):
        hexsweep.to_xarray(df, ["control.kp"])


def test_progress_by_default_waits_for_a_long_call():
    cb, close = hexsweep._progress.progress_callback(True)
    assert cb is not None
    close()
    # not interactive under pytest: the default shows nothing
    cb, close = hexsweep._progress.progress_callback(None)
    assert cb is None
