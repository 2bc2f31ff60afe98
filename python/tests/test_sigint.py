"""Ctrl-C (SIGINT) stops every long call within 2 s, as KeyboardInterrupt:
simulate, a reference run, the step check, traces, a sweep into a folder
(which leaves nothing that looks complete)."""

import os
import signal
import subprocess
import sys
import time

import pytest

# Each case starts a call far too long to end (minutes to hours) and prints
# "go" once it is under way; for "check", once the step check has begun
# (the progress names its stage).
CHILD = r"""
import sys, numpy as np, hexsweep
case, out = sys.argv[1], sys.argv[2]
LONG = {"sim.dt": 1e-5, "sim.warmup_cycles": 0, "sim.eval_cycles": 5000}
def go(*_):
    print("go", flush=True)
try:
    if case == "simulate":
        go()
        hexsweep.simulate(LONG, trace_every=1000)
    elif case == "reference":
        go()
        hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 4)}, LONG, backend="reference",
                     progress=False, step_check=False)
    elif case == "traces":
        go()
        hexsweep.traces({"control.kf_low": np.linspace(0.2, 0.9, 4)}, LONG, every=1000, columns=["xH"],
                        backend="cpu")
    elif case == "check":
        first = {}
        def progress(flag):
            def cb(done, total, stage=""):
                if stage == "step check" and not first.get("said"):
                    first["said"] = True
                    go()
            return cb, lambda: None
        hexsweep._calls._progress_callback = progress
        # the run itself is short (a second or so); its check at dt/2, dt/4 long
        cfg = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 40}
        hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 8)}, cfg, backend="cpu", threads=1)
    elif case == "sweep_check":
        import pathlib
        first = {}
        def progress(flag):
            def cb(done, total, stage=""):
                if stage == "step check" and not first.get("said"):
                    first["said"] = True
                    go()
            return cb, lambda: None
        hexsweep._calls._progress_callback = progress
        cfg = pathlib.Path(out).with_suffix(".toml")
        cfg.write_text('[sim]\ndt = 1e-4\nwarmup_cycles = 0\neval_cycles = 20\n'
                       '[sweep.axes]\n"control.kf_low" = [0.3, 0.5, 0.7]\n')
        hexsweep.sweep(cfg, out, backend="cpu", threads=1)
    elif case == "sweep_out":
        import pathlib
        cfg = pathlib.Path(out).with_suffix(".toml")
        cfg.write_text('[sim]\ndt = 1e-5\nwarmup_cycles = 0\neval_cycles = 5000\n'
                       '[sweep.axes]\n"control.kf_low" = [0.3, 0.5]\n')
        go()
        hexsweep.sweep(cfg, out, backend="reference", progress=False)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
    sys.exit(130)
"""


def _interrupt(case, tmp_path, after=1.0):
    """Starts the case, sends SIGINT `after` s past its "go", and returns
    (seconds from the signal to the exit, stdout)."""
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD, case, str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
    )
    try:
        line = p.stdout.readline()
        assert line.strip() == "go", (line, p.stderr.read() if p.poll() is not None else "")
        time.sleep(after)
        assert p.poll() is None, "the call ended before the signal"
        sent = time.perf_counter()
        os.kill(p.pid, signal.SIGINT)
        rest, err = p.communicate(timeout=30)
        took = time.perf_counter() - sent
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return took, rest, err, out


@pytest.mark.parametrize("case", ["simulate", "reference", "check", "traces"])
def test_sigint_stops_the_call_within_two_seconds(tmp_path, case):
    took, out, err, _ = _interrupt(case, tmp_path, after=1.0 if case != "check" else 0.3)
    assert "KeyboardInterrupt" in out, (out, err)
    assert "finished" not in out
    assert took < 2.0, took


def test_sigint_during_the_check_of_a_folder_sweep_leaves_no_manifest_and_resumes(tmp_path):
    took, out, err, folder = _interrupt("sweep_check", tmp_path, after=0.3)
    assert "KeyboardInterrupt" in out, (out, err)
    assert took < 2.0, took
    names = sorted(p.name for p in folder.iterdir())
    # the rows are complete and proven; the run is not (no manifest.json)
    assert "manifest.json" not in names and "results.csv" in names, names
    rows = (folder / "results.csv").read_text()
    import hexsweep

    df = hexsweep.sweep(tmp_path / "out.toml", folder, backend="cpu", resume=True, progress=False)
    assert (folder / "manifest.json").exists() and (folder / "results.csv").read_text() == rows
    assert len(df) == 3 and df.attrs["step_check_converged"] in (True, False)


def test_sigint_during_a_sweep_into_a_folder_leaves_nothing_that_looks_complete(tmp_path):
    took, out, err, folder = _interrupt("sweep_out", tmp_path)
    assert "KeyboardInterrupt" in out, (out, err)
    assert took < 2.0, took
    assert folder.is_dir()
    names = sorted(p.name for p in folder.iterdir())
    assert "results.csv" not in names and "manifest.json" not in names, names
