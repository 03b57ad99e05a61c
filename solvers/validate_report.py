"""The report of ``gsph-validate`` (solvers/validate.py): validation.md,
validation.csv and the plots -- front against the data, probe pressures
against time, the cavity's centre lines against Ghia, and the errors against
the resolution with their observed orders."""
from __future__ import annotations

import csv
import glob
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solvers.study_matrix import Run
from solvers.validate_set import Entry, front_curve, koshizuka_oka, read_csv
from solvers.validate_tables import (CONVERGENCE_TEXT, RUNS_TEXT, cell, convergence_rows,
                                     convergence_runs, convergence_table, fmt, run_rows,
                                     runs_table)

FRONT, PROBES, CENTERLINES, CONVERGENCE = ("validation_front.png", "validation_probes.png",
                                           "validation_centerlines.png",
                                           "validation_convergence.png")


@dataclass
class Outcome:
    """A run of the set and what was read from it."""
    run: Run
    resolution: float
    values: dict[str, float] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    problem: str = ""           # why there are no values (the run's result, or a read error)
    probes: list = field(default_factory=list)      # the run's probe points (x, y)

    @property
    def ok(self) -> bool:
        return not self.problem


@dataclass
class CaseResult:
    entry: Entry
    main: Outcome
    convergence: list[Outcome] = field(default_factory=list)


def markdown(level: str, results: list[CaseResult], skipped: list[str], command: str,
             seconds: float, date: str, figures: list[str]) -> str:
    runs = run_rows(results)
    reused = sum(1 for r in runs if r["result"].endswith("(an earlier run's)"))
    out = [f"# Validation report, level {level}", "",
           f"`{command}` on {date}: {len(runs)} gsph runs"
           + (f" ({reused} of them finished before, reused)" if reused else "")
           + f", {seconds:.0f} s of wall time. "
           + ("Each case's figures, in their units (errors are ≥ 0)."
              if level == "cases" else "Errors against each reference (≥ 0); a peer's "
              "error where the docs state one for the same set-up."), "",
           "| case | measure | reference | gsph | peer |", "|---|---|---|---|---|"]
    for res in results:
        for m in res.entry.measures:
            gsph = (fmt(res.main.values.get(m.key, math.nan), m) if res.main.ok
                    else res.main.problem)
            peer = m.peer if m.peer and level == m.peer_level else "—"
            out.append(f"| `{res.entry.case}` | {m.what} | {m.reference} | "
                       f"{cell(gsph)} | {peer} |")
    out += [""] + [f"{line}." for line in skipped] + ([""] if skipped else [])
    out += [RUNS_TEXT, ""] + runs_table(runs)
    conv = convergence_rows(results)
    if conv:
        out += ["", "## Convergence", "", CONVERGENCE_TEXT, ""] + convergence_table(conv)
    if figures:
        out += ["", "## Figures", ""] + [f"![{f[:-4]}]({f})\n" for f in figures]
    return "\n".join(out).rstrip() + "\n"


def write_csv(path: str, level: str, results: list[CaseResult]) -> None:
    from gsph.output import _atomic_path
    with open(_atomic_path(path), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case", "run", "resolution", "dx", "n_fluid", "measure", "error",
                    "unit", "reference", "status", "level"])
        for res in results:
            for o in [res.main, *res.convergence]:
                run = "case" if o is res.main else "convergence"
                for m in res.entry.measures:
                    w.writerow([res.entry.case, run, o.resolution, o.summary.get("dx", ""),
                                o.summary.get("n_fluid", ""), m.key,
                                repr(o.values[m.key]) if m.key in o.values else "",
                                m.unit, m.reference, "ok" if o.ok else o.problem, level])
    os.replace(_atomic_path(path), path)


# ------------------------------------------------------------------ plots
def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: str) -> None:
    from gsph.output import _atomic_path
    tmp = _atomic_path(path) + ".png"       # savefig picks the format by suffix
    fig.tight_layout()
    fig.savefig(tmp)
    _pyplot().close(fig)
    os.replace(tmp, path)


def _label(o: Outcome) -> str:
    return f"gsph, {o.summary.get('n_fluid', '?')} particles, dx = {o.summary['dx']:.3g} m"


def plot_front(path: str, results: list[CaseResult]) -> bool:
    res = [r for r in results if r.entry.figure == "front"]
    curves = [o for r in res for o in [r.main, *r.convergence] if o.ok]
    if not curves:
        return False
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.2), dpi=100)
    ref = koshizuka_oka()
    seen = set()     # one curve per lattice: the longest run of it
    for o in sorted(curves, key=lambda o: (-o.summary["dx"], -o.summary["final_time"])):
        if o.summary["dx"] in seen:
            continue
        seen.add(o.summary["dx"])
        T, Z = front_curve(o.run.directory, o.summary)
        ax.plot(T, Z, lw=1.4, label=_label(o))
    ax.plot(ref[:, 0], ref[:, 1], "ko", ms=5, label="Koshizuka & Oka (1996)")
    ax.set_xlabel("T = t sqrt(2g/a)")
    ax.set_ylabel("Z = x_front / a")
    ax.set_title("dam break: surge front")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)
    return True


