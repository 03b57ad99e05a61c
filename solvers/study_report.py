"""The tables and plots of a ``gsph-study`` (solvers/study.py):
study.csv, study.md and one bar chart per figure of the runs."""
from __future__ import annotations

import csv
import math
import os
from typing import Any

from solvers.study_matrix import AXES, Run
from solvers.study_runner import COLUMNS, result

# (file, summary key, axis label, log scale)
PLOTS = (("study_error.png", "error", "error", True),
         ("study_energy_drift.png", "energy_drift", "|energy drift|", True),
         ("study_wall_seconds.png", "wall_seconds", "wall time [s]", False),
         ("study_ksp_iterations.png", "mass_ksp_iterations_mean",
          "mean mass-KSP iterations per solve", False))


def _fmt(value: Any, spec: str) -> str:
    return format(value, spec) if isinstance(value, (int, float)) and \
        not isinstance(value, bool) else str(value)


def markdown(runs: list[Run]) -> str:
    head = ["configuration", "result", "error", "energy drift", "momentum drift",
            "mass drift", "steps", "wall s", "particle-steps/s", "mass KSP its",
            "RSS MB", "n_fluid"]
    lines = []
    measures = sorted({r.row["error_measure"] for r in runs if r.row["error_measure"]})
    if runs:
        fixed = [a for a in AXES if a not in runs[0].varied]
        lines.append("Study of " + ", ".join(runs[0].varied) + "; "
                     + (", ".join(f"{a} {runs[0].values[a]}" for a in fixed)
                        + " fixed" if fixed else "nothing fixed")
                     + (f"; error: {'; '.join(measures)}" if measures else "")
                     + ".\n")
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for run in runs:
        r = run.row
        cells = [run.name, result(r), _fmt(r["error"], ".3e"),
                 _fmt(r["energy_drift"], ".2e"), _fmt(r["momentum_drift"], ".2e"),
                 _fmt(r["mass_drift"], ".2e"), _fmt(r["steps"], "d"),
                 _fmt(r["wall_seconds"], ".2f"),
                 _fmt(r["particle_steps_per_second"], ".3g"),
                 _fmt(r["mass_ksp_iterations_mean"], ".1f"),
                 _fmt(r["max_rss_mb"], ".0f"), _fmt(r["n_fluid"], "d")]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def write_results(runs: list[Run], out_dir: str) -> None:
    """study.csv, study.md and the plots, each written to a temporary name
    and renamed."""
    from gsph.output import _atomic_path

    path = os.path.join(out_dir, "study.csv")
    with open(_atomic_path(path), "w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS)
        w.writeheader()
        for run in runs:
            w.writerow({k: repr(v) if isinstance(v, float) else v
                        for k, v in run.row.items()})
    os.replace(_atomic_path(path), path)
    path = os.path.join(out_dir, "study.md")
    with open(_atomic_path(path), "w") as f:
        f.write(markdown(runs) + "\n")
    os.replace(_atomic_path(path), path)
    for name, key, label, log in PLOTS:
        _plot(os.path.join(out_dir, name), runs, key, label, log)


def _plot(path: str, runs: list[Run], key: str, label: str, log: bool) -> None:
    """Bars of one figure per configuration (|value| on a log axis); the
    configurations without it (unstable, bad input) marked by a red cross
    at the bottom."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gsph.output import _atomic_path

    fig, ax = plt.subplots(figsize=(max(5.0, 0.8 * len(runs) + 2.0), 4.0), dpi=100)
    xs = range(len(runs))
    ok = [i for i, r in enumerate(runs) if isinstance(r.row[key], (int, float))
          and math.isfinite(r.row[key]) and (not log or r.row[key] != 0)]
    ax.bar(ok, [abs(runs[i].row[key]) if log else runs[i].row[key] for i in ok],
           color="tab:blue")
    if log and ok:
        ax.set_yscale("log")
    elif not ok:
        ax.set_yticks([])
    for i, r in enumerate(runs):
        if i not in ok:
            ax.plot(i, 0.03, "x", color="tab:red", ms=10, mew=2,
                    transform=ax.get_xaxis_transform())
            what = "no value" if r.row["status"] == "ok" else r.row["status"]
            ax.text(i, 0.08, what + (f"\nstep {r.row['stop_step']}"
                                     if r.row["stop_step"] != "" else ""),
                    color="tab:red", ha="center", va="bottom", fontsize=8,
                    transform=ax.get_xaxis_transform())
    ax.set_xticks(list(xs))
    ax.set_xticklabels([r.label for r in runs], rotation=30 if len(runs) > 4 else 0,
                       ha="right" if len(runs) > 4 else "center")
    ax.set_xlim(-0.6, len(runs) - 0.4)
    ax.set_ylabel(label)
    ax.set_title(f"{label} per configuration")
    fig.tight_layout()
    tmp = _atomic_path(path) + ".png"     # savefig picks the format by suffix
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)

