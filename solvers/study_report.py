"""The tables and plots of a ``gsph-study`` (solvers/study.py):
study.csv, study.md, one bar chart per figure of the runs and the error
against the wall time (study_error_cost.png)."""
from __future__ import annotations

import csv
import math
import os
import textwrap
from typing import Any

from solvers.study_matrix import AXES, Run
from solvers.study_runner import COLUMNS, result

# (file, summary key, axis label, log scale)
PLOTS = (("study_error.png", "error", "error", True),
         ("study_energy_drift.png", "energy_drift", "|energy drift|", True),
         ("study_wall_seconds.png", "wall_seconds", "wall time [s]", False),
         ("study_ksp_iterations.png", "mass_ksp_iterations_mean",
          "mean mass-KSP iterations per solve", False))
COST_PLOT = "study_error_cost.png"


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
    lines += [f"\n{w}" for w in resolution_warnings(runs)]
    return "\n".join(lines)


def _series(runs: list[Run]) -> dict[tuple[str, ...], list[Run]]:
    """The runs by the values of the varied axes but the resolution, each
    list in order of resolution."""
    out: dict[tuple[str, ...], list[Run]] = {}
    for run in runs:
        key = tuple(v for a, v in run.varied.items() if a != "resolution")
        out.setdefault(key, []).append(run)
    for group in out.values():
        group.sort(key=lambda r: float(r.values["resolution"]))
    return out


def resolution_warnings(runs: list[Run]) -> list[str]:
    """One line per series whose fluid particle count (summary.json's
    n_fluid) does not grow with the resolution: a case that ignores
    -gsph_resolution would otherwise run the same size silently."""
    if not runs or "resolution" not in runs[0].varied:
        return []
    out = []
    for key, group in _series(runs).items():
        done = [r for r in group if r.row.get("status") == "ok"
                and isinstance(r.row.get("n_fluid"), int)]
        same = [(a, b) for a, b in zip(done, done[1:])
                if b.row["n_fluid"] <= a.row["n_fluid"]]
        if same:
            pairs = ", ".join(f"{a.values['resolution']} and {b.values['resolution']} "
                              f"({a.row['n_fluid']} and {b.row['n_fluid']})"
                              for a, b in same)
            out.append(f"warning: {' / '.join(key) or 'the runs'}: the fluid "
                       f"particle count does not grow with -gsph_resolution "
                       f"between {pairs}: the case does not honour it, these "
                       f"runs have the same size")
    return out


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
    _plot_cost(os.path.join(out_dir, COST_PLOT), runs)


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



def _plot_cost(path: str, runs: list[Run]) -> None:
    """The error against the wall time, both on log axes: one point per
    configuration, a colour per value of the first varied axis but the
    resolution and a marker per value of the others, the points of a series
    joined in order of resolution and labelled with it.  The configurations
    without an error (diverged, bad input, error 0) are left out and listed
    under the plot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogFormatter, LogFormatterSciNotation

    from gsph.output import _atomic_path

    def value(run, key):
        v = run.row.get(key)
        return v if isinstance(v, (int, float)) and not isinstance(v, bool) \
            and math.isfinite(v) and v > 0 else None

    ok = [r for r in runs if value(r, "error") and value(r, "wall_seconds")]
    left = [r for r in runs if r not in ok]
    series = _series(ok)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    firsts = list(dict.fromkeys(k[0] for k in series if k))
    rests = list(dict.fromkeys(k[1:] for k in series))
    markers = "osD^v<>ph*"
    notes = [line for r in left for line in textwrap.wrap(
        f"left out: {r.name}: {result(r.row)}", 160, subsequent_indent="    ")]
    height = 4.8 + 0.15 * len(notes)
    fig, ax = plt.subplots(figsize=(9.0, height), dpi=100)
    for key, group in series.items():
        xs = [r.row["wall_seconds"] for r in group]
        ys = [r.row["error"] for r in group]
        label = " / ".join(key) or f"mass {group[0].values['mass']}"
        ax.plot(xs, ys, "-", marker=markers[rests.index(key[1:]) % len(markers)],
                color=colours[(firsts.index(key[0]) if key else 0) % len(colours)],
                label=label, ms=7)
        if "resolution" in group[0].varied:
            for r, x, y in zip(group, xs, ys):
                ax.annotate(f"{r.values['resolution']} ({r.row['n_fluid']})", (x, y),
                            textcoords="offset points", xytext=(5, 4), fontsize=7)
    if ok:
        ax.set_xscale("log")
        ax.set_yscale("log")
        # values between the decades too; the seconds as plain numbers
        ax.xaxis.set_major_formatter(LogFormatter())
        ax.xaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False,
                                                  minor_thresholds=(2, 1)))
        ax.yaxis.set_minor_formatter(LogFormatterSciNotation(
            labelOnlyBase=False, minor_thresholds=(2, 1)))
        # outside the axes: with many series "best" still covers points
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  title=", ".join(a for a in runs[0].varied if a != "resolution")
                  or None)
    else:
        ax.text(0.5, 0.5, "no configuration gave an error", ha="center",
                transform=ax.transAxes)
    measure = next((r.row["error_measure"] for r in ok if r.row["error_measure"]), "")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel(f"error ({measure})" if measure else "error")
    ax.set_title("error against cost"
                 + (" (points: resolution (fluid particles))"
                    if runs and "resolution" in runs[0].varied else ""), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    if notes:
        fig.text(0.01, 0.01, "\n".join(notes), fontsize=7, color="tab:red",
                 va="bottom")
    fig.tight_layout(rect=(0, (0.15 * len(notes) + 0.05 * bool(notes)) / height, 1, 1))
    tmp = _atomic_path(path) + ".png"     # savefig picks the format by suffix
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)