def plot_probes(path: str, results: list[CaseResult]) -> bool:
    """One panel per case with probes: p(t) at each probe, the exact
    pressure dashed where the entry has one."""
    panels = [r for r in results if r.entry.probes is not None and r.main.ok
              and os.path.exists(os.path.join(r.main.run.directory, "probes.csv"))]
    if not panels:
        return False
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(6.5, 3.2 * len(panels)), dpi=100,
                             squeeze=False)
    for ax, res in zip(axes[:, 0], panels):
        d = read_csv(os.path.join(res.main.run.directory, "probes.csv"))
        pts = res.main.probes
        exact = (res.entry.probe_exact(res.main.run.directory, res.main.summary, pts)
                 if res.entry.probe_exact
                 else [None] * len(pts))
        wet = np.zeros(len(d), dtype=bool)
        for k, (xy, ex) in enumerate(zip(pts, exact)):
            p = d[f"p_{k}"]
            wet |= np.isfinite(p)
            line, = ax.plot(d["t"], p, lw=1.0, label=f"gsph at ({xy[0]:.4g}, {xy[1]:.4g}) m")
            if ex is not None:
                ax.axhline(ex, ls="--", color=line.get_color(), lw=1.0,
                           label=f"exact rho0 g (H - y) = {ex:.4g} Pa")
        t_end = float(d["t"][-1])
        if wet.any():
            t0 = float(d["t"][wet][0])
            ax.set_xlim(max(0.0, t0 - 0.2 * (t_end - t0)), t_end)
            ax.legend(fontsize=8)
        else:
            ax.text(0.5, 0.5, f"no fluid at the probes up to t = {t_end:.3g} s",
                    ha="center", va="center", transform=ax.transAxes)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("p [Pa]")
        ax.set_title(f"{res.entry.case}: probe pressure"
                     + ("" if res.entry.probe_exact else " (no measured reference in the "
                        "project)"))
        ax.grid(alpha=0.3)
    _save(fig, path)
    return True


def plot_centerlines(path: str, results: list[CaseResult]) -> bool:
    """Each centre-line CSV of the cavity run: its columns against the first,
    Ghia's (a column named so) as markers."""
    files = [f for r in results if r.entry.figure == "centerlines" and r.main.ok
             for f in sorted(glob.glob(os.path.join(r.main.run.directory, "centerline*.csv")))]
    if not files:
        return False
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(files), figsize=(4.5 * len(files), 4.2), dpi=100,
                             squeeze=False)
    for ax, f in zip(axes[0], files):
        d = read_csv(f)
        x, cols = d.dtype.names[0], d.dtype.names[1:]
        for c in cols:
            ghia = "ghia" in c.lower()
            ax.plot(d[x], d[c], "ko" if ghia else "-", ms=4, label=c)
        ax.set_xlabel(x)
        ax.set_title(f"cavity: {os.path.basename(f)}")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    _save(fig, path)
    return True


def plot_convergence(path: str, results: list[CaseResult]) -> bool:
    series = []
    for res in results:
        ok, h = convergence_runs(res)
        for m in res.entry.measures:
            e = np.array([o.values.get(m.key, math.nan) for o in ok])
            good = np.isfinite(e) & (e > 0)
            if good.sum() > 1:
                series.append((f"{res.entry.case}: {m.key}", np.array(h)[good], e[good]))
    if not series:
        return False
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 4.5), dpi=100)
    for label, h, e in series:
        ax.loglog(h / h[0], e / e[0], "o-", label=label)
    r = np.array([min(h.min() / h[0] for _, h, _ in series), 1.0])
    for p in (1, 2):
        ax.loglog(r, r ** p, "k:" if p == 1 else "k--", lw=1.0, label=f"order {p}")
    ax.set_xlabel("dx / coarsest dx")
    ax.set_ylabel("error / coarsest error")
    ax.set_title("errors against the resolution")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    ax.grid(alpha=0.3, which="both")
    _save(fig, path)
    return True


def write(out_dir: str, level: str, results: list[CaseResult], skipped: list[str],
          command: str, seconds: float, date: str) -> list[str]:
    """validation.md, validation.csv and the plots there; the plots written."""
    from gsph.output import _atomic_path
    figures = [name for name, plot in ((FRONT, plot_front), (PROBES, plot_probes),
                                       (CENTERLINES, plot_centerlines),
                                       (CONVERGENCE, plot_convergence))
               if plot(os.path.join(out_dir, name), results)]
    write_csv(os.path.join(out_dir, "validation.csv"), level, results)
    path = os.path.join(out_dir, "validation.md")
    with open(_atomic_path(path), "w") as f:
        f.write(markdown(level, results, skipped, command, seconds, date, figures))
    os.replace(_atomic_path(path), path)
    return figures
