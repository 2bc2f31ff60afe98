"""hexsweep.dask.run on a dask.distributed LocalCluster: the same DataFrame
as hexsweep.run on one machine, bit for bit, from tasks on the workers;
bad input refused before any task; a failing task retried, then named."""

import subprocess
import sys
import warnings

import numpy as np
import pytest

distributed = pytest.importorskip("dask.distributed")
pd = pytest.importorskip("pandas")

import hexsweep  # noqa: E402
import hexsweep.dask as hdask  # noqa: E402
from hexsweep import _dask_tasks  # noqa: E402

#: Short and coarse, as the other tests (5000 steps a row).
FIXED = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.5}
#: Refined per row from 2e-4 down to 1.25e-5 (rows end at three steps).
AUTO = {"sim.dt": "auto", "sim.dt_min": 1.25e-5, "sim.dt_max": 2e-4, "sim.warmup_cycles": 0.25,
        "sim.eval_cycles": 0.25}
#: The attrs that merge exactly (the others are per call: times, engines).
EXACT = ("instances", "ok", "diverged", "fallen", "within_rtol", "needs_finer_step", "erratic", "pairs",
         "pairs_within_rtol", "instance_steps", "dt", "dt_min", "dt_max", "step_check_converged",
         "verify_within_tolerance", "backend", "precision", "config", "config_file", "version")


