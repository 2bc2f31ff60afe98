"""hexsweep.run and `hexsweep sweep --points` give the same numbers."""

import csv
import math

import numpy as np
import pytest

import hexsweep
from conftest import FAST


def write_points(path, keys, cols, n):
    """A points CSV of the columns (repr: the shortest round-trip text)."""
    lines = [",".join(keys)]
    for i in range(n):
        lines.append(",".join(repr(float(c[i])) if not isinstance(c, list) else str(c[i]) for c in cols))
    path.write_text("\n".join(lines) + "\n")


def points():
    rng = np.random.default_rng(7)
    n = 12
    pts = {
        "control.kf_low": rng.uniform(0.0, 0.95, n),
        "control.kf_high": rng.uniform(0.3, 1.0, n),
        "control.kp": rng.uniform(500.0, 4000.0, n),
        "gait.profile": np.array(["cycloid", "sinusoid"] * (n // 2)),
    }
    # instances that stop: a weak robot and a stiff ground make it fall
    # (the model's first event is a fall well before a divergence)
    pts["control.kp"][0] = 5.0
    pts["control.kf_low"][1] = 0.0
    pts["ground.ky"] = np.full(n, 1e6)
    pts["ground.ky"][2] = 1e12
    return pts


def read_results(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def as_float(s):
    return math.nan if s == "" else float(s)


@pytest.mark.parametrize("backend", ["cpu", "reference"])
def test_run_matches_cli_sweep_points(tmp_path, cli, backend):
    cfg = tmp_path / "base.toml"
    cfg.write_text(FAST)
    pts = points()
    keys = list(pts)
    cols = [np.asarray(pts[k], dtype=np.float64) if k != "gait.profile" else list(pts[k]) for k in keys]
    n = len(pts["control.kp"])
    write_points(tmp_path / "pts.csv", keys, cols, n)
    out = tmp_path / "out"
    cli("sweep", cfg, "--points", tmp_path / "pts.csv", "-o", out, "--backend", backend, "--no-step-check", "-q", check=True)
    header, rows = read_results(out / "results.csv")
    df = hexsweep.run(pts, cfg, backend=backend, progress=False)
    assert len(rows) == len(df) == n
    assert list(df.columns) == header[1:]
    statuses = [r[header.index("status")] for r in rows]
    assert list(df["status"].astype(str)) == statuses
    assert {"ok", "fallen"} <= set(statuses), statuses
    for name in hexsweep.INDEX_NAMES + ("stopped_at", "min_clearance") + tuple(k for k in keys if k != "gait.profile"):
        cli_col = np.array([as_float(r[header.index(name)]) for r in rows])
        got = df[name].to_numpy()
        assert got.dtype == np.float64, name
        assert np.array_equal(np.isnan(cli_col), np.isnan(got)), name
        m = ~np.isnan(got)
        assert np.array_equal(cli_col[m].view(np.int64), got[m].view(np.int64)), name
    assert list(df["gait.profile"].astype(str)) == [r[header.index("gait.profile")] for r in rows]


def test_run_matches_cli_sweep_on_gpu_within_f32(tmp_path, cli):
    if not any(b["kind"] == "gpu" for b in hexsweep.backends()):
        pytest.skip("no GPU adapter")
    cfg = tmp_path / "base.toml"
    cfg.write_text(FAST)
    pts = {"control.kf_low": np.linspace(0.2, 0.9, 4)}
    write_points(tmp_path / "pts.csv", list(pts), [pts["control.kf_low"]], 4)
    out = tmp_path / "out"
    cli("sweep", cfg, "--points", tmp_path / "pts.csv", "-o", out, "--backend", "gpu", "--no-step-check",
        "--verify", "0", "-q", check=True)
    header, rows = read_results(out / "results.csv")
    gpu = hexsweep.run(pts, cfg, backend="gpu", progress=False)
    ref = hexsweep.run(pts, cfg, backend="cpu", progress=False)
    assert list(gpu["status"].astype(str)) == [r[header.index("status")] for r in rows]
    for name in hexsweep.INDEX_NAMES:
        cli_col = np.array([as_float(r[header.index(name)]) for r in rows])
        # the same f32 engine: the same numbers as the CLI
        assert np.array_equal(cli_col, gpu[name].to_numpy()), name
        np.testing.assert_allclose(gpu[name], ref[name], rtol=2e-2, atol=1e-6, err_msg=name)


def test_sweep_in_memory_and_into_a_folder_match_the_cli(tmp_path, cli):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(
        FAST + '[sweep.axes]\n"gait.profile" = ["cycloid", "sinusoid"]\n"control.kf_low" = { start = 0.0, stop = 0.9, steps = 3 }\n'
    )
    cli("sweep", cfg, "-o", tmp_path / "cli", "--backend", "cpu", "-q", check=True)
    df = hexsweep.sweep(cfg, backend="cpu", progress=False)
    df2 = hexsweep.sweep(cfg, tmp_path / "py", backend="cpu", progress=False, full_record=True)
    header, rows = read_results(tmp_path / "cli" / "results.csv")
    assert (tmp_path / "py" / "results.csv").read_text() == (tmp_path / "cli" / "results.csv").read_text()
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == sorted(p.name for p in (tmp_path / "cli").iterdir())
    import json

    assert df2.attrs["manifest"] == json.loads((tmp_path / "py" / "manifest.json").read_text())
    assert df2.attrs["out"] == str(tmp_path / "py") and "manifest" not in df.attrs
    for d in (df, df2):
        assert len(d) == len(rows) == 6
        for name in hexsweep.INDEX_NAMES:
            cli_col = np.array([as_float(r[header.index(name)]) for r in rows])
            np.testing.assert_array_equal(cli_col, d[name].to_numpy())


def test_simulate_matches_cli_simulate(tmp_path, cli):
    import json

    cfg = tmp_path / "c.toml"
    cfg.write_text(FAST)
    p = cli("simulate", cfg, "--set", "control.kp=1500", "--json", check=True)
    want = json.loads(p.stdout)
    got = hexsweep.simulate(cfg, control_kp=1500)
    for name in hexsweep.INDEX_NAMES:
        assert got[name] == want[name], name
    assert got["status"] == want["status"]
    r = hexsweep.simulate(cfg, trace_every=50)
    tr = r["trace"]
    assert tr.columns[0] == "t" and "contact_5" in tr.columns and len(tr.columns) == 1 + 19 * 6
    assert len(tr) > 10 and np.all(np.diff(tr["t"]) > 0)
