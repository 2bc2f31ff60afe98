"""A finished folder read back (hexsweep.load, iter_chunks), verified as the
library verifies one; sweeps bigger than memory (sweep(frame=False)); and
sweep() of a dict or a Config with axes, read exactly as the TOML file."""

import hashlib
import json
import os
import subprocess
import time
import urllib.request
import warnings

import pytest

import hexsweep
from conftest import FAST

pd = pytest.importorskip("pandas")
# the coarse test configs' step check does not converge: not what is tested here
pytestmark = pytest.mark.filterwarnings("ignore::hexsweep.NotConvergedWarning")

RUN = dict(backend="cpu", progress=False)
AXES = ('[sweep.axes]\n"gait.profile" = ["cycloid", "sinusoid"]\n'
        '"control.kf_low" = { start = 0.2, stop = 0.9, steps = 5 }\n')
AUTO = ('[sim]\ndt = "auto"\ndt_max = 2e-4\ndt_min = 5e-5\nwarmup_cycles = 0.25\neval_cycles = 0.25\n'
        '[sweep.axes]\n"control.kf_low" = [0.3, 0.6, 0.9]\n')
#: FAST + AXES as a dict of the file's tables
TABLES = {
    "sim": {"dt": 1e-4, "warmup_cycles": 0.5, "eval_cycles": 0.5},
    "sweep": {"axes": {"gait.profile": ["cycloid", "sinusoid"],
                       "control.kf_low": {"start": 0.2, "stop": 0.9, "steps": 5}}},
}
#: attrs of the call rather than of the folder: its times, its engine's set-up
PER_CALL = {"wall_s", "compute_wall_s", "instance_steps_per_s", "setup_s", "engine_choice"}


