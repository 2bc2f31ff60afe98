"""A column that looks like a config key is never a silent label: a
misnamed key would run every robot at the key's default (issue 32, item 1).
Dicts, DataFrames and the CLI's --points follow the library's one rule."""

import numpy as np
import pytest

import hexsweep
from hexsweep import ConfigError

SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.25}
RUN = dict(backend="cpu", progress=False, step_check=False)


@pytest.mark.parametrize(
    "name, key, how",
    [
        ("kd", "control.kd", "the key without its section"),
        ("Kd", "control.kd", "the key without its section"),
        ("control_kd", "control.kd", "an underscore for its dot"),
        ("Control.Kd", "control.kd", "the same key in another case"),
        ("kf_lwo", "control.kf_low", "a near miss of the key without its section"),
    ],
)
def test_a_misnamed_column_is_an_error_naming_the_key(name, key, how):
    pd = pytest.importorskip("pandas")
    pts = pd.DataFrame({"control.kp": [1000.0, 3000.0], name: [10.0, 250.0]})
    with pytest.raises(ConfigError) as e:
        hexsweep.run(pts, SMALL, **RUN)
    text = str(e.value)
    assert f'column "{name}"' in text and f'"{key}"' in text and how in text, text
    assert f'passthrough=["{name}"]' in text, text
    # traces take points by the same rule
    with pytest.raises(ConfigError, match=key):
        hexsweep.traces(pts, SMALL, backend="cpu", every=100)


def test_the_papers_symbol_is_a_key_too():
    pd = pytest.importorskip("pandas")
    pts = pd.DataFrame({"control.kp": [1000.0], "y_F0": [0.02]})
    with pytest.raises(ConfigError, match=r'"control.foot_threshold" \(the paper\'s symbol\)'):
        hexsweep.run(pts, SMALL, **RUN)


def test_a_genuine_label_passes_and_passthrough_keeps_a_keylike_one():
    pd = pytest.importorskip("pandas")
    pts = pd.DataFrame({"control.kd": [10.0, 250.0], "label": ["a", "b"], "velocity": [1.0, 2.0]})
    with pytest.raises(ConfigError, match='"gait.velocity"'):
        hexsweep.run(pts, SMALL, **RUN)
    df = hexsweep.run(pts, SMALL, passthrough=["velocity"], **RUN)
    assert list(df["label"]) == ["a", "b"] and list(df["velocity"]) == [1.0, 2.0]
    # the rows ran at their own Kd, not at the default: the indices differ
    assert df["E_av"].iloc[0] != df["E_av"].iloc[1]
    alone = hexsweep.run({"control.kd": [10.0, 250.0]}, SMALL, **RUN)
    assert np.array_equal(df["E_av"].to_numpy(), alone["E_av"].to_numpy())
    sim = hexsweep.Simulator(SMALL, backend="cpu", step_check=False)
    assert np.array_equal(sim.run(pts, passthrough=["velocity"], progress=False)["E_av"].to_numpy(),
                          alone["E_av"].to_numpy())


def test_passthrough_names_labels_of_the_frame_only():
    pd = pytest.importorskip("pandas")
    pts = pd.DataFrame({"control.kd": [10.0], "label": ["a"]})
    with pytest.raises(ConfigError, match="'nope' is not a column"):
        hexsweep.run(pts, SMALL, passthrough=["nope"], **RUN)
    with pytest.raises(ConfigError, match='"control.kd" is a config key'):
        hexsweep.run(pts, SMALL, passthrough=["control.kd"], **RUN)
    with pytest.raises(ConfigError, match="expected a list of column labels"):
        hexsweep.run(pts, SMALL, passthrough="label", **RUN)
    with pytest.raises(ConfigError, match="a dict of points has no labels"):
        hexsweep.run({"control.kd": [10.0]}, SMALL, passthrough=["label"], **RUN)


def test_a_dict_and_the_cli_name_the_same_key(tmp_path, cli):
    with pytest.raises(ConfigError, match=r"did you mean `control.kd`\? the key without its section"):
        hexsweep.run({"control.kp": [1000.0], "kd": [10.0]}, SMALL, **RUN)
    csv = tmp_path / "points.csv"
    csv.write_text("control.kp,kd\n1000,10\n")
    cfg = tmp_path / "c.toml"
    cfg.write_text("[sim]\ndt = 1e-4\nwarmup_cycles = 0\neval_cycles = 0.25\n")
    out = cli("sweep", cfg, "--points", csv, "--out", tmp_path / "o", "--backend", "cpu", "--no-step-check", "-q")
    assert out.returncode != 0
    assert "kd" in out.stderr and "did you mean `control.kd`? the key without its section" in out.stderr, out.stderr


def test_a_column_like_a_global_key_says_it_goes_in_the_config():
    pd = pytest.importorskip("pandas")
    pts = pd.DataFrame({"control.kd": [10.0], "warmup_cycles": [2.0]})
    with pytest.raises(ConfigError, match=r'"sim.warmup_cycles" .*: sim.warmup_cycles is global, set it in the config'):
        hexsweep.run(pts, SMALL, **RUN)
    # a result column's own name is refused as such first (not as "sim.dt")
    with pytest.raises(ConfigError, match='column "dt" is a result column of its own'):
        hexsweep.run(pd.DataFrame({"control.kd": [10.0], "dt": [1e-4]}), SMALL, **RUN)
