"""Issue 28, round three, the Python side: a finished folder resumed
returns its results (14), flags and counts are ConfigErrors (15), integer
column labels survive (20), grid() takes range dicts and raises
ConfigError (22), a missing categorical value names its row (23), and
traces() with "auto" carries each robot's verdict and warns (11)."""

import re
import warnings

import numpy as np
import pytest

import hexsweep
from conftest import FAST

SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.5}
RUN = dict(backend="cpu", progress=False, step_check=False)
# three steps only (dt_max .. dt_max/4) and a tight rtol: not within it
UNRELIABLE = {"sim.dt": "auto", "sim.dt_max": 2e-4, "sim.dt_min": 5e-5, "sim.rtol": 1e-6,
              "sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.25}


# ---------------------------------------------------------------- 14


def _tiny(tmp_path, extra=""):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(
        FAST + extra
        + '[sweep.axes]\n"gait.profile" = ["cycloid", "sinusoid"]\n"control.kf_low" = { start = 0.0, stop = 0.9, steps = 3 }\n'
    )
    return cfg


def _same_frame(a, b):
    pd = pytest.importorskip("pandas")
    assert list(a.columns) == list(b.columns)
    assert a.index.equals(b.index) and a.index.name == b.index.name == "id"
    for c in a.columns:
        assert a[c].dtype == b[c].dtype, c
    pd.testing.assert_frame_equal(a, b)


def test_resume_of_a_finished_folder_returns_its_results(tmp_path):
    cfg = _tiny(tmp_path)
    out = tmp_path / "o"
    first = hexsweep.sweep(cfg, out, backend="cpu", progress=False)
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = hexsweep.sweep(cfg, out, backend="cpu", progress=False, resume=True, full_record=True)
    _same_frame(first, again)
    assert again.attrs["already_complete"] is True
    assert again.attrs["out"] == str(out)
    for k in ("instances", "ok", "diverged", "fallen", "dt", "engine", "backend", "step_check_converged"):
        assert again.attrs[k] == first.attrs[k], k
    import json

    assert again.attrs["manifest"] == json.loads((out / "manifest.json").read_text())
    assert hexsweep.last_run() == again.attrs["manifest"]
    # nothing was written
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    # a Simulator too
    sim = hexsweep.Simulator(backend="cpu")
    _same_frame(first, sim.sweep(cfg, out, progress=False, resume=True))


def test_resume_of_a_finished_refined_folder_returns_its_evidence(tmp_path):
    cfg = tmp_path / "auto.toml"
    cfg.write_text(
        '[sim]\ndt = "auto"\ndt_max = 2e-4\ndt_min = 5e-5\nwarmup_cycles = 0.25\neval_cycles = 0.25\n'
        '[sweep.axes]\n"control.kf_low" = [0.3, 0.6]\n'
    )
    out = tmp_path / "o"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first = hexsweep.sweep(cfg, out, backend="cpu", progress=False)
        again = hexsweep.sweep(cfg, out, backend="cpu", progress=False, resume=True)
    for c in hexsweep.EVIDENCE_COLUMNS:
        assert c in again, c
    _same_frame(first, again)
    for k in hexsweep.ACCURACIES + ("dt_min", "dt_max"):
        assert again.attrs[k] == first.attrs[k], k


def test_resume_of_a_folder_the_cli_finished_returns_its_results(tmp_path, cli):
    cfg = _tiny(tmp_path)
    cli("sweep", cfg, "-o", tmp_path / "cli", "--backend", "cpu", "-q", check=True)
    fresh = hexsweep.sweep(cfg, tmp_path / "py", backend="cpu", progress=False)
    got = hexsweep.sweep(cfg, tmp_path / "cli", backend="cpu", progress=False, resume=True)
    _same_frame(fresh, got)
    # and the CLI, as before, exits 0 on the folder Python finished
    p = cli("sweep", cfg, "-o", tmp_path / "py", "--backend", "cpu", "--resume")
    assert p.returncode == 0 and "already complete" in p.stderr, p.stderr


def test_resume_of_another_configs_finished_folder_is_still_refused(tmp_path):
    cfg = _tiny(tmp_path)
    out = tmp_path / "o"
    hexsweep.sweep(cfg, out, backend="cpu", progress=False, step_check=False)
    other = tmp_path / "other.toml"
    other.write_text(FAST + '[sweep.axes]\n"control.kf_low" = [0.1, 0.2]\n')
    with pytest.raises(hexsweep.IntegrityError, match="different config"):
        hexsweep.sweep(other, out, backend="cpu", progress=False, resume=True)


# ---------------------------------------------------------------- 15


@pytest.mark.parametrize("bad", [-1, 0, 1, "yes", "", 2.5, None, [True], np.int64(1)])
def test_a_flag_must_be_a_bool(tmp_path, bad):
    pts = {"control.kf_low": [0.3]}
    calls = {
        "step_check": lambda: hexsweep.run(pts, SMALL, backend="cpu", progress=False, step_check=bad),
        "full_record": lambda: hexsweep.run(pts, SMALL, **RUN, full_record=bad),
        "force": lambda: hexsweep.sweep(_tiny(tmp_path), tmp_path / "o", backend="cpu", force=bad),
        "resume": lambda: hexsweep.sweep(_tiny(tmp_path), tmp_path / "o", backend="cpu", resume=bad),
        "Simulator step_check": lambda: hexsweep.Simulator(backend="cpu", step_check=bad),
    }
    if bad is not None:
        # None is a flag's "the default" only where the signature says so
        calls["Simulator.run step_check"] = lambda: hexsweep.Simulator(backend="cpu").run(
            pts, SMALL, progress=False, step_check=bad)
        calls["progress"] = lambda: hexsweep.run(pts, SMALL, backend="cpu", step_check=False, progress=bad)
    for what, call in calls.items():
        name = what.split()[-1]
        with pytest.raises(hexsweep.ConfigError, match=rf"^{name}=.*: expected True or False"):
            call()
    assert not (tmp_path / "o").exists()


def test_numpy_bools_are_flags():
    pts = {"control.kf_low": [0.3]}
    df = hexsweep.run(pts, SMALL, backend="cpu", progress=np.bool_(False), step_check=np.bool_(False),
                      full_record=np.True_)
    assert "manifest" in df.attrs and df.attrs["step_check_converged"] is None


@pytest.mark.parametrize("bad", [2**64, 2**63, -(2**64), 0, True, 2.0])
def test_a_count_out_of_range_is_a_config_error(bad):
    with pytest.raises(hexsweep.ConfigError, match=r"^trace_every=.*: expected a whole number of steps, 1 or more"):
        hexsweep.simulate(SMALL, trace_every=bad)
    with pytest.raises(hexsweep.ConfigError, match=r"^every=.*: expected a whole number of steps"):
        hexsweep.traces({"control.kf_low": [0.3]}, SMALL, every=bad, backend="cpu")
    with pytest.raises(hexsweep.ConfigError, match=r"^verify="):
        hexsweep.run({"control.kf_low": [0.3]}, SMALL, **RUN, verify=bad if bad != 0 else -1)
    with pytest.raises(hexsweep.ConfigError, match=r"^threads="):
        hexsweep.run({"control.kf_low": [0.3]}, SMALL, **RUN, threads=bad)


# ---------------------------------------------------------------- 20


def test_integer_column_labels_pass_through_as_they_are():
    pd = pytest.importorskip("pandas")
    pts = pd.DataFrame({0: ["a", "b"], "control.kf_low": [0.3, 0.5], 7: [1.5, 2.5], (1, 2): [3, 4]})
    df = hexsweep.run(pts, SMALL, **RUN)
    assert list(df.columns[:4]) == [0, "control.kf_low", 7, (1, 2)]
    assert type(df.columns[0]) is int and type(df.columns[2]) is int
    assert list(df[0]) == ["a", "b"] and list(df[7]) == [1.5, 2.5] and list(df[(1, 2)]) == [3, 4]
    assert "0" not in df.columns and "7" not in df.columns
    # numpy integer labels too
    pts2 = pd.DataFrame({"control.kf_low": [0.3]})
    pts2[np.int64(3)] = ["x"]
    df2 = hexsweep.run(pts2, SMALL, **RUN)
    assert df2.columns[1] == 3 and not isinstance(df2.columns[1], str)
    # a label that appears twice is still refused
    dup = pd.DataFrame([[0.3, 1, 2]], columns=["control.kf_low", 5, 5])
    with pytest.raises(hexsweep.ConfigError, match='column "5" appears twice'):
        hexsweep.run(dup, SMALL, **RUN)


# ---------------------------------------------------------------- 22


def test_grid_expands_a_range_dict_as_a_toml_range(tmp_path):
    pts = hexsweep.grid({"control.kf_low": {"start": 0, "stop": 1, "steps": 5}, "gait.profile": ["cycloid"]})
    assert pts["control.kf_low"].dtype == np.float64
    assert list(pts["control.kf_low"]) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert list(pts["gait.profile"]) == ["cycloid"] * 5
    log = hexsweep.grid({"control.kp": {"start": 500, "stop": 8000, "steps": 16, "scale": "log"}})["control.kp"]
    assert log[0] == 500 and log[-1] == 8000 and np.all(np.diff(log) > 0)
    # the same values as the library's [sweep] range
    cfg = tmp_path / "r.toml"
    cfg.write_text(FAST + '[sweep.axes]\n"control.kp" = { start = 500, stop = 8000, steps = 16, scale = "log" }\n'
                   '"control.kf_low" = { start = 0.1, stop = 0.9, steps = 7 }\n')
    df = hexsweep.sweep(cfg, backend="cpu", progress=False, step_check=False)
    g = hexsweep.grid({"control.kp": {"start": 500, "stop": 8000, "steps": 16, "scale": "log"},
                       "control.kf_low": {"start": 0.1, "stop": 0.9, "steps": 7}})
    assert np.array_equal(np.asarray(df["control.kp"]), g["control.kp"])
    assert np.array_equal(np.asarray(df["control.kf_low"]), g["control.kf_low"])


@pytest.mark.parametrize(
    "axes, message",
    [
        ({}, "at least one axis"),
        ([("control.kp", [1])], "expected a dict"),
        ({"control.kp": []}, "has no values"),
        ({"control.kp": {"start": 0, "stop": 1}}, "steps is missing"),
        ({"control.kp": {"start": 0, "steps": 3}}, "stop is missing"),
        ({"control.kp": {"start": 0, "stop": 1, "steps": 0}}, "steps=0"),
        ({"control.kp": {"start": 0, "stop": 1, "steps": 2.5}}, "steps=2.5"),
        ({"control.kp": {"start": 0, "stop": 1, "steps": True}}, "steps=True"),
        ({"control.kp": {"start": 0, "stop": float("inf"), "steps": 3}}, "stop=inf: expected a finite number"),
        ({"control.kp": {"start": "a", "stop": 1, "steps": 3}}, "start='a'"),
        ({"control.kp": {"start": 0, "stop": 1, "steps": 3, "step": 1}}, 'unknown range field "step"'),
        ({"control.kp": {"start": 0, "stop": 1, "steps": 3, "scale": "ln"}}, "scale='ln'"),
        ({"control.kp": {"start": 0, "stop": 1, "steps": 3, "scale": "log"}}, "start > 0"),
        ({"control.kp": {"start": 1, "stop": 1 + 1e-13, "steps": 3}}, "twice"),
        ({"control.kp": [0.3, 0.3, 0.5]}, "value 0.3 twice"),
        ({"control.kp": [1.0, {"start": 0}]}, "range dict"),
        ({"control.kp": [1.0, None]}, "missing"),
        ({"control.kp": [[1.0, 2.0], [3.0]]}, "range dict"),
        ({"control.kp": [True, False]}, "dtype bool"),
    ],
)
def test_grid_refuses_bad_axes_with_a_config_error(axes, message):
    with pytest.raises(hexsweep.ConfigError, match=message.replace("(", r"\(").replace("+", r"\+")):
        hexsweep.grid(axes)


# ---------------------------------------------------------------- 23


def test_a_missing_profile_names_its_row_and_says_it_is_missing():
    pd = pytest.importorskip("pandas")
    for missing in (None, float("nan"), np.nan, pd.NA):
        for pts in (
            {"control.kf_low": [0.3, 0.4, 0.5], "gait.profile": ["cycloid", "sinusoid", missing]},
            pd.DataFrame({"control.kf_low": [0.3, 0.4, 0.5],
                          "gait.profile": pd.Categorical(["cycloid", "sinusoid", None])}),
            pd.DataFrame({"control.kf_low": [0.3, 0.4, 0.5], "gait.profile": ["cycloid", "sinusoid", missing]},
                         index=[10, 20, 30]),
        ):
            # by position; the frame with its own index by its label too
            with pytest.raises(hexsweep.ConfigError, match=r'^points\["gait.profile"\] \(row 2(, index 30)?\) is missing'):
                hexsweep.run(pts, SMALL, **RUN)
    with pytest.raises(hexsweep.ConfigError, match=r'^points\["gait.profile"\] \(row 0\) is missing \(None\)'):
        hexsweep.run({"control.kf_low": [0.3, 0.4], "gait.profile": None}, SMALL, **RUN)
    # a value of another type names its row too
    with pytest.raises(hexsweep.ConfigError, match=r"has a value of type int \(row 1, 3\)"):
        hexsweep.run({"gait.profile": ["cycloid", 3]}, SMALL, **RUN)
    # a missing number in a column of objects too
    with pytest.raises(hexsweep.ConfigError, match=r'^points\["control.kp"\] \(row 1\) is missing \(None\)'):
        hexsweep.run({"control.kp": [1000, None]}, SMALL, **RUN)
    with pytest.raises(hexsweep.ConfigError, match=r'^points\["control.kp"\] is missing \(None\)'):
        hexsweep.run({"control.kf_low": [0.3], "control.kp": None}, SMALL, **RUN)
    # the traces take the same rule
    with pytest.raises(hexsweep.ConfigError, match=r"\(row 1\) is missing"):
        hexsweep.traces({"gait.profile": ["cycloid", None]}, SMALL, backend="cpu")


# ---------------------------------------------------------------- 11


def test_traces_carry_the_refinement_verdict_and_warn():
    pts = {"control.kf_low": [0.3, 0.6]}
    with pytest.warns(hexsweep.UnreliableWarning, match="refinement did not converge") as got:
        ds = hexsweep.traces(pts, UNRELIABLE, every=100, backend="cpu")
    assert re.search(r"traces: \d of 2 robots \(rows [0-9, ]+\) not within sim.rtol = .* on every index",
                     got[0].message.detail)
    acc = [str(a) for a in np.asarray(ds["accuracy"])]
    assert len(acc) == 2 and all(a in ("needs_finer_step", "erratic") for a in acc), acc
    for name in ("err_est", "err_index", "nonconv", "dt", "dt_needed", "tau_p_verdict", "tau_p_err"):
        assert name in ds, name
    # each robot's verdict is that of simulate() of the robot alone
    for i, k in enumerate(pts["control.kf_low"]):
        with pytest.warns(hexsweep.UnreliableWarning):
            one = hexsweep.simulate(UNRELIABLE, control_kf_low=k)
        assert float(ds["dt"][i]) == one["dt"]
    if hasattr(ds, "attrs"):
        assert ds.attrs["needs_finer_step"] + ds.attrs["erratic"] == 2
    # the Simulator's traces too, and silenced as any warning
    sim = hexsweep.Simulator(UNRELIABLE, backend="cpu")
    with pytest.warns(hexsweep.UnreliableWarning):
        sim.traces(pts, every=100)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", category=hexsweep.HexsweepWarning)
        sim.traces(pts, every=100)


def test_traces_at_a_fixed_step_have_no_verdict_and_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = hexsweep.traces({"control.kf_low": [0.3]}, SMALL, every=100, backend="cpu")
    assert "accuracy" not in ds and "err_est" not in ds
