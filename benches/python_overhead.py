"""The Python call's overhead over the CLI's throughput benchmark.

    python benches/python_overhead.py [--bin target/release/hexsweep] [--repeats 3]

Times hexsweep.run on N = 4096 copies of the paper's robot for exactly 2000
steps (dt = 1e-5, no warm-up; the problem of `hexsweep bench`) against
`hexsweep bench --instances 4096 --steps 2000 --backend cpu --json` in the
same run, best of --repeats each, and prints the overhead in percent of the
CLI's time. Both run the library's cpu backend on the same cores; the CLI's
figure excludes its start-up, hexsweep.run's includes turning the points
into a batch and the results into a DataFrame.
"""

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np

import hexsweep

N, STEPS, DT = 4096, 2000, 1e-5


def main():
    root = Path(__file__).resolve().parents[1]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=os.environ.get("HEXSWEEP_BIN", str(root / "target" / "release" / "hexsweep")))
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()

    cycle = hexsweep.Config()["gait.step_length"] / hexsweep.Config()["gait.velocity"]
    # exactly STEPS steps, as catalogue::paper_batch: eval_cycles = STEPS·dt/T
    cfg = {"sim.dt": DT, "sim.warmup_cycles": 0, "sim.eval_cycles": STEPS * DT / cycle}
    pts = {"control.kp": np.full(N, hexsweep.Config()["control.kp"])}
    # the same untimed warm-up as `hexsweep bench`
    hexsweep.run({"control.kp": pts["control.kp"][:N]}, {**cfg, "sim.eval_cycles": 16 * DT / cycle},
                 backend="cpu", progress=False)
    # alternate the two, best of --repeats each, so that both see the same
    # load of the machine
    py_best = cli_s = np.inf
    for _ in range(a.repeats):
        t = time.perf_counter()
        df = hexsweep.run(pts, cfg, backend="cpu", progress=False)
        py_best = min(py_best, time.perf_counter() - t)
        assert len(df) == N and df.attrs["instance_steps"] == N * STEPS, df.attrs
        cli = subprocess.run(
            [a.bin, "bench", "--instances", str(N), "--steps", str(STEPS), "--backend", "cpu",
             "--dt", str(DT), "--json"],
            capture_output=True, text=True, check=True,
        )
        m = json.loads(cli.stdout.strip().splitlines()[-1])
        cli_s = min(cli_s, m["wall_s"])
    over = 100.0 * (py_best - cli_s) / cli_s
    print(f"hexsweep bench (cli): {cli_s:.3f} s  ({N * STEPS / cli_s:.3e} instance-steps/s, {m['adapter']})")
    print(f"hexsweep.run (python): {py_best:.3f} s  ({N * STEPS / py_best:.3e} instance-steps/s)")
    print(f"overhead: {over:+.2f} % of the CLI's time (N = {N}, {STEPS} steps, best of {a.repeats})")


if __name__ == "__main__":
    main()
