"""Feedback that fits a cell (the notebook issue, round two, items 2, 4, 5
and 12): one progress display with a total known from the start that ends
at 100 % on success; estimates before a run; silent probes, software
adapters named, the engine's set-up counted; the smaller ones."""

import os
import re
import subprocess
import sys
import types

import numpy as np
import pytest

import hexsweep
from hexsweep import _progress

SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 1}
# three levels at least, five at most (2e-4 .. 1.25e-5)
AUTO = {"sim.dt": "auto", "sim.dt_max": 2e-4, "sim.dt_min": 1.25e-5, "sim.rtol": 1e-6,
        "sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.25}


class FakeBar:
    """tqdm's interface as _progress uses it, recording what it is told."""

    made = []

    def __init__(self, total=None, **kw):
        self.total, self.n, self.closed, self.postfix = total, 0, False, []
        self.totals, self.ns = [total], [0]
        FakeBar.made.append(self)

    def update(self, k):
        self.n += k
        self.ns.append(self.n)
        self.totals.append(self.total)

    def set_postfix_str(self, s, refresh=True):
        self.postfix.append(s)

    def close(self):
        self.closed = True


@pytest.fixture
def fake_tqdm(monkeypatch):
    FakeBar.made = []
    mod = types.ModuleType("tqdm.auto")
    mod.tqdm = FakeBar
    monkeypatch.setitem(sys.modules, "tqdm.auto", mod)
    return FakeBar


def test_a_refined_run_shows_one_bar_its_bound_from_the_start_and_ends_at_100(fake_tqdm):
    pts = {"control.kf_low": np.linspace(0.2, 0.8, 6)}
    with pytest.warns(hexsweep.NotConvergedWarning):
        hexsweep.run(pts, AUTO, backend="reference", progress=True)
    (bar,) = fake_tqdm.made
    # the total never moves: the bound (every level down to dt_min) is known at once
    assert len(set(bar.totals)) == 1, bar.totals
    assert bar.ns == sorted(bar.ns) and bar.closed
    assert bar.n == bar.total, "a call that succeeded ends at 100 %"
    assert hexsweep.last_run()["instance_steps_run"] <= bar.total
    # the stages: the refinement's levels (those the display saw: it polls
    # every 50 ms), of five from 2e-4 s down to 1.25e-5 s
    assert bar.postfix and all(re.fullmatch(r"level [1-5]/5 \(dt \d\.\d{3}e-0?\d s\)", p) for p in bar.postfix), bar.postfix
    assert len(set(bar.postfix)) >= 2, bar.postfix


def test_a_fixed_step_with_its_check_counts_the_check_from_the_start(fake_tqdm):
    pts = {"control.kf_low": np.linspace(0.2, 0.8, 6)}
    hexsweep.run(pts, SMALL, backend="cpu", progress=True)
    (bar,) = fake_tqdm.made
    assert len(set(bar.totals)) == 1 and bar.n == bar.total
    steps = hexsweep.last_run()["instance_steps"]
    # the 6 rows, and their step check at dt/2 and dt/4 (6x each)
    assert bar.total == 7 * steps
    assert "step check" in bar.postfix


def test_a_failed_call_leaves_the_bar_short_of_100(fake_tqdm):
    class Stop(FakeBar):
        def update(self, k):
            super().update(k)
            if self.n > 0:
                raise KeyboardInterrupt

    sys.modules["tqdm.auto"].tqdm = Stop
    with pytest.raises(KeyboardInterrupt):
        hexsweep.run({"control.kf_low": np.linspace(0.2, 0.8, 64)}, AUTO, backend="reference", progress=True)
    (bar,) = fake_tqdm.made
    assert bar.closed and 0 < bar.n < bar.total


def test_without_tqdm_one_throttled_line_and_100_on_success(monkeypatch, capfd):
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)  # import fails
    monkeypatch.setattr(_progress, "REDRAW_S", 0.05)
    hexsweep.run({"control.kf_low": np.linspace(0.2, 0.8, 24)}, AUTO, backend="reference", progress=True)
    err = capfd.readouterr().err
    shares = [float(p.split("%")[0].split(":")[1]) for p in err.split("\r") if "% of at most" in p]
    assert shares == sorted(shares), shares
    assert err.rstrip("\n").endswith("hexsweep: 100.0 % (done; the bound was " + err.split("the bound was ")[-1].rstrip("\n"))
    assert err.count("\n") == 1, "one line, rewritten in place"


