"""The cavity's centre lines against Ghia et al. (1982), from a run's output:

    .venv/bin/gsph -gsph_case cavity -gsph_output_dir out/cavity
    .venv/bin/python cases/figures/cavity_centerlines.py out/cavity

u(y) on x = 0.5 and v(x) on y = 0.5 (``centerline_u.csv``,
``centerline_v.csv``), written to ``cases/figures/cavity.png``.
"""
from __future__ import annotations

import json
import os
import sys

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(out_dir: str) -> str:
    u = np.genfromtxt(os.path.join(out_dir, "centerline_u.csv"), delimiter=",", names=True)
    v = np.genfromtxt(os.path.join(out_dir, "centerline_v.csv"), delimiter=",", names=True)
    with open(os.path.join(out_dir, "summary.json")) as f:
        s = json.load(f)
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3.8), dpi=72)
    a.plot(u["u_ghia"], u["y"], "ko", mfc="none", label="Ghia et al. (1982)")
    a.plot(u["u_gsph"], u["y"], "r+", ms=9, label="gsph")
    a.set_xlabel("u / U on x = 0.5")
    a.set_ylabel("y / L")
    b.plot(v["x"], v["v_ghia"], "ko", mfc="none", label="Ghia et al. (1982)")
    b.plot(v["x"], v["v_gsph"], "r+", ms=9, label="gsph")
    b.set_xlabel("x / L")
    b.set_ylabel("v / U on y = 0.5")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"lid-driven cavity, Re = {s['Re']:g}, {s['n_fluid']} particles, steady at "
                 f"t = {s['final_time']:g}: max |u - u_Ghia| = {s['u_max_deviation']:.3f} U, "
                 f"max |v - v_Ghia| = {s['v_max_deviation']:.3f} U", fontsize=9)
    fig.tight_layout()
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "cavity.png")
    fig.savefig(path)
    return path


if __name__ == "__main__":
    print(main(sys.argv[1]))
