"""The Python call's overhead: small calls against the bare engine, traces
against simulate calls, an optimiser's loop, and a big call against the CLI.

    python benches/python_overhead.py [--bin target/release/hexsweep] [--repeats 5] [--no-cli]

1. Per-call time of ``Simulator.run`` (cpu backend, no step check) for
   N = 1, 8, 64 robots at 100 and 10k steps, against the bare engine in the
   same run: one ``Backend::run`` of the same batch timed inside Rust
   (``NativeEngine.time_batch``: no pipeline, no conversion, no DataFrame).
   Median of --calls calls each; the overhead in ms and in percent.
2. ``traces()`` of 256 robots against 256 ``simulate(trace_every=...)``
   calls (the same traces, bit for bit), wall time.
3. A scipy Nelder–Mead loop of 120 evaluations of one robot (10k steps),
   wall time: with the step check (the default), without it, and through
   the module-level ``run`` (its cached engine).
4. ``df["E_av"] * 2`` on a result (pandas copies ``df.attrs``).
5. hexsweep.run on N = 4096 copies of the paper's robot for 2000 steps
   against ``hexsweep bench`` (the CLI) in the same run, best of --repeats
   (skipped with --no-cli or without the binary).
"""

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

import hexsweep
from hexsweep import _native

N_BIG, STEPS_BIG, DT = 4096, 2000, 1e-5


def steps_cfg(steps, dt=DT):
    """A config of exactly `steps` steps (no warm-up), as backend::bench::paper_batch."""
    cycle = hexsweep.Config()["gait.step_length"] / hexsweep.Config()["gait.velocity"]
    return {"sim.dt": dt, "sim.warmup_cycles": 0, "sim.eval_cycles": steps * dt / cycle}


def median_s(f, calls):
    ts = []
    for _ in range(calls):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def per_call_table(calls):
    print("\n1. Per-call time, Simulator.run (cpu, step_check=False) vs the bare engine")
    print(f"{'N':>4} {'steps':>6} {'Simulator.run':>14} {'bare engine':>12} {'overhead':>10} {'':>8}")
    for steps in (100, 10_000):
        cfg = steps_cfg(steps)
        sim = hexsweep.Simulator(cfg, backend="cpu", step_check=False)
        c = sim.config._native
        for n in (1, 8, 64):
            pts = {"control.kf_low": np.linspace(0.3, 0.7, n)}
            keys, cols = ["control.kf_low"], [pts["control.kf_low"]]
            df = sim.run(pts, progress=False)
            assert df.attrs["instance_steps"] == n * steps, df.attrs
            k = max(5, min(calls, int(2.0 / max(df.attrs["wall_s"], 1e-4))))
            py = median_s(lambda: sim.run(pts, progress=False), k)
            # the engine's own time, as timed inside Rust
            bare = statistics.median(sim._engine.time_batch(c, keys, cols, n) for _ in range(k))
            print(f"{n:>4} {steps:>6} {py * 1e3:>11.3f} ms {bare * 1e3:>9.3f} ms "
                  f"{(py - bare) * 1e3:>7.3f} ms {100 * (py - bare) / bare:>+7.1f} %")


def traces_table():
    print("\n2. traces() of 256 robots vs 256 simulate() calls (every 10th step, all 115 columns, 2000 steps)")
    cfg = steps_cfg(2000, dt=1e-4)
    kf = np.linspace(0.2, 0.9, 256)
    t = time.perf_counter()
    ds = hexsweep.traces({"control.kf_low": kf}, cfg, every=10, backend="cpu")
    tr_s = time.perf_counter() - t
    t = time.perf_counter()
    last = None
    for x in kf:
        last = hexsweep.simulate(cfg, trace_every=10, control_kf_low=float(x))
    sim_s = time.perf_counter() - t
    want = last["trace"]["xH_3"].to_numpy()
    assert np.array_equal(ds["xH"].to_numpy()[-1, : len(want), 3], want)
    print(f"traces(): {tr_s:.3f} s; 256 simulate(): {sim_s:.3f} s ({sim_s / tr_s:.2f}x)")


