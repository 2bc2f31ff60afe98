"""Input: a DataFrame's other columns and index survive; every mistake is a
ConfigError naming the argument, in Python's words."""

import inspect

import numpy as np
import pytest

import hexsweep
from hexsweep import _native

SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.5}
RUN = dict(backend="cpu", progress=False, step_check=False)


def test_other_columns_pass_through_and_the_index_is_kept():
    pd = pytest.importorskip("pandas")
    when = pd.to_datetime(["2024-01-01", "2024-01-02", "2024-01-03"])
    pts = pd.DataFrame(
        {
            "run_id": ["a", "b", "c"],
            "control.kf_low": [0.3, 0.5, 0.7],
            "when": when,
            "weight": pd.array([1, None, 3], dtype="Int64"),
            "gait.profile": ["cycloid", "sinusoid", "cycloid"],
        },
        index=pd.Index([101, 205, 309], name="trial"),
    )
    df = hexsweep.run(pts, SMALL, **RUN)
    # the input's columns first, in their order, then the results
    assert list(df.columns[:5]) == list(pts.columns)
    assert list(df.columns[5:13]) == list(hexsweep.INDEX_NAMES)
    assert df.index.equals(pts.index) and df.index.name == "trial"
    assert list(df["run_id"]) == ["a", "b", "c"]
    assert df["when"].dtype == pts["when"].dtype and (df["when"] == pts["when"]).all()
    assert df["weight"].dtype == "Int64" and df["weight"].isna().tolist() == [False, True, False]
    # the same numbers as the keys alone, and joinable back on the index
    alone = hexsweep.run({"control.kf_low": [0.3, 0.5, 0.7], "gait.profile": ["cycloid", "sinusoid", "cycloid"]},
                         SMALL, **RUN)
    assert np.array_equal(df["E_av"].to_numpy(), alone["E_av"].to_numpy())
    joined = pts[["run_id"]].join(df[["E_av"]])
    assert list(joined.index) == [101, 205, 309] and joined["E_av"].notna().all()


def test_a_dataframe_with_a_misspelt_key_or_no_key_is_refused():
    pd = pytest.importorskip("pandas")
    with pytest.raises(hexsweep.ConfigError, match=r"control\.kpp: unknown key \(did you mean `control\.kp`\?\)"):
        hexsweep.run(pd.DataFrame({"control.kpp": [1.0], "label": ["x"]}), SMALL, **RUN)
    with pytest.raises(hexsweep.ConfigError, match="points: no column is a config key"):
        hexsweep.run(pd.DataFrame({"label": ["x"]}), SMALL, **RUN)
    with pytest.raises(hexsweep.ConfigError, match='points: column "E_av" is a result column'):
        hexsweep.run(pd.DataFrame({"control.kp": [1000.0], "E_av": [1.0]}), SMALL, **RUN)


COUNT_CASES = [
    (lambda v: hexsweep.run({"control.kp": [1000.0]}, SMALL, threads=v, **RUN), "threads", "threads"),
    (lambda v: hexsweep.Simulator(SMALL, backend="cpu", threads=v), "threads", "threads"),
    (lambda v: hexsweep.simulate(SMALL, trace_every=v), "trace_every", "steps"),
    (lambda v: hexsweep.traces({"control.kp": [1000.0]}, SMALL, every=v, backend="cpu"), "every", "steps"),
    (lambda v: hexsweep.run({"control.kp": [1000.0]}, SMALL, verify=v, **RUN), "verify", "spot checks"),
]


@pytest.mark.parametrize("i", range(len(COUNT_CASES)))
@pytest.mark.parametrize("bad", [-1, 0, 2.5, True])
def test_bad_counts_are_config_errors_naming_the_argument(i, bad):
    call, name, of = COUNT_CASES[i]
    if name == "verify" and bad == 0:
        bad = -1  # verify=0 is "none"
    with pytest.raises(hexsweep.ConfigError) as e:
        call(bad)
    msg = str(e.value)
    assert msg.startswith(f"{name}={bad!r}: expected a whole number of {of}"), msg
    assert "Overflow" not in type(e.value).__name__


def test_chunk_of_a_sweep_must_be_positive(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text('[sim]\ndt = 1e-4\nwarmup_cycles = 0\neval_cycles = 0.5\n[sweep.axes]\n"control.kp" = [1000, 2000]\n')
    for bad in (0, -2):
        with pytest.raises(hexsweep.ConfigError, match=rf"^chunk={bad}: expected a whole number of instances, 1 or more"):
            hexsweep.sweep(cfg, tmp_path / "o", backend="cpu", progress=False, chunk=bad)
    assert not (tmp_path / "o").exists()


def test_masked_arrays_are_refused_whatever_their_mask():
    for mask in ([False, True], [False, False]):
        a = np.ma.masked_array([0.3, 0.5], mask=mask)
        with pytest.raises(hexsweep.ConfigError, match=r'points\["control.kf_low"\] is a masked array'):
            hexsweep.run({"control.kf_low": a}, SMALL, **RUN)


def test_rows_are_numbered_by_position_everywhere(tmp_path):
    pd = pytest.importorskip("pandas")
    # a bad value found by Python, by the library's key check and by its model check
    cases = [
        ({"control.kp": [1000.0, 2000.0, float("nan")]}, "points: control.kp (row 2) = NaN"),
        ({"robot.m1": [1.0, 1.0, -2.0]}, "points: robot.m1 (row 2) = -2: must be > 0"),
        ({"gait.body_height": [0.9, 0.9, 1.2]}, "(row 2)"),
    ]
    for pts, want in cases:
        # by position; a DataFrame's row by its index label too
        labelled = want.replace("(row 2)", "(row 2, index 9)")
        for given, said in ((pts, want), (pd.DataFrame(pts, index=[7, 8, 9]), labelled)):
            with pytest.raises(hexsweep.ConfigError) as e:
                hexsweep.run(given, SMALL, **RUN)
            assert said in str(e.value), str(e.value)
            assert "line" not in str(e.value) and "instance" not in str(e.value)
    # a [sweep] table's rows too
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[sweep.axes]\n"robot.m1" = [1.0, -2.0]\n')
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.sweep(cfg, backend="cpu", progress=False)
    assert "instance" not in str(e.value) and "--" not in str(e.value), str(e.value)


def test_messages_use_python_words():
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.Config().with_({"control.kq": 1500})
    assert str(e.value).startswith("overrides: control.kq = 1500: unknown key"), str(e.value)
    with pytest.raises(hexsweep.ConfigError) as e:
        hexsweep.run({"control.kp": [1.0]}, backend="tpu")
    assert str(e.value).startswith('backend="tpu": expected'), str(e.value)
    # each argument the library's messages name, in Python's words: the
    # parameter of this package that gives it, never a flag
    words = {name: (given, valued) for name, given, valued in _native.arg_words()}
    assert words["resume"] == ("resume=True", "resume V") and words["force"][0] == "force=True"
    assert words["set"][0] == "overrides" and words["precision"][1] == 'precision="V"'
    assert words["allow-mixed"][0] == "the command line's allow-mixed option"
    assert len(words) == 25 and not any("--" in g or "--" in v for g, v in words.values())
    params = set(inspect.signature(hexsweep.sweep).parameters)
    for name in ("resume", "force", "points", "backend", "precision", "chunk", "threads", "out", "output-format"):
        assert words[name][0].split("=")[0] in params, name