@pytest.fixture(scope="module")
def client():
    """Two worker processes of one thread each (not the default client)."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        with distributed.Client(cluster, set_as_default=False) as c:
            yield c


@pytest.fixture
def fault(tmp_path, monkeypatch):
    """Sets the test hook: the first `times` attempts of task `task` raise."""
    log = tmp_path / "attempts.log"

    def arm(task, times, error="runtime"):
        monkeypatch.setattr(hdask, "_FAULT", {"task": task, "times": times, "log": str(log), "error": error})
        return log

    return arm


def mixed(n=40, seed=3):
    """Points that end in every way: ok rows, a fallen one (a weak robot), a
    stiff ground, both profiles."""
    rng = np.random.default_rng(seed)
    pts = {
        "control.kf_low": rng.uniform(0.0, 0.95, n),
        "control.kf_high": rng.uniform(0.3, 1.0, n),
        "control.kp": rng.uniform(500.0, 4000.0, n),
        "gait.profile": np.array(["cycloid", "sinusoid"] * (n // 2)),
        "ground.ky": np.full(n, 1e6),
    }
    pts["control.kp"][3] = 5.0
    pts["ground.ky"][7] = 1e12
    return pts


def quiet(f, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hexsweep.HexsweepWarning)
        return f(*a, **kw)


def same(one, many):
    """Bit for bit: every column, dtype and the index; the exact attrs."""
    pd.testing.assert_frame_equal(one, many, check_exact=True)
    assert one.index.equals(many.index) and one.index.name == many.index.name
    for k in EXACT:
        assert one.attrs.get(k) == many.attrs.get(k), (k, one.attrs.get(k), many.attrs.get(k))


def test_fixed_dt_is_bit_identical_to_one_machine(client):
    pts = mixed()
    one = quiet(hexsweep.run, pts, FIXED, backend="cpu", progress=False)
    rec = hexsweep.last_run()["step_check"]
    many = quiet(hdask.run, pts, FIXED, client=client, rows_per_task=7, progress=False, full_record=True)
    assert {"ok", "fallen"} <= set(one["status"].astype(str)), one["status"].value_counts()
    same(one, many)
    a = many.attrs
    assert a["tasks"] == 6 and len(a["task_wall_s"]) == 6 and all(t > 0 for t in a["task_wall_s"])
    assert a["workers"] == 2 and a["engine"].startswith("cpu (1 thread")
    # the step check ran on the rows one machine sampled (of 40 rows, 31)
    got = a["manifest"]["step_check"]
    assert 20 < len(rec["ids"]) <= 32 and got["ids"] == rec["ids"]
    assert {k: v for k, v in got.items() if k != "wall_s"} == {k: v for k, v in rec.items() if k != "wall_s"}


def test_refined_rows_are_bit_identical_with_their_evidence(client):
    pts = {"control.kf_low": np.linspace(0.02, 0.9, 24), "control.kp": np.linspace(800, 3000, 24)}
    one = quiet(hexsweep.run, pts, AUTO, backend="cpu", progress=False)
    many = quiet(hdask.run, pts, AUTO, client=client, rows_per_task=5, progress=False)
    assert len(set(one["dt"])) == 3, "rows at fewer steps: the refinement is not exercised"
    assert set(one["accuracy"].astype(str)) >= {"within_rtol", "erratic"}
    assert set(one["status"].astype(str)) == {"ok", "fallen"}
    same(one, many)
    assert many.attrs["tasks"] == 5 and many.attrs["step_check_converged"] is None
    assert many["dt"].dtype == np.float64 and str(many["E_av_verdict"].dtype) == "category"


def test_the_reference_backend_is_bit_identical(client):
    pts = {"control.kf_low": np.linspace(0.2, 0.9, 9)}
    cfg = dict(FIXED, **{"sim.eval_cycles": 0.2})
    one = quiet(hexsweep.run, pts, cfg, backend="reference", progress=False)
    many = quiet(hdask.run, pts, cfg, client=client, backend="reference", rows_per_task=4, progress=False)
    same(one, many)
    assert many.attrs["tasks"] == 3 and many.attrs["backend"] == "reference"


def test_a_dataframe_keeps_its_labels_columns_and_index(client):
    n = 18
    df = pd.DataFrame({
        "run": [f"r{i}" for i in range(n)],
        "control.kf_low": np.linspace(0.2, 0.9, n),
        "weight": pd.array(list(range(n - 1)) + [None], dtype="Int64"),
        "gait.profile": pd.Categorical(["sinusoid", "cycloid"] * (n // 2)),
        "velocity": np.arange(n) * 0.5,
    }, index=pd.Index([f"case-{(7 * i) % n}" for i in range(n)], name="case"))
    one = quiet(hexsweep.run, df, FIXED, backend="cpu", progress=False, passthrough=["velocity"])
    many = quiet(hdask.run, df, FIXED, client=client, rows_per_task=4, progress=False, passthrough=["velocity"])
    same(one, many)
    assert list(many.columns[:5]) == list(df.columns) and many.index.equals(df.index)
    assert many["weight"].dtype == "Int64" and many["weight"].isna().tolist() == [False] * (n - 1) + [True]
    assert many.attrs["tasks"] == 5


def test_bad_input_is_the_same_config_error_before_any_task(client, monkeypatch):
    def refused(*a, **kw):
        raise AssertionError("a task was submitted")

    monkeypatch.setattr(client, "submit", refused)
    monkeypatch.setattr(client, "run", refused)
    kp = np.full(6, 1500.0)
    kp[3] = -1.0
    for pts, kw in [
        ({"control.kp": kp}, {}),                                     # a bad value, named by its row
        ({"control.kpp": np.ones(4)}, {}),                            # an unknown key
        ({"control.kp": np.ones(4), "control.kd": np.ones(3)}, {}),   # lengths
        ({"control.kp": np.ones(4)}, {"backend": "cuda"}),
        ({"control.kp": np.ones(4)}, {"dt": -1.0}),
        ({"control.kp": np.ones(4)}, {"step_check": 1}),
    ]:
        with pytest.raises(hexsweep.ConfigError) as on_one:
            hexsweep.run(pts, FIXED, progress=False, **{"backend": "cpu", **kw})
        with pytest.raises(hexsweep.ConfigError) as on_many:
            hdask.run(pts, FIXED, client=client, progress=False, **kw)
        assert str(on_many.value) == str(on_one.value)
    assert "row 3" in str(pytest.raises(hexsweep.ConfigError, hdask.run, {"control.kp": kp}, FIXED,
                                        client=client).value)
    for kw, said in [({"threads": 0}, "threads=0"), ({"task_s": 0}, "task_s=0"), ({"rows_per_task": 0}, "rows_per_task=0"),
                     ({"retries": -1}, "retries=-1"), ({"client": "tcp://x:1"}, "client='tcp://x:1'")]:
        with pytest.raises(hexsweep.ConfigError, match=said.replace("(", r"\(")):
            hdask.run({"control.kp": np.ones(4)}, FIXED, **{"client": client, **kw})


def test_without_a_client_it_says_so():
    with pytest.raises(hexsweep.ConfigError, match="client=None: no Dask client"):
        hdask.run({"control.kp": np.ones(2)}, FIXED)


def test_a_failing_task_is_retried(client, fault):
    log = fault(task=1, times=1)
    pts = {"control.kf_low": np.linspace(0.2, 0.9, 16)}
    one = quiet(hexsweep.run, pts, FIXED, backend="cpu", progress=False)
    many = quiet(hdask.run, pts, FIXED, client=client, rows_per_task=4, progress=False)
    assert log.read_text().split() == ["1", "1"]  # failed once, then ran
    same(one, many)


def test_a_task_that_keeps_failing_is_named(client, fault):
    log = fault(task=2, times=99)
    pts = pd.DataFrame({"control.kf_low": np.linspace(0.2, 0.9, 16)},
                       index=pd.Index([f"p{i}" for i in range(16)], name="point"))
    with pytest.raises(hdask.TaskError) as e:
        quiet(hdask.run, pts, FIXED, client=client, rows_per_task=4, retries=2, progress=False)
    said = str(e.value)
    assert "task 2 of 4 (rows 8–11 by position, index point 'p8' … 'p11')" in said, said
    assert "RuntimeError: injected fault in task 2" in said and "on worker tcp://" in said, said
    assert "after 2 retries" in said
    assert e.value.rows == (8, 12) and e.value.labels == ("p8", "p11") and e.value.task == 2
    assert "injected fault" in e.value.worker_traceback
    assert log.read_text().split() == ["2"] * 3  # the first attempt and two retries


def test_a_config_error_on_a_worker_is_a_config_error_not_retried(client, fault):
    log = fault(task=1, times=99, error="config")
    with pytest.raises(hexsweep.ConfigError) as e:
        hdask.run({"control.kf_low": np.linspace(0.2, 0.9, 12)}, FIXED, client=client, rows_per_task=4,
                  progress=False)
    said = str(e.value)
    # the task's row 2 is the call's row 6; the task and its rows named
    assert said.startswith("points: control.kp (row 6) = -1: injected into task 1"), said
    assert "hexsweep.dask task 1 of 3, rows 4–7 by position, id 4 … 7" in said, said
    assert log.read_text().split() == ["1"]


def test_tasks_hold_at_least_task_s_of_work(client):
    cfg = hexsweep.Config().with_(FIXED)
    pts = hexsweep._points.points_of({"control.kf_low": np.linspace(0.2, 0.9, 50)}, pd)
    steps = hdask._validate(cfg, pts)
    one = quiet(hexsweep.run, {"control.kf_low": np.linspace(0.2, 0.9, 50)}, FIXED, backend="cpu",
                progress=False)
    assert steps == one.attrs["instance_steps"] == 50 * 5000
    # 5000 steps a row at 2e7/s: 400 rows hold 0.1 s; 1000 rows make 2 tasks of 500
    assert hdask.plan(1000, 1000 * 5000, 2e7) == [(0, 500), (500, 1000)]
    assert hdask.plan(1000, 1000 * 5000, 2e7, task_s=0.01) == [(k * 40, k * 40 + 40) for k in range(25)]
    assert hdask.plan(10, 10 * 5000, 2e7) == [(0, 10)]
    assert hdask.plan(10, 0, 2e7, rows_per_task=4) == [(0, 3), (3, 6), (6, 10)]
    # 50 rows of 5000 steps at the cpu's rate are 12.5 ms of work: one task
    many = quiet(hdask.run, {"control.kf_low": np.linspace(0.2, 0.9, 50)}, FIXED, client=client,
                 progress=False)
    assert many.attrs["tasks"] == 1
    many = quiet(hdask.run, {"control.kf_low": np.linspace(0.2, 0.9, 50)}, FIXED, client=client,
                 task_s=0.002, progress=False)
    assert many.attrs["tasks"] == 6  # 2e7 * 0.002 / 5000 = 8 rows at least: 50 // 8 tasks


@pytest.mark.parametrize("n", [5, 32, 33, 50, 200])
def test_the_checks_sample_the_rows_one_machine_samples(n):
    rng = np.random.default_rng(n)
    pts = {"control.kf_low": rng.uniform(0.2, 0.9, n), "control.kp": rng.uniform(800, 3000, n),
           "gait.profile": ["cycloid", "sinusoid"] * (n // 2) + ["cycloid"] * (n % 2)}
    pts["control.kp"][n // 3] = pts["control.kp"].max()  # a tie: the first row holding it
    cfg = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.05}
    quiet(hexsweep.run, pts, cfg, backend="cpu", progress=False)
    ids = hexsweep.last_run()["step_check"]["ids"]
    p = hexsweep._points.points_of(pts, pd)
    got = _dask_tasks.sample_ids(p.keys, p.columns, n, 32)
    assert got == ids, (got, ids)


def test_warnings_come_once_per_kind_and_the_step_check_as_one_machine_says_it(client):
    pts = {"control.kf_low": np.linspace(0.0, 0.9, 40), "control.kp": np.linspace(5, 3000, 40)}
    coarse = {"sim.dt": 1e-3, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.5}
    with warnings.catch_warnings(record=True) as w1:
        warnings.simplefilter("always")
        one = hexsweep.run(pts, coarse, backend="cpu", progress=False)
    with warnings.catch_warnings(record=True) as w2:
        warnings.simplefilter("always")
        many = hdask.run(pts, coarse, client=client, rows_per_task=10, progress=False)
    same(one, many)
    assert one.attrs["step_check_converged"] is False
    by1 = {type(w.message).__name__: w.message for w in w1}
    by2 = {type(w.message).__name__: w.message for w in w2}
    assert sorted(by1) == sorted(by2) == ["NotConvergedWarning", "StabilityWarning"], (by1, by2)
    assert [type(w.message).__name__ for w in w2].count("StabilityWarning") == 1
    step1, step2 = by1["NotConvergedWarning"].detail, by2["NotConvergedWarning"].detail
    assert step2 == step1.replace('hexsweep.last_run()["step_check"]',
                                  'full_record=True: df.attrs["manifest"]["step_check"]'), (step1, step2)
    stab = by2["StabilityWarning"].detail
    assert stab.startswith("task 0 (rows 0–9 by position, id 0 … 9): sim.dt = 0.001 s"), stab
    assert "task 3 (rows 30–39" in stab and many.attrs["warnings"] == 2


def test_import_hexsweep_does_not_import_dask():
    code = "import sys, hexsweep, hexsweep.dask; print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_without_dask_run_names_the_pip_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ImportError, match=r'pip install "dask\[distributed\]"'):
        hdask.run({"control.kp": np.ones(2)}, FIXED)


def test_a_worker_that_cannot_make_the_engine_is_named(client):
    # 1000 threads is more than the library allows on a 2-core worker (4 x its cores)
    with pytest.raises(hexsweep.ConfigError, match=r"threads=1000 on worker tcp://.*threads=1000"):
        hdask.run({"control.kp": np.ones(2)}, FIXED, client=client, threads=1000)


def test_the_readme_example_runs(client, monkeypatch, capsys):
    import contextlib
    import re

    from conftest import ROOT

    text = (ROOT / "README.md").read_text()
    start = text.index("### From Python, on a Dask cluster")
    code = re.search(r"```python\n(.*?)```", text[start:], re.S).group(1)
    assert "LocalCluster(n_workers=2, threads_per_worker=1)" in code

    @contextlib.contextmanager
    def this_cluster(**kw):  # the module's cluster, already started (a new one takes seconds)
        assert kw == {"n_workers": 2, "threads_per_worker": 1}
        yield client.cluster

    monkeypatch.setattr(distributed, "LocalCluster", this_cluster)
    ns = {}
    quiet(exec, compile(code, "README.md", "exec"), ns)
    df = ns["df"]
    assert len(df) == 1000 and (df["status"] == "ok").all() and df["E_av"].notna().all()
    # 1000 rows of 20 000 steps at 2e7 instance-steps/s: 10 tasks of 100 rows
    assert df.attrs["tasks"] == 10 and df.attrs["workers"] == 2
    assert capsys.readouterr().out.startswith("10 2 ")


def test_no_points_give_the_same_empty_frame(client):
    one = quiet(hexsweep.run, {"control.kp": np.array([])}, FIXED, backend="cpu", progress=False)
    many = quiet(hdask.run, {"control.kp": np.array([])}, FIXED, client=client, progress=False)
    same(one, many)
    assert len(many) == 0 and many.attrs["tasks"] == 1


def test_the_stubs_have_the_parameters_of_the_module():
    import ast
    import inspect
    from pathlib import Path

    tree = ast.parse(Path(hdask.__file__).with_suffix(".pyi").read_text())
    stubs = {f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)}
    for name in ("run", "plan"):
        a = stubs[name].args
        assert [x.arg for x in a.args + a.kwonlyargs] == list(inspect.signature(getattr(hdask, name)).parameters)
    assert {c.name for c in tree.body if isinstance(c, ast.ClassDef)} == {"TaskError"}
