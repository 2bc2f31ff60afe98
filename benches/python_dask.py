"""hexsweep.dask.run on a LocalCluster against hexsweep.run in one process.

    python benches/python_dask.py [--points 20000] [--repeats 3] [--workers 2]

The same 20 000 random points (control.kf_low, control.kf_high, control.kp;
3000 steps each at dt = 1e-4, the step check on: about 6e7 instance-steps)
run alternately (a) by ``hexsweep.run(backend="cpu")`` in this process (all
cores) and (b) by ``hexsweep.dask.run`` on ``LocalCluster(n_workers=W,
threads_per_worker=1)`` (worker processes), --repeats times each; prints
every wall time, the cluster's start, the tasks and their times, and checks
that both results are the same bit for bit. Then the fixed cost of a call:
64 points of 200 steps (one task), best of 5 calls each way.
"""

import argparse
import statistics
import time
import warnings

import numpy as np
import pandas as pd

import hexsweep
import hexsweep.dask

CONFIG = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 0.3}


def points(n, seed=11):
    """n random points of three gains (the same for the same seed)."""
    rng = np.random.default_rng(seed)
    return {
        "control.kf_low": rng.uniform(0.05, 0.95, n),
        "control.kf_high": rng.uniform(0.3, 1.0, n),
        "control.kp": rng.uniform(800.0, 4000.0, n),
    }


def timed(f):
    """(seconds, result) of f()."""
    t = time.perf_counter()
    r = f()
    return time.perf_counter() - t, r


def main():
    """The measurement (see the module's docstring)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    pts = points(a.points)
    # the same warnings on both sides (the step check at this coarse step): not timed apart
    warnings.simplefilter("ignore", hexsweep.HexsweepWarning)
    t_start, cluster = timed(lambda: LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                                                  dashboard_address=None))
    client = Client(cluster)
    print(f"LocalCluster(n_workers={a.workers}, threads_per_worker=1) started in {t_start:.2f} s")
    one_s, many_s = [], []
    with client, cluster:
        for r in range(a.repeats):
            t1, one = timed(lambda: hexsweep.run(pts, CONFIG, backend="cpu", progress=False))
            t2, many = timed(lambda: hexsweep.dask.run(pts, CONFIG, client=client, progress=False))
            one_s.append(t1)
            many_s.append(t2)
            m = many.attrs
            print(f"repeat {r}: hexsweep.run {t1:.3f} s ({one.attrs['engine']}); hexsweep.dask.run {t2:.3f} s "
                  f"({m['tasks']} tasks on {m['workers']} workers, each {min(m['task_wall_s']):.3f}–"
                  f"{max(m['task_wall_s']):.3f} s, the check task {m['check_wall_s']:.3f} s)")
            pd.testing.assert_frame_equal(one, many, check_exact=True)
        small = points(64)
        cfg = dict(CONFIG, **{"sim.eval_cycles": 0.02})
        best = [min(timed(lambda: f(small, cfg))[0] for _ in range(5)) for f in (
            lambda p, c: hexsweep.run(p, c, backend="cpu", progress=False),
            lambda p, c: hexsweep.dask.run(p, c, client=client, progress=False))]
    steps = one.attrs["instance_steps"]
    print(f"{a.points} points, {steps:.3g} instance-steps (+ the step check's 32 rows at dt/2 and dt/4)")
    for name, ts in (("hexsweep.run (one process, all cores)", one_s), ("hexsweep.dask.run", many_s)):
        print(f"{name}: min {min(ts):.3f} s, median {statistics.median(ts):.3f} s, all {[round(t, 3) for t in ts]}")
    print(f"a small call (64 points x 200 steps): hexsweep.run {1e3 * best[0]:.1f} ms, "
          f"hexsweep.dask.run {1e3 * best[1]:.1f} ms (best of 5)")
    print(f"results bit-identical: yes (step check converged: {one.attrs['step_check_converged']} and "
          f"{many.attrs['step_check_converged']})")


if __name__ == "__main__":
    main()