def test_nothing_is_shown_in_a_run_without_a_terminal(capfd):
    hexsweep.run({"control.kf_low": [0.3, 0.5]}, SMALL, backend="cpu")
    assert capfd.readouterr().err == ""


def test_estimate_bounds_the_run_before_it_runs():
    pts = {"control.kf_low": np.linspace(0.2, 0.8, 6)}
    e = hexsweep.estimate(pts, AUTO, backend="cpu")
    with pytest.warns(hexsweep.NotConvergedWarning):
        hexsweep.run(pts, AUTO, backend="cpu", progress=False)
    assert e["instances"] == 6
    ran = hexsweep.last_run()["instance_steps_run"]
    assert e["instance_steps_least"] <= ran <= e["instance_steps_most"]
    assert e["instance_steps_per_s"] > 1e4 and e["seconds_least"] < e["seconds_most"]
    fixed = hexsweep.estimate(pts, SMALL, backend="cpu", step_check=False)
    assert fixed["instance_steps_least"] == fixed["instance_steps_most"]
    run = hexsweep.run(pts, SMALL, backend="cpu", progress=False, step_check=False)
    assert fixed["instance_steps_most"] == run.attrs["instance_steps"]
    with pytest.raises(hexsweep.ConfigError, match="sweep"):
        hexsweep.estimate(None, SMALL, backend="cpu")