def optimiser_table():
    print("\n3. scipy Nelder-Mead, 120 evaluations of one robot (10k steps, dt = 1e-4), wall time")
    try:
        from scipy.optimize import minimize
    except ImportError:
        print("(scipy not installed)")
        return
    cfg = steps_cfg(10_000, dt=1e-4)

    def loop(evaluate):
        count = [0]

        def f(x):
            count[0] += 1
            df = evaluate({"control.kf_low": [float(np.clip(x[0], 0, 0.95))],
                           "control.kf_high": [float(np.clip(x[1], 0.3, 1))]})
            e = df["E_av"].iloc[0]
            return e if np.isfinite(e) else 1e9

        t = time.perf_counter()
        minimize(f, [0.5, 0.7], method="Nelder-Mead", options={"maxfev": 120, "maxiter": 120})
        return time.perf_counter() - t, count[0]

    with_check = hexsweep.Simulator(cfg, backend="cpu")
    without = hexsweep.Simulator(cfg, backend="cpu", step_check=False)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hexsweep.HexsweepWarning)
        for label, ev in (
            ("Simulator, step check on (default)", lambda p: with_check.run(p, progress=False)),
            ("Simulator, step_check=False", lambda p: without.run(p, progress=False)),
            ("hexsweep.run, step_check=False", lambda p: hexsweep.run(p, cfg, backend="cpu", progress=False,
                                                                        step_check=False)),
        ):
            s, n = loop(ev)
            print(f"{label:<38} {s:7.3f} s ({n} evaluations, {1e3 * s / n:.1f} ms each)")


def attrs_table():
    print("\n4. df['E_av'] * 2 on a 64-row result (pandas deep-copies attrs)")
    import copy

    cfg = steps_cfg(100)
    df = hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 64)}, cfg, backend="cpu", progress=False)
    size = len(json.dumps(df.attrs))
    bare = df.copy()
    bare.attrs = {}
    t_lean = median_s(lambda: df["E_av"] * 2, 2000)
    t_none = median_s(lambda: bare["E_av"] * 2, 2000)
    full = df.copy()
    full.attrs = copy.deepcopy(df.attrs)
    full.attrs["manifest"] = hexsweep.last_run()
    t_full = median_s(lambda: full["E_av"] * 2, 2000)
    print(f"attrs {size} B: {t_lean * 1e3:.3f} ms; no attrs: {t_none * 1e3:.3f} ms; "
          f"with the full record ({len(json.dumps(full.attrs))} B): {t_full * 1e3:.3f} ms")


def cli_table(binary, repeats):
    print(f"\n5. N = {N_BIG}, {STEPS_BIG} steps: hexsweep.run vs hexsweep bench (the CLI)")
    if not os.path.exists(binary):
        print(f"(no binary at {binary})")
        return
    cfg = steps_cfg(STEPS_BIG)
    pts = {"control.kp": np.full(N_BIG, hexsweep.Config()["control.kp"])}
    hexsweep.run(pts, steps_cfg(16), backend="cpu", progress=False)
    py_best = cli_s = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        df = hexsweep.run(pts, cfg, backend="cpu", progress=False, step_check=False)
        py_best = min(py_best, time.perf_counter() - t)
        assert len(df) == N_BIG and df.attrs["instance_steps"] == N_BIG * STEPS_BIG, df.attrs
        cli = subprocess.run(
            [binary, "bench", "--instances", str(N_BIG), "--steps", str(STEPS_BIG), "--backend", "cpu",
             "--dt", str(DT), "--json"],
            capture_output=True, text=True, check=True,
        )
        m = json.loads(cli.stdout.strip().splitlines()[-1])
        cli_s = min(cli_s, m["wall_s"])
    over = 100.0 * (py_best - cli_s) / cli_s
    print(f"hexsweep bench (cli): {cli_s:.3f} s  ({N_BIG * STEPS_BIG / cli_s:.3e} instance-steps/s, {m['adapter']})")
    print(f"hexsweep.run (python): {py_best:.3f} s  ({N_BIG * STEPS_BIG / py_best:.3e} instance-steps/s)")
    print(f"overhead: {over:+.2f} % of the CLI's time (best of {repeats})")


def main():
    root = Path(__file__).resolve().parents[1]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=os.environ.get("HEXSWEEP_BIN", str(root / "target" / "release" / "hexsweep")))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--calls", type=int, default=50, help="calls per cell of the per-call table (at most)")
    ap.add_argument("--no-cli", action="store_true")
    a = ap.parse_args()
    probes = _native.probe_count()
    print(f"hexsweep {hexsweep.__version__}, {hexsweep.Simulator(backend='cpu').backend}, "
          f"load average {os.getloadavg()[0]:.2f} (a busy machine adds its scheduling latency to small calls)")
    per_call_table(a.calls)
    traces_table()
    optimiser_table()
    attrs_table()
    if not a.no_cli:
        cli_table(a.bin, a.repeats)
    assert _native.probe_count() == probes, "a cpu call probed the GPU adapters"


if __name__ == "__main__":
    main()
