"""A million-row sweep's results as results.csv and as results.parquet:
the files' sizes, what writing the Parquet file costs, and the read times.

    python benches/parquet_million.py BIN [--rows 1000000] [--repeats 3] [--dir DIR]

Runs ``BIN sweep`` of configs/serve-million.toml (a random sweep of Kp x Kd;
``--rows`` samples, 0.1 + 0.1 cycles a row so that the simulating does not
drown the files' costs) as the one shard ``--shard 0/1`` of DIR, on the cpu
backend without the step check. Then, --repeats times, alternating, ``BIN
merge DIR --output-format csv`` and ``... parquet``: the same merge (the
shard's rows read, checked and written, the plots drawn from the merged
file) but for the conversion to Parquet (and the plots reading it back),
so the difference of the two is what writing results.parquet costs. Each
format's folder is kept (its manifest.json and results file) for the reads,
--repeats times each, alternating: ``pandas.read_csv(results.csv)``,
``pandas.read_parquet(results.parquet)`` (pyarrow), and ``hexsweep.load``
of each folder (the typed DataFrame, verified), the Parquet one with
pyarrow and without it (the library's reader). Prints every time and the
medians; checks that the loads are equal cell for cell.
"""

import argparse
import builtins
import os
import shutil
import statistics
import subprocess
import time

import pandas as pd

import hexsweep


def config(where, rows):
    """configs/serve-million.toml with ``rows`` samples, 0.1 + 0.1 cycles."""
    with open("configs/serve-million.toml") as f:
        text = f.read()
    text = text.replace("samples = 1000000", f"samples = {rows}")
    text = text.replace("warmup_cycles = 0.5", "warmup_cycles = 0.1").replace("eval_cycles = 0.5", "eval_cycles = 0.1")
    path = os.path.join(where, "million.toml")
    with open(path, "w") as f:
        f.write(text)
    return path


def sweep(bin_, cfg, base):
    cmd = [bin_, "sweep", cfg, "--out", base, "--shard", "0/1", "--backend", "cpu", "--no-step-check",
           "-q", "--force", "--output-format", "csv"]
    subprocess.run(cmd, check=True)


def merge(bin_, base, fmt, keep):
    """Seconds of ``merge --output-format fmt``; the folder's record and
    results file copied to ``keep``."""
    t = time.perf_counter()
    subprocess.run([bin_, "merge", base, "--output-format", fmt], check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    os.makedirs(keep, exist_ok=True)
    for f in ("manifest.json", f"results.{fmt}"):
        shutil.copyfile(os.path.join(base, f), os.path.join(keep, f))
    return wall


def timed(f):
    t = time.perf_counter()
    r = f()
    return time.perf_counter() - t, r


class NoPyarrow:
    """pyarrow hidden from imports while in use."""

    def __enter__(self):
        self.real = builtins.__import__

        def refuse(name, *a, **kw):
            if name == "pyarrow" or name.startswith("pyarrow."):
                raise ImportError(name)
            return self.real(name, *a, **kw)

        builtins.__import__ = refuse

    def __exit__(self, *exc):
        builtins.__import__ = self.real


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bin")
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dir", default="out/parquet-bench")
    a = ap.parse_args()
    os.makedirs(a.dir, exist_ok=True)
    cfg = config(a.dir, a.rows)
    base = os.path.join(a.dir, "sharded")
    sweep(a.bin, cfg, base)
    dirs = {f: os.path.join(a.dir, f) for f in ("csv", "parquet")}
    merges = {f: [] for f in dirs}
    for _ in range(a.repeats):
        for f, d in dirs.items():
            merges[f].append(merge(a.bin, base, f, d))
    for f, v in merges.items():
        size = os.path.getsize(os.path.join(dirs[f], f"results.{f}"))
        print(f"merge to {f}: {', '.join(f'{x:.2f}' for x in v)} s (median {statistics.median(v):.2f}), "
              f"results file {size / 1e6:.1f} MB")
    extra = statistics.median(merges["parquet"]) - statistics.median(merges["csv"])
    print(f"writing results.parquet (and the plots reading it back): {extra:.2f} s")
    csv_file = os.path.join(dirs["csv"], "results.csv")
    pq_file = os.path.join(dirs["parquet"], "results.parquet")
    reads = {
        "pandas.read_csv(results.csv)": lambda: pd.read_csv(csv_file),
        "pandas.read_parquet(results.parquet)": lambda: pd.read_parquet(pq_file),
        "hexsweep.load(csv folder)": lambda: hexsweep.load(dirs["csv"]),
        "hexsweep.load(parquet folder)": lambda: hexsweep.load(dirs["parquet"]),
    }
    times = {k: [] for k in [*reads, "hexsweep.load(parquet folder), no pyarrow"]}
    frames = {}
    for _ in range(a.repeats):
        for k, f in reads.items():
            t, frames[k] = timed(f)
            times[k].append(t)
        with NoPyarrow():
            t, frames["np"] = timed(lambda: hexsweep.load(dirs["parquet"]))
        times["hexsweep.load(parquet folder), no pyarrow"].append(t)
    for k, v in times.items():
        print(f"{k}: {', '.join(f'{x:.2f}' for x in v)} s (median {statistics.median(v):.2f})")
    pd.testing.assert_frame_equal(frames["hexsweep.load(csv folder)"], frames["hexsweep.load(parquet folder)"],
                                  check_exact=True)
    pd.testing.assert_frame_equal(frames["hexsweep.load(csv folder)"], frames["np"], check_exact=True)
    print("the loads are equal cell for cell")


if __name__ == "__main__":
    main()
