"""E_av over a 64 x 64 grid of Kf_low x Kf_high, as a heat map.

    python examples/python/landscape.py [OUT.png] [--n 64] [--backend cpu]

Runs 4096 robots through hexsweep.run (dt = 1e-4, a short window of half a
cycle of warm-up and half a cycle of evaluation), draws E_av (J/m) with
matplotlib's Agg backend and marks the cells whose robot fell (x) or
diverged (+). About 2 s on 2 cores (cpu backend).
"""

import argparse
import time

import matplotlib
import matplotlib.colors

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hexsweep  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default="landscape.png")
    ap.add_argument("--n", type=int, default=64, help="grid points per axis")
    ap.add_argument("--backend", default="auto")
    a = ap.parse_args()

    kf_low = np.linspace(0.0, 1.0, a.n)
    kf_high = np.linspace(0.0, 1.0, a.n)
    lo, hi = np.meshgrid(kf_low, kf_high, indexing="ij")
    t0 = time.perf_counter()
    df = hexsweep.run(
        {"control.kf_low": lo.ravel(), "control.kf_high": hi.ravel()},
        {"sim.dt": 1e-4, "sim.warmup_cycles": 0.5, "sim.eval_cycles": 0.5},
        backend=a.backend,
    )
    wall = time.perf_counter() - t0

    e = df["E_av"].to_numpy().reshape(a.n, a.n)
    status = df["status"].astype(str).to_numpy().reshape(a.n, a.n)
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    im = ax.imshow(
        e.T, origin="lower", extent=(0, 1, 0, 1), aspect="auto", cmap="viridis",
        norm=matplotlib.colors.LogNorm(),
    )
    fig.colorbar(im, ax=ax, label="E_av (J/m)")
    for name, marker in (("fallen", "x"), ("diverged", "+")):
        i, j = np.nonzero(status == name)
        if len(i):
            ax.scatter(kf_low[i], kf_high[j], marker=marker, c="red", s=12, label=f"{name} ({len(i)})")
    if (status != "ok").any():
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("Kf_low (control.kf_low)")
    ax.set_ylabel("Kf_high (control.kf_high)")
    ax.set_title(f"E_av, {a.n}x{a.n} robots, dt = 1e-4 s ({df.attrs['engine']})", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    counts = df["status"].value_counts().to_dict()
    print(f"{a.out}: {len(df)} robots in {wall:.2f} s on {df.attrs['engine']}; {counts}")


if __name__ == "__main__":
    main()
