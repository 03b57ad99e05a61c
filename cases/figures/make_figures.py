"""The frame panels of the README and docs/cases.md from a run's output directory.

    .venv/bin/gsph -gsph_case two_fluid_dam_break -gsph_shape shepard -gsph_scheme leapfrog \\
        -gsph_output_dir out/two_fluid
    .venv/bin/python cases/figures/make_figures.py two_fluid_dam_break out/two_fluid

(likewise ``gate out/gate``, ``drop_impact out/drop_impact`` and
``mould_filling out/mould_filling``, with the commands of docs/cases.md).  Six
frames after t = 0 in a 2 x 3 panel (the mould's four in 2 x 2), written to
``cases/figures/<case>.png``.
"""
from __future__ import annotations

import glob
import json
import os
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# case -> (frame numbers, x range, y range, figure size, title)
LAYOUT = {
    "two_fluid_dam_break": ((1, 2, 3, 4, 5, 6), (-0.02, 1.02), (-0.02, 0.82), (9, 4.6),
                            "rho 1000 (blue) / 2000 (red), mu 0.5; Shepard, leapfrog"),
    "gate": ((1, 2, 4, 6, 8, 10), (-0.01, 0.31), (-0.01, 0.13), (9, 3.4),
             "0.06 x 0.08 m of water, gate rising at 0.7 m/s (colour: speed 0-1.5 m/s); "
             "Shepard, leapfrog"),
    "drop_impact": ((1, 2, 3, 4, 5, 6), (-0.002, 0.102), (-0.002, 0.1), (9, 5.2),
                    "drop (red) at 2 m/s into a pool (blue), mu 0.5, c0 80 m/s; "
                    "Shepard, leapfrog"),
    "mould_filling": ((1, 2, 3, 4), (-0.085, 0.085), (-0.085, 0.085), (7, 7.4),
                      "jet at 18 m/s, mu 0.01, c0 1000 m/s\n(colour: speed "
                      "0-25 m/s); Shepard, leapfrog"),
}


def main(case: str, out_dir: str) -> str:
    frames, xr, yr, size, title = LAYOUT[case]
    files = sorted(glob.glob(os.path.join(out_dir, "particles_*.h5")))
    with open(os.path.join(out_dir, "summary.json")) as f:
        summary = json.load(f)
    fig, axs = plt.subplots(2, (len(frames) + 1) // 2, figsize=size, dpi=72)
    for ax, k in zip(axs.ravel(), frames):
        with h5py.File(files[k], "r") as d:
            kind, x = d["kind"][...], d["position"][...]
            fl = kind == 0
            if case in ("gate", "mould_filling"):
                vmax = 1.5 if case == "gate" else 25.0
                speed = np.sqrt((d["velocity"][...][fl] ** 2).sum(1))
                ax.scatter(x[fl, 0], x[fl, 1], s=0.8, c=speed, cmap="viridis", vmin=0,
                           vmax=vmax, linewidths=0)
            else:
                if case == "drop_impact":   # the drop's particles come last
                    red = d["id"][...] >= summary["n_fluid"] - summary["n_drop"]
                else:
                    red = d["fluid"][...].ravel() == 1
                for sel, colour in ((fl & ~red, "tab:blue"), (fl & red, "tab:red")):
                    ax.scatter(x[sel, 0], x[sel, 1], s=0.5, c=colour, linewidths=0)
            ax.scatter(x[kind == 1, 0], x[kind == 1, 1], s=0.2, c="k", linewidths=0)
            title_t = f"t = {d.attrs['time']:.4g} s"
            if case == "mould_filling":     # the paper's times: after the jet hits the core
                title_t += f" ({1e3 * (d.attrs['time'] - summary['t_hit']):.2f} ms after impact)"
            ax.set_title(title_t, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(*xr)
        ax.set_ylim(*yr)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{case}: {title}", fontsize=9)
    fig.tight_layout()
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), f"{case}.png")
    fig.savefig(path)
    return path


if __name__ == "__main__":
    print(main(sys.argv[1], sys.argv[2]))