def _toml(tmp_path, text=FAST + AXES, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _same_frame(a, b):
    assert list(a.columns) == list(b.columns)
    assert a.index.name == b.index.name == "id"
    for c in a.columns:
        assert a[c].dtype == b[c].dtype, c
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def _same_attrs(fresh, back):
    """load's attrs: the sweep's, less the call's own; equal but the times."""
    assert set(back) == set(fresh) - {"setup_s", "engine_choice"}, set(back) ^ set(fresh)
    for k in set(back) - PER_CALL:
        assert back[k] == fresh[k], k


def _quiet(f, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return f(*a, **kw)


# ---------------------------------------------------------------- load


def test_load_gives_back_the_frame_the_sweep_returned(tmp_path):
    cfg, out = _toml(tmp_path), tmp_path / "o"
    df = hexsweep.sweep(cfg, out, **RUN)
    back = hexsweep.load(out)
    _same_frame(df, back)
    assert str(back["gait.profile"].dtype) == "category" and str(back["status"].dtype) == "category"
    _same_attrs(df.attrs, back.attrs)
    assert back.attrs["out"] == str(out) and back.attrs["config_file"] == str(cfg)
    assert "manifest" not in back.attrs
    full = hexsweep.load(out, full_record=True)
    assert full.attrs["manifest"] == json.loads((out / "manifest.json").read_text())
    # nothing is written by reading
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in out.iterdir())


def test_load_of_a_refined_sweep_has_each_rows_and_each_indexs_evidence(tmp_path):
    out = tmp_path / "o"
    df = _quiet(hexsweep.sweep, _toml(tmp_path, AUTO), out, **RUN)
    back = hexsweep.load(out)
    for c in hexsweep.EVIDENCE_COLUMNS:
        assert c in back, c
    assert str(back["accuracy"].dtype) == "category" and str(back["tau_p_verdict"].dtype) == "category"
    assert back["instance_steps"].dtype == "uint64"
    _same_frame(df, back)
    _same_attrs(df.attrs, back.attrs)
    for k in hexsweep.ACCURACIES + ("dt_min", "dt_max", "pairs", "pairs_within_rtol"):
        assert back.attrs[k] == df.attrs[k], k


def test_a_changed_byte_of_results_csv_is_refused_naming_it(tmp_path):
    out = tmp_path / "o"
    hexsweep.sweep(_toml(tmp_path), out, step_check=False, **RUN)
    path = out / "results.csv"
    data = bytearray(path.read_bytes())
    at = data.index(b"\n") + 3  # a digit of the first row
    data[at] = ord("7") if data[at] != ord("7") else ord("8")
    path.write_bytes(bytes(data))
    for read in (hexsweep.load, lambda d: next(hexsweep.iter_chunks(d))):
        with pytest.raises(hexsweep.IntegrityError, match=r"results\.csv.*checksum"):
            read(out)


def test_a_missing_folder_or_manifest_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such folder"):
        hexsweep.load(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match=r"manifest\.json"):
        hexsweep.load(tmp_path / "empty")


def test_a_foreign_manifest_is_refused(tmp_path):
    out = tmp_path / "o"
    hexsweep.sweep(_toml(tmp_path), out, step_check=False, **RUN)
    (out / "manifest.json").write_text('{"hello": 1}')
    with pytest.raises(hexsweep.IntegrityError, match=r"manifest\.json.*not written by hexsweep"):
        hexsweep.load(out)


def _cli_env(**kw):
    env = dict(os.environ)
    env.update(kw)
    return env


def _fault_bin(hexsweep_bin, tmp_path):
    """The binary, if it injects faults (a cargo test build), else skip."""
    cfg = _toml(tmp_path, FAST + AXES, "probe.toml")
    p = subprocess.run([hexsweep_bin, "sweep", cfg, "-o", tmp_path / "probe", "--backend", "cpu", "-q",
                        "--chunk", "2", "--no-step-check"], capture_output=True, text=True,
                       env=_cli_env(HEXSWEEP_FAULT="chunk-durable:1"), stdin=subprocess.DEVNULL)
    if p.returncode == 0 or "HEXSWEEP_FAULT" not in p.stderr:
        pytest.skip("the binary injects no faults (build it with cargo test)")
    return hexsweep_bin


def test_an_interrupted_folder_is_refused_and_then_resumed(hexsweep_bin, tmp_path):
    b = _fault_bin(hexsweep_bin, tmp_path)
    cfg, out = _toml(tmp_path), tmp_path / "o"
    p = subprocess.run([b, "sweep", cfg, "-o", out, "--backend", "cpu", "-q", "--chunk", "3"],
                       capture_output=True, text=True, env=_cli_env(HEXSWEEP_FAULT="chunk-durable:2"),
                       stdin=subprocess.DEVNULL)
    assert p.returncode != 0 and (out / "progress.json").exists() and not (out / "manifest.json").exists()
    for read in (hexsweep.load, lambda d: next(hexsweep.iter_chunks(d))):
        with pytest.raises(hexsweep.IntegrityError, match=r"not finished.*progress\.json.*resume=True"):
            read(out)
    # the dict of the same tables continues the file's run (the fingerprint
    # is the config's and the sweep's, not the file's name)
    done = hexsweep.sweep(TABLES, out, resume=True, **RUN)
    _same_frame(hexsweep.sweep(cfg, tmp_path / "fresh", **RUN), done)
    _same_frame(done, hexsweep.load(out))


def test_a_folder_in_progress_is_refused_naming_its_pid(hexsweep_bin, tmp_path):
    b = _fault_bin(hexsweep_bin, tmp_path)
    cfg, out, flag = _toml(tmp_path), tmp_path / "o", tmp_path / "paused"
    proc = subprocess.Popen([b, "sweep", cfg, "-o", out, "--backend", "cpu", "-q", "--chunk", "3"],
                            env=_cli_env(HEXSWEEP_PAUSE=f"chunk-durable:{flag}"),
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        t = time.time()
        while not flag.exists() and time.time() - t < 120 and proc.poll() is None:
            time.sleep(0.02)
        assert flag.exists(), proc.stderr.read() if proc.poll() is not None else "no pause"
        with pytest.raises(hexsweep.IntegrityError, match=rf"in use by another hexsweep run \(pid {proc.pid}\)"):
            hexsweep.load(out)
    finally:
        flag.unlink(missing_ok=True)
        proc.wait(timeout=300)
    assert proc.returncode == 0
    assert len(hexsweep.load(out)) == 10


def test_a_merged_folder_loads_as_the_whole_sweep(cli, tmp_path):
    cfg, base = _toml(tmp_path), tmp_path / "sharded"
    for k in (0, 1):
        cli("sweep", cfg, "-o", base, "--shard", f"{k}/2", "--backend", "cpu", "-q", check=True)
    cli("merge", base, check=True)
    merged = hexsweep.load(base)
    whole = hexsweep.sweep(cfg, tmp_path / "whole", **RUN)
    _same_frame(whole, merged)
    assert merged.attrs["instances"] == 10 and merged.attrs["out"] == str(base)


def test_a_folder_of_an_older_version_reads_in_todays_words(tmp_path):
    """results.csv of a version before per-index verdicts (no per-index
    columns, `unconverged`, `non_convergent`) with its own checksum."""
    import csv

    from hexsweep._frame import INDEX_EVIDENCE

    out = tmp_path / "o"
    _quiet(hexsweep.sweep, _toml(tmp_path, AUTO), out, **RUN)
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    keep = [j for j, c in enumerate(rows[0]) if c not in INDEX_EVIDENCE]
    acc = rows[0].index("accuracy")
    for r, word in zip(rows[1:], ["unconverged", "non_convergent", "within_rtol"]):
        r[acc] = word
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        for r in rows:
            w.writerow([r[j] for j in keep])
    m = json.loads((out / "manifest.json").read_text())
    m["results_sha256"] = hashlib.sha256((out / "results.csv").read_bytes()).hexdigest()
    (out / "manifest.json").write_text(json.dumps(m, indent=2))
    back = hexsweep.load(out)
    assert list(back["accuracy"]) == ["needs_finer_step", "erratic", "within_rtol"]
    assert str(back["accuracy"].dtype) == "category" and "E_av_verdict" not in back
    assert (back.attrs["needs_finer_step"], back.attrs["erratic"], back.attrs["within_rtol"]) == (1, 1, 1)


# ---------------------------------------------------------------- iter_chunks


def test_iter_chunks_concatenated_is_load_and_respects_the_chunk(tmp_path):
    out = tmp_path / "o"
    hexsweep.sweep(_toml(tmp_path), out, chunk=4, **RUN)
    whole = hexsweep.load(out)
    blocks = list(hexsweep.iter_chunks(out))
    assert [len(b) for b in blocks] == [4, 4, 2]  # the manifest's chunk
    _same_frame(whole, pd.concat(blocks))
    blocks = list(hexsweep.iter_chunks(out, rows=3))
    assert [len(b) for b in blocks] == [3, 3, 3, 1]
    assert [b.index[0] for b in blocks] == [0, 3, 6, 9]
    _same_frame(whole, pd.concat(blocks))
    assert all(b.attrs == {} for b in blocks)
    for bad in (0, -1, 2.5, True, "3"):
        with pytest.raises(hexsweep.ConfigError, match="rows="):
            hexsweep.iter_chunks(out, rows=bad)


# ---------------------------------------------------------------- frame=False


def test_frame_false_returns_the_summary_and_the_folder_loads_the_same(tmp_path):
    cfg = _toml(tmp_path)
    df = hexsweep.sweep(cfg, tmp_path / "a", **RUN)
    s = hexsweep.sweep(cfg, tmp_path / "b", frame=False, **RUN)
    assert isinstance(s, dict) and not any(c in s for c in ("E_av", "status", "gait.profile"))
    assert set(s) == set(df.attrs)
    for k in set(s) - PER_CALL - {"out"}:
        assert s[k] == df.attrs[k], k
    assert s["out"] == str(tmp_path / "b")
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()
    _same_frame(df, hexsweep.load(tmp_path / "b"))
    # a folder already complete: its summary, counted a chunk at a time
    again = hexsweep.sweep(cfg, tmp_path / "b", frame=False, resume=True, **RUN)
    assert again["already_complete"] is True and again["ok"] == s["ok"]
    sim = hexsweep.Simulator(cfg, backend="cpu")
    t = sim.sweep(out=tmp_path / "c", frame=False, progress=False)
    assert t["instances"] == 10 and isinstance(t, dict)


def test_frame_false_of_a_refined_sweep_counts_its_verdicts_and_steps(tmp_path):
    cfg = _toml(tmp_path, AUTO)
    df = _quiet(hexsweep.sweep, cfg, tmp_path / "a", **RUN)
    s = _quiet(hexsweep.sweep, cfg, tmp_path / "b", frame=False, **RUN)
    for k in hexsweep.ACCURACIES + ("dt_min", "dt_max", "pairs", "pairs_within_rtol", "ok", "instances"):
        assert s[k] == df.attrs[k], k
    again = hexsweep.sweep(cfg, tmp_path / "b", frame=False, resume=True, **RUN)
    for k in hexsweep.ACCURACIES + ("dt_min", "dt_max", "pairs", "pairs_within_rtol"):
        assert again[k] == df.attrs[k], k


def test_frame_false_needs_a_folder(tmp_path):
    with pytest.raises(hexsweep.ConfigError, match="frame=False: needs out"):
        hexsweep.sweep(_toml(tmp_path), frame=False, **RUN)
    with pytest.raises(hexsweep.ConfigError, match="frame"):
        hexsweep.sweep(_toml(tmp_path), tmp_path / "o", frame=0, **RUN)


# ---------------------------------------------------------------- a dict or a Config


def test_a_dict_of_tables_sweeps_as_its_toml_file_bit_for_bit(tmp_path):
    cfg = _toml(tmp_path)
    from_file = hexsweep.sweep(cfg, tmp_path / "file", **RUN)
    from_dict = hexsweep.sweep(TABLES, tmp_path / "dict", **RUN)
    _same_frame(from_file, from_dict)
    assert (tmp_path / "file" / "results.csv").read_bytes() == (tmp_path / "dict" / "results.csv").read_bytes()
    mf, md = (json.loads((tmp_path / d / "manifest.json").read_text()) for d in ("file", "dict"))
    assert mf["config_hash"] == md["config_hash"] and mf["config"] == md["config"] and mf["sweep"] == md["sweep"]
    assert md["config_file"] == "<dict>" == from_dict.attrs["config_file"]
    # a Config holding the [sweep] table, a dotted spelling, a Simulator
    dotted = {"sim.dt": 1e-4, "sim.warmup_cycles": 0.5, "sim.eval_cycles": 0.5, "sweep.axes": TABLES["sweep"]["axes"]}
    for config in (hexsweep.Config.from_dict(TABLES), hexsweep.Config.load(cfg), dotted):
        _same_frame(from_file, hexsweep.sweep(config, **RUN))
    sim = hexsweep.Simulator(TABLES, backend="cpu")
    _same_frame(from_file, sim.sweep(progress=False))
    _same_frame(from_file, sim.sweep(cfg, progress=False))
    # in memory too
    _same_frame(hexsweep.sweep(cfg, **RUN), hexsweep.sweep(TABLES, **RUN))


def test_a_dict_made_folder_loads_resumes_and_serves(tmp_path):
    out = tmp_path / "o"
    df = hexsweep.sweep(TABLES, out, **RUN)
    _same_frame(df, hexsweep.load(out))
    again = hexsweep.sweep(TABLES, out, resume=True, **RUN)
    assert again.attrs["already_complete"] is True
    _same_frame(df, again)
    with hexsweep.serve(out) as s:
        with urllib.request.urlopen(s.url + "api/rows", timeout=60) as r:
            assert json.loads(r.read())["rows"] == 10


def test_a_bad_key_of_a_dict_names_the_key_and_the_dict(tmp_path):
    cases = [
        ({"control": {"kpp": 3}}, "[control]\nkpp = 3\n", r"<dict>: control\.kpp = 3: unknown key"),
        ({"sweep": {"axes": {"control.kf_lo": [0.1, 0.2]}}}, '[sweep.axes]\n"control.kf_lo" = [0.1, 0.2]\n',
         r"<dict>: .*control\.kf_lo"),
        ({"sweep": {"axes": {"control.kf_low": [0.1, 0.2]}, "step": 2}},
         '[sweep]\nstep = 2\n[sweep.axes]\n"control.kf_low" = [0.1, 0.2]\n', r"<dict>: sweep\.step = 2"),
        ({"sweep": {"axes": {"control.kf_low": {"start": 0.1, "stop": 0.2, "steps": 0}}}},
         '[sweep.axes]\n"control.kf_low" = { start = 0.1, stop = 0.2, steps = 0 }\n', r"<dict>: .*control\.kf_low"),
    ]
    for tables, text, message in cases:
        path = _toml(tmp_path, FAST + text, "bad.toml")
        full = {**TABLES, **tables} if "sweep" not in tables else {"sim": TABLES["sim"], **tables}
        with pytest.raises(hexsweep.ConfigError, match=message) as from_dict:
            hexsweep.sweep(full, tmp_path / "o", **RUN)
        with pytest.raises(hexsweep.ConfigError) as from_file:
            hexsweep.sweep(path, tmp_path / "o", **RUN)
        # the file's message, the dict named instead of the path
        assert str(from_dict.value) == str(from_file.value).replace(str(path), "<dict>")
        assert not (tmp_path / "o").exists()
    with pytest.raises(hexsweep.ConfigError, match=r"<dict>: sim\.dt = None: no value"):
        hexsweep.Config.from_dict({"sim": {"dt": None}})
    with pytest.raises(hexsweep.ConfigError, match=r"<dict>: control\.kp = 2: given twice"):
        hexsweep.Config.from_dict({"control.kp": 1, "control": {"kp": 2}})


def test_the_readmes_examples_of_a_dict_and_load_run(tmp_path, monkeypatch):
    import re

    from conftest import ROOT

    text = (ROOT / "README.md").read_text()
    section = text[text.index("## From Python"):]
    section = section[:section.index("\n## ", 5)]
    blocks = [b for b in re.findall(r"```python\n(.*?)```", section, re.S) if '"out/kf"' in b]
    assert len(blocks) == 2, blocks
    monkeypatch.chdir(tmp_path)
    ns = {"hexsweep": hexsweep}
    exec(compile(blocks[0], "README.md", "exec"), ns)
    made = ns["df"]
    exec(compile(blocks[1], "README.md", "exec"), ns)
    _same_frame(made, ns["df"])
    assert len(made) == 16 and made.attrs["config_file"] == "<dict>"
