"""The GIL is released during a run; Ctrl-C (KeyboardInterrupt) stops it."""

import _thread
import threading
import time

import numpy as np
import pytest

import hexsweep

# about 5e8 instance-steps: tens of seconds on 2 cores, never run to the end
LONG = {"control.kf_low": np.linspace(0.2, 0.9, 4096)}
LONG_CFG = {"sim.dt": 1e-5, "sim.warmup_cycles": 2, "sim.eval_cycles": 10}


def test_another_thread_runs_during_a_run():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.01)

    t = threading.Thread(target=count)
    pts = {"control.kf_low": np.linspace(0.2, 0.9, 128)}
    t.start()
    try:
        t0 = time.perf_counter()
        hexsweep.run(pts, {"sim.dt": 1e-5}, backend="cpu", progress=False)
        t1 = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if t0 < x < t1]
    assert t1 - t0 > 0.3, "the run is too short to tell"
    # the counter ran all along (a held GIL would freeze it for the whole run)
    assert len(during) >= 0.3 * (t1 - t0) / 0.01 * 0.5, (len(during), t1 - t0)
    gaps = np.diff([t0] + during + [t1])
    assert gaps.max() < 1.5, gaps.max()


def test_keyboard_interrupt_stops_a_run():
    timer = threading.Timer(1.0, _thread.interrupt_main)
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        hexsweep.run(LONG, LONG_CFG, backend="cpu", progress=False)
    took = time.perf_counter() - t0
    timer.cancel()
    assert took < 4.0, took


def test_keyboard_interrupt_stops_a_sweep_into_a_folder(tmp_path):
    cfg = tmp_path / "long.toml"
    cfg.write_text(
        "[sim]\ndt = 1e-5\nwarmup_cycles = 2\neval_cycles = 10\n"
        '[sweep.axes]\n"control.kf_low" = { start = 0.2, stop = 0.9, steps = 2048 }\n'
    )
    timer = threading.Timer(1.0, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        hexsweep.sweep(cfg, tmp_path / "o", backend="cpu", progress=False, step_check=False, chunk=8)
    timer.cancel()
    # nothing that looks complete is left
    assert not (tmp_path / "o" / "results.csv").exists()
    assert time.perf_counter() - t0 < 10
