"""Bad input: ConfigError with the CLI's message; shape/length/dtype errors named."""

import re

import numpy as np
import pytest

import hexsweep
from conftest import FAST, cli_error


def py_error(p):
    """The CLI's one-line message as Python says it: what `--set` gave
    came from the overrides, a points file is `points="…"`, and an
    instance is a row."""
    m = re.sub(r"^--set: ", "overrides: ", cli_error(p))
    m = re.sub(r"--points (\S+)\)", r'points="\1")', m)
    return re.sub(r"\(instance (\d+)\)", r"(row \1)", m)


def test_config_error_is_a_value_error():
    assert issubclass(hexsweep.ConfigError, ValueError)


# [sweep] tables of tests/sweep_cli.rs (bad_input_exits_2_and_leaves_no_directory)
SWEEP_CASES = [
    '[sweep.axes]\n"control.kf_lwo" = [0.1]\n',
    '[sweep.axes]\n"sim.dt" = [1e-4]\n',
    '[sweep.axes]\n"control.kp" = { start = 1, stop = 2, steps = 0 }\n',
    '[sweep.axes]\n"control.kp" = { start = 0, stop = 2, steps = 3, scale = "log" }\n',
    '[sweep.axes]\n"control.kp" = []\n',
    '[sweep.axes]\n"robot.m1" = [1.0, -2.0]\n',
    "",
]


@pytest.mark.parametrize("i", range(len(SWEEP_CASES)))
def test_bad_sweep_tables_raise_the_cli_message(tmp_path, cli, i):
    cfg = tmp_path / f"bad{i}.toml"
    cfg.write_text(FAST + SWEEP_CASES[i])
    want = py_error(cli("sweep", cfg, "-o", tmp_path / "o", "--backend", "reference"))
    assert "--" not in want
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.sweep(cfg, backend="reference", progress=False)
    assert str(e.value) == want
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.sweep(cfg, tmp_path / "py", backend="reference", progress=False)
    assert str(e.value) == want
    assert not (tmp_path / "py").exists()


# points of tests/sweep_cli.rs, and a non-finite value and an out-of-reach
# trajectory: each message names the key, the value and the row's position
# (from 0, as df.iloc), in Python's words (no CSV header or line numbers)
POINT_CASES = [
    ({"control.kpp": [1000.0]}, "points: column = control.kpp: unknown key (did you mean `control.kp`?)"),
    ({"control.kp": [float("nan")]}, "points: control.kp (row 0) = NaN: must be finite"),
    ({"control.kp": [1000.0, float("inf")]}, "points: control.kp (row 1) = inf: must be finite"),
    ({"gait.body_height": [0.9, 1.2]}, "points: gait (row 1) = "),
    ({"robot.m1": [1.0, -2.0]}, "points: robot.m1 (row 1) = -2: must be > 0"),
    ({"sim.dt": [1e-4]}, "points: column = sim.dt: a global key (sim.*) cannot vary per instance"),
    ({"gait.profile": ["cycloid", "zigzag"]}, 'points: gait.profile (row 1) = zigzag: expected "cycloid" or "sinusoid"'),
]


@pytest.mark.parametrize("i", range(len(POINT_CASES)))
def test_bad_points_raise_a_config_error_naming_key_value_and_row(tmp_path, i):
    pts, want = POINT_CASES[i]
    cfg = tmp_path / "base.toml"
    cfg.write_text(FAST)
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.run(pts, cfg, backend="reference", progress=False)
    assert str(e.value).startswith(want), str(e.value)
    assert "line" not in str(e.value) and "header" not in str(e.value)


SET_CASES = [
    {"control.kq": 1500},  # unknown key, did you mean
    {"control.kp": float("nan")},  # non-finite
    {"control.kp": -1},  # out of range, over the file
    {"gait.body_height": 1.2},  # out of reach
    {"sim.dt": 0.5},
    {"gait.profile": "zigzag"},
    {"control.kp": "1\n2"},  # one line
]


@pytest.mark.parametrize("i", range(len(SET_CASES)))
def test_bad_overrides_raise_the_cli_set_message_in_python_words(tmp_path, cli, i):
    cfg = tmp_path / "c.toml"
    cfg.write_text(FAST)
    (k, v), = SET_CASES[i].items()
    sv = v if isinstance(v, str) else repr(float(v)) if isinstance(v, float) else str(v)
    want = py_error(cli("simulate", cfg, "--set", f"{k}={sv}"))
    assert "--" not in want
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.Config(cfg).with_({k: v})
    assert str(e.value) == want
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.simulate(cfg, **{k.replace(".", "_", 1): v})
    assert str(e.value) == want
    assert "\n" not in str(e.value)


BAD_FILES = [
    "[control]\nkp = 1\nkp = 2\n",  # duplicate key
    "[control]\nkp = \n",  # syntax
    "[contrl]\nkp = 1\n",  # unknown section
    "[sim]\ndt = 0\n",
    "[gait]\nbody_height = 1.2\n",
]


@pytest.mark.parametrize("i", range(len(BAD_FILES)))
def test_bad_files_raise_the_cli_message(tmp_path, cli, i):
    cfg = tmp_path / f"f{i}.toml"
    cfg.write_text(BAD_FILES[i])
    want = py_error(cli("simulate", cfg))
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.Config.load(cfg)
    assert str(e.value) == want
    with pytest.raises(hexsweep.ConfigError):
        hexsweep.run({"control.kp": [1000.0]}, cfg)