def test_estimate_of_a_config_sweep_equals_the_cli_dry_run(tmp_path, hexsweep_bin):
    import json

    cfg = tmp_path / "s.toml"
    cfg.write_text('[sim]\ndt = 1e-4\nwarmup_cycles = 0\neval_cycles = 1\n'
                   '[sweep.axes]\n"control.kf_low" = { start = 0.2, stop = 0.8, steps = 5 }\n')
    out = tmp_path / "out"
    p = subprocess.run([hexsweep_bin, "sweep", str(cfg), "-o", str(out), "--backend", "cpu", "--dry-run", "--json"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    cli = json.loads(p.stdout)
    py = hexsweep.estimate(None, str(cfg), backend="cpu")
    for k in ("instances", "instance_steps_least", "instance_steps_most"):
        assert cli[k] == py[k], k
    assert not out.exists(), "a dry run writes nothing"


def test_probes_are_silent_and_software_adapters_named():
    code = ("import hexsweep, json; b = hexsweep.backends(); "
            "print(json.dumps([(a['kind'], a['software'], a.get('note', '')) for a in b]))")
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "XDG_RUNTIME_DIR" not in p.stderr and p.stderr == "", p.stderr
    import json

    rows = json.loads(p.stdout)
    assert rows[0][:2] == ["cpu", False]
    for kind, soft, note in rows[2:]:
        assert kind == "gpu" and (not soft or "software" in note)


def test_the_engines_setup_is_counted_once_and_auto_says_what_it_chose():
    sim = hexsweep.Simulator(SMALL, backend="auto", step_check=False)
    assert sim.setup_s > 0 and sim.chosen.startswith("backend: ")
    first = sim.run({"control.kf_low": [0.5]}, progress=False)
    second = sim.run({"control.kf_low": [0.5]}, progress=False)
    assert first.attrs["setup_s"] == sim.setup_s and second.attrs["setup_s"] == 0.0
    assert first.attrs["wall_s"] >= sim.setup_s
    assert first.attrs["engine_choice"] == sim.chosen


# ---------------------------------------------------------------- item 12


def test_exceptions_report_their_module_as_hexsweep():
    assert hexsweep.ConfigError.__module__ == "hexsweep"
    assert hexsweep.IntegrityError.__module__ == "hexsweep"
    import pickle

    e = pickle.loads(pickle.dumps(hexsweep.ConfigError("x")))
    assert isinstance(e, hexsweep.ConfigError)


def test_a_bool_in_the_config_is_a_config_error():
    with pytest.raises(hexsweep.ConfigError, match=r"control.kp = True: expected a number"):
        hexsweep.Config().with_({"control.kp": True})
    with pytest.raises(hexsweep.ConfigError, match=r"control.kp = \[1\]"):
        hexsweep.Config().with_({"control.kp": [1]})


@pytest.mark.parametrize("call", [
    lambda: hexsweep.Config().with_(kf_low=0.5),
    lambda: hexsweep.simulate(kp=1500),
    lambda: hexsweep.Config().with_({"Kp": 1500}),
])
def test_a_key_without_its_section_gets_a_did_you_mean(call):
    with pytest.raises(hexsweep.ConfigError, match=r"did you mean `control\.k"):
        call()


def test_a_row_is_named_by_its_index_label_as_well_as_its_position():
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame({"control.kp": [1000.0, 2000.0, float("nan")]}, index=["a", "b", "c"])
    with pytest.raises(hexsweep.ConfigError, match=r"control.kp \(row 2, index 'c'\) = NaN: must be finite"):
        hexsweep.run(df, SMALL, backend="cpu")
    # the library's own check (the native side), by an integer label
    df = pd.DataFrame({"robot.m1": [1.0, -2.0]}, index=[10, 20])
    with pytest.raises(hexsweep.ConfigError, match=r"robot.m1 \(row 1, index 20\) = -2: must be > 0"):
        hexsweep.run(df, SMALL, backend="cpu")
    with pytest.raises(hexsweep.ConfigError, match=r"\(row 1, index 20\)"):
        hexsweep.estimate(df, SMALL, backend="cpu")
    # a fresh frame's index is the positions: said once
    with pytest.raises(hexsweep.ConfigError, match=r"robot.m1 \(row 1\) = -2"):
        hexsweep.run(df.reset_index(drop=True), SMALL, backend="cpu")


def test_repr_of_a_config_shows_its_overrides():
    assert repr(hexsweep.Config()) == "hexsweep.Config()"
    c = hexsweep.Config().with_(control_kp=1500, sim_dt=1e-4)
    assert repr(c) == "hexsweep.Config({'control.kp': 1500.0, 'sim.dt': 0.0001})"
    assert c.overrides() == {"control.kp": 1500.0, "sim.dt": 0.0001}


def test_dir_lists_the_api_only():
    names = dir(hexsweep)
    assert "run" in names and "Simulator" in names and "estimate" in names
    for inner in ("np", "os", "Any", "json", "Optional"):
        assert inner not in names, inner


def test_the_accessor_gives_short_names():
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame({"control.kp": [1.0, 2.0], "control.kd": [3.0, 4.0], "body.kx": [1, 2], "ground.kx": [3, 4]})
    assert list(df.hexsweep.kp) == [1.0, 2.0]
    assert "kd" in dir(df.hexsweep)
    with pytest.raises(AttributeError, match="ambiguous.*body.kx, ground.kx"):
        df.hexsweep.kx
    with pytest.raises(AttributeError, match="short names: kd, kp"):
        df.hexsweep.nope


def test_the_simulator_methods_carry_full_docstrings():
    for name in ("run", "sweep", "simulate", "traces", "estimate"):
        doc = getattr(hexsweep.Simulator, name).__doc__ or ""
        assert len(doc.split()) >= 25, (name, doc)
