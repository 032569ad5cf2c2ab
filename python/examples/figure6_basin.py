#!/usr/bin/env python3
"""Figure 6 of the paper (the robot balanced by NFOC from a large initial pitch) and a region of
attraction over (pitch, pitch rate), drawn with matplotlib from nfoc's Python module.

    PYTHONPATH=build/python python3 python/examples/figure6_basin.py --out fig/
    ... --quick       a coarse 15 x 15 basin over 3 s runs (CI, a few seconds)
    ... --pitch 60    Figure 6's run from another pitch (the paper's caption: 87.2 deg)
Figure 6 runs at dt = 0.1 ms (as `nfoc reproduce`), the basin at 1 ms.

Writes figure6.png and basin.png into --out.
"""
import argparse
import os
import time

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import nfoc  # noqa: E402


def figure6(pitch_deg, path):
    # dt = 0.1 ms as `nfoc reproduce` draws it: from 87.2 deg a 1 ms step falls over.
    r = nfoc.twr.run(nfoc.twr.Scenario("nfoc"), pitch_deg, dt=1e-4)
    deg = np.degrees
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    panels = [(r.x[0], "x1 = theta [deg]", deg), (r.x[1], "x2 = theta_dot [deg/s]", deg),
              (r.x[2], "x3 = psi [deg]", deg), (r.x[3], "x4 = psi_dot [deg/s]", deg),
              (r.x[4], "x5 = integral of theta [deg s]", deg)]
    for ax, (y, label, f) in zip(axes.flat, panels):
        ax.plot(r.t, f(y))
        ax.set_ylabel(label)
        ax.grid(True)
    ax = axes.flat[5]
    ax.plot(r.t, r.v[0], label="v1")
    ax.plot(r.t, r.v[1], "--", label="v2")
    ax.set_ylabel("u [V]")
    ax.legend()
    ax.grid(True)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"NFOC from x3 = {pitch_deg:g} deg: {r.verdict}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return r


def basin(quick, path):
    n, duration = (15, 3.0) if quick else (61, 5.0)
    b = nfoc.twr.basin(nfoc.twr.Scenario("nfoc"), pitch=(-90.0, 90.0, n),
                       pitch_rate=(-600.0, 600.0, n), duration=duration)
    fig, ax = plt.subplots(figsize=(7, 5))
    settle = np.ma.masked_invalid(b["settle_time_s"])
    mesh = ax.pcolormesh(b["pitch_deg"], b["pitch_rate_deg_s"], settle, shading="nearest")
    ax.pcolormesh(b["pitch_deg"], b["pitch_rate_deg_s"],
                  np.ma.masked_where(b["stable_map"], np.ones(settle.shape)), shading="nearest",
                  cmap="Greys", vmin=0, vmax=2)
    fig.colorbar(mesh, ax=ax, label="settle time [s]")
    if b["paper_range_deg"] is not None:
        for s in (-1, 1):
            ax.axvline(s * b["paper_range_deg"], ls="--", color="k")
    ax.set_xlabel("initial pitch [deg]")
    ax.set_ylabel("initial pitch rate [deg/s]")
    ax.set_title(f"NFOC region of attraction: {b['stable']} of {b['cells']} stabilised "
                 "(grey: not)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return b


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="fig")
    ap.add_argument("--pitch", type=float, default=87.2, help="Figure 6's initial pitch [deg]")
    ap.add_argument("--quick", action="store_true", help="a coarse, short basin map")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    t0 = time.perf_counter()
    r = figure6(a.pitch, os.path.join(a.out, "figure6.png"))
    t1 = time.perf_counter()
    b = basin(a.quick, os.path.join(a.out, "basin.png"))
    t2 = time.perf_counter()
    print(f"figure6: {r.verdict} ({t1 - t0:.2f} s); basin: {b['stable']} of {b['cells']} "
          f"stable ({t2 - t1:.2f} s); written to {a.out}/")
    return 0 if r.stable else 1


if __name__ == "__main__":
    raise SystemExit(main())