def test_lengths_shapes_and_dtypes_are_named():
    with pytest.raises(ValueError, match=r'points\["control.kp"\] has 3 rows, the others 5'):
        hexsweep.run({"control.kd": np.ones(5) * 50, "control.kp": [1.0, 2.0, 3.0]}, progress=False)
    with pytest.raises(ValueError, match=r'points\["control.kp"\] has shape \(2, 2\)'):
        hexsweep.run({"control.kp": np.ones((2, 2))}, progress=False)
    with pytest.raises(ValueError, match=r'points\["control.kp"\] has dtype <U'):
        hexsweep.run({"control.kp": np.array(["a", "b"])}, progress=False)
    with pytest.raises(ValueError, match=r'points\["gait.profile"\] has a value of type float'):
        hexsweep.run({"gait.profile": [1.0]}, progress=False)
    with pytest.raises(TypeError):
        hexsweep.run([1, 2, 3])
    with pytest.raises(ValueError, match="backend"):
        hexsweep.run({"control.kp": 1000.0}, {"sim.dt": 1e-4}, backend="tpu")


def test_scalars_broadcast_and_dataframes_are_accepted():
    pd = pytest.importorskip("pandas")
    a = hexsweep.run({"control.kf_low": [0.3, 0.6], "control.kp": 1500}, {"sim.dt": 1e-4}, backend="cpu", progress=False)
    assert list(a["control.kp"]) == [1500.0, 1500.0]
    b = hexsweep.run(pd.DataFrame({"control.kf_low": [0.3, 0.6], "control.kp": [1500, 1500]}), {"sim.dt": 1e-4},
                     backend="cpu", progress=False)
    # a DataFrame's own index is kept (here unnamed); a dict's is "id"
    pd.testing.assert_frame_equal(a, b.rename_axis("id"))
    assert b.index.name is None
    assert a["status"].dtype == "category" and list(a["status"].cat.categories) == ["ok", "diverged", "fallen"]
    assert a.attrs["dt"] == 1e-4 and a.attrs["backend"] == "cpu" and a.attrs["wall_s"] > 0


def test_config_round_trip():
    c = hexsweep.Config().with_(control_kp=1500, sim_dt=1e-4).with_({"gait.profile": "sinusoid"})
    d = c.to_dict()
    assert d["control.kp"] == 1500.0 and d["sim.dt"] == 1e-4 and d["gait.profile"] == "sinusoid"
    assert c["control_kp"] == 1500.0
    assert hexsweep.Config().with_(sim_dt="auto").to_dict()["sim.dt"] == "auto"
    assert c == hexsweep.Config().with_(d)
    assert c.validate() is c
    k = hexsweep.keys()
    assert "control.kp" in list(k.index) and k.loc["control.kp", "unit"] == "N·m/rad"
    # the key table's own rules (no second table to drift): sim.rtol is a
    # fraction, sim.dt_max at most 0.01
    assert k.loc["sim.rtol", "rule"] == "in (0, 1)" and k.loc["sim.dt_max", "rule"] == "> 0, ≤ 0.01"
    assert k.loc["gait.profile", "rule"] == '"cycloid" or "sinusoid"'
    assert all(k["meaning"].str.len() > 0) and all(k["rule"].str.len() > 0)
    assert {b["kind"] for b in hexsweep.backends()} >= {"cpu", "reference"}


def test_without_pandas_a_dict_of_arrays(monkeypatch):
    monkeypatch.setattr(hexsweep, "_pd", None)
    monkeypatch.setattr(hexsweep._calls, "_pd", None)
    r = hexsweep.run({"control.kf_low": [0.2, 0.5], "gait.profile": "sinusoid"}, {"sim.dt": 1e-4},
                     backend="cpu", progress=False)
    assert list(r)[-4:] == ["status", "stopped_at", "min_clearance", "__attrs__"]
    assert list(r["status"]) == ["ok", "ok"] and list(r["gait.profile"]) == ["sinusoid"] * 2
    assert r["E_av"].dtype == np.float64


def test_a_folder_to_resume_or_replace_says_so_in_python_words(tmp_path, cli):
    cfg = tmp_path / "c.toml"
    cfg.write_text(FAST + '[sweep.axes]\n"control.kf_low" = [0.3, 0.6]\n')
    out = tmp_path / "o"
    go = dict(backend="cpu", progress=False, step_check=False)
    hexsweep.sweep(cfg, out, **go)
    said = []
    # a second run into it: replace it with force=True (the CLI: --force)
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.sweep(cfg, out, **go)
    said.append(str(e.value))
    assert said[-1] == f"{out}: holds the results of an earlier run (use force=True to replace them)"
    p = cli("sweep", cfg, "-o", out, "--backend", "cpu", "-q")
    assert cli_error(p) == said[-1].replace("force=True", "--force")
    # resumed with another config: resume=True refuses it, force=True replaces it
    other = tmp_path / "other.toml"
    other.write_text(FAST + '[sweep.axes]\n"control.kf_low" = [0.1]\n')
    with pytest.raises(hexsweep.IntegrityError) as e:
        hexsweep.sweep(other, out, **go, resume=True)
    said.append(str(e.value))
    assert said[-1].endswith("different config or sweep; resume=True refuses it (use force=True to replace them)")
    # a progress record that cannot be read: the run is replaced with force=True
    (out / "progress.json").write_text("{")
    with pytest.raises(hexsweep.IntegrityError) as e:
        hexsweep.sweep(cfg, out, **go, resume=True)
    said.append(str(e.value))
    assert said[-1].endswith("or replace the run with force=True)"), said[-1]
    assert not any("--" in m for m in said), said
