"""The wall-impact figures of a ``lobovsky`` run's ``sensors.csv``, and their plot.

``python -m solvers.wall_pressure OUT_DIR [OUT_DIR ...] [--figure PNG]``
prints, per run and sensor, in units of rho g H against t* = t sqrt(g/H):

- ``mean``: the mean over the quasi-steady run-up, t* 3.5-5.5;
- ``impulse``: the pressure impulse of the first impact, the integral of p
  dt* over t* 2.3-3.5;
- ``peak``: the highest reading after a moving average over dt* = 0.02 (a
  transducer's bandwidth), and ``peak_raw``;
- ``low``: the lowest reading after the front arrived (t* >= 2.3);

and with ``--figure`` draws the runs' sensor curves, one panel per sensor.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np

G = 9.81
RUN_UP = (3.5, 5.5)
IMPACT = (2.3, 3.5)
SMOOTH = 0.02


def read(out_dir: str):
    """(t*, p / rho g H (rows, sensors), H) of a run's output directory."""
    with open(os.path.join(out_dir, "summary.json")) as f:
        s = json.load(f)
    H, rho0 = s["height"], s.get("rho0", 1000.0)
    a = np.loadtxt(os.path.join(out_dir, "sensors.csv"), delimiter=",", skiprows=1, ndmin=2)
    return a[:, 0] * np.sqrt(G / H), a[:, 1:] / (rho0 * G * H), H


def moving_average(t, p, width: float):
    """The mean of ``p`` over the samples within ``width/2`` of each time."""
    c = np.concatenate([np.zeros((1, p.shape[1])), np.cumsum(p, axis=0)])
    lo = np.searchsorted(t, t - 0.5 * width, side="left")
    hi = np.searchsorted(t, t + 0.5 * width, side="right")
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def figures(t, p) -> dict:
    """The figures of the module doc, one list entry per sensor."""
    run_up = (t >= RUN_UP[0]) & (t <= RUN_UP[1])
    impact = (t >= IMPACT[0]) & (t <= IMPACT[1])
    after = t >= IMPACT[0]
    smooth = moving_average(t, p, SMOOTH)
    return {"mean": p[run_up].mean(0).tolist(),
            "impulse": np.trapz(p[impact], t[impact], axis=0).tolist(),
            "peak": smooth[after].max(0).tolist(), "peak_raw": p[after].max(0).tolist(),
            "low": p[after].min(0).tolist()}


def plot(dirs, path: str) -> None:
    """The runs' sensor curves (moving averages), a panel per sensor."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = [(d, *read(d)[:2]) for d in dirs]
    n = data[0][2].shape[1]
    fig, axs = plt.subplots(n, 1, figsize=(9, 2.2 * n), sharex=True, squeeze=False)
    for d, t, p in data:
        smooth = moving_average(t, p, SMOOTH)
        for k in range(n):
            axs[k, 0].plot(t, smooth[:, k], lw=0.7, label=os.path.basename(d.rstrip("/")))
    for k in range(n):
        axs[k, 0].set_ylabel(f"p_{k} / rho g H")
        axs[k, 0].axhline(0.0, color="k", lw=0.4)
        axs[k, 0].set_xlim(2.0, 6.0)
    axs[0, 0].legend(fontsize=7)
    axs[-1, 0].set_xlabel(f"t sqrt(g/H), moving average over {SMOOTH}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="output directories of lobovsky runs")
    ap.add_argument("--figure", help="write the sensor curves to this PNG")
    args = ap.parse_args(argv)
    for d in args.runs:
        t, p, _ = read(d)
        print(d)
        for name, vals in figures(t, p).items():
            print(f"  {name:9s}" + "".join(f"{v:9.3f}" for v in vals))
    if args.figure:
        plot(args.runs, args.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
