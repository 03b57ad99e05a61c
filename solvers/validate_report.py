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
from solvers.study_runner import result
from solvers.validate_set import Entry, Measure, front_curve, koshizuka_oka, read_csv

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


def orders(h, e) -> tuple[list[float], float]:
    """Observed orders of errors ``e`` at spacings ``h``: p = log(e_i/e_j) /
    log(h_i/h_j) between neighbours, and the least-squares slope of log e
    against log h over all (NaN where an error is not > 0)."""
    h, e = np.asarray(h, dtype=float), np.asarray(e, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        le, lh = np.where(e > 0, np.log(e), np.nan), np.log(h)
        pair = [float((le[i] - le[i + 1]) / (lh[i] - lh[i + 1])) for i in range(len(h) - 1)]
    fit = float(np.polyfit(lh, le, 1)[0]) if len(h) > 1 and np.isfinite(le).all() else math.nan
    return pair, fit


def fmt(value: float, measure: Measure) -> str:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        return "—"
    if measure.unit == "%":
        return f"{100.0 * value:.3g} %"
    return f"{value:.3g} {measure.unit}"


def _num(value: Any, spec: str) -> str:
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    return format(value, spec) if ok else "—"


def _outcome(o: Outcome) -> str:
    if not o.run.row:
        return o.problem
    return result(o.run.row) + (" (an earlier run's)" if o.run.row.get("reused") else "")


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _conv_rows(res: CaseResult):
    """The convergence runs with values, coarse to fine."""
    ok = sorted((o for o in res.convergence if o.ok), key=lambda o: -o.summary["dx"])
    return ok, [o.summary["dx"] for o in ok]


def markdown(level: str, results: list[CaseResult], skipped: list[str], command: str,
             seconds: float, date: str, figures: list[str]) -> str:
    unique: dict[int, tuple[CaseResult, Outcome]] = {}
    for res in results:
        for o in [res.main, *res.convergence]:
            unique.setdefault(id(o.run), (res, o))
    reused = sum(1 for _, o in unique.values() if o.run.row.get("reused"))
    out = [f"# Validation report, level {level}", "",
           f"`{command}` on {date}: {len(unique)} gsph runs"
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
                       f"{_cell(gsph)} | {peer} |")
    out += [""] + [f"{line}." for line in skipped] + ([""] if skipped else [])
    out += ["The runs (their commands are in each run's `summary.json`; solver s: "
            "its `wall_seconds`, the time-step loop):", "",
            "| case | run | fluid particles | dx | end time | steps | solver s | result |",
            "|---|---|---|---|---|---|---|---|"]
    for res, o in unique.values():
        s = o.summary
        what = "the case" if o is res.main else f"-gsph_resolution {o.resolution:g}"
        out.append(f"| `{res.entry.case}` | {what} | {s.get('n_fluid', '—')} | "
                   f"{_num(s.get('dx'), '.4g')} | {_num(s.get('final_time'), '.4g')} | "
                   f"{s.get('steps', '—')} | {_num(s.get('wall_seconds'), '.1f')} | "
                   f"{_cell(_outcome(o))} |")
    conv = [r for r in results if r.convergence]
    if conv:
        out += ["", "## Convergence", "",
                "Each measure at three resolutions (`-gsph_resolution`, coarse to fine), "
                "h = dx; the observed order between neighbours, p = log(e1/e2) / "
                "log(h1/h2), and the least-squares slope of log e against log h.", "",
                "| case | measure | dx | error | order | fit |", "|---|---|---|---|---|---|"]
        for res in conv:
            ok, h = _conv_rows(res)
            failed = [o for o in res.convergence if not o.ok]
            for m in res.entry.measures:
                e = [o.values.get(m.key, math.nan) for o in ok]
                pair, fit = orders(h, e) if len(ok) > 1 else ([], math.nan)
                out.append(f"| `{res.entry.case}` | {m.what} | "
                           f"{', '.join(f'{x:.3g}' for x in h) or '—'} | "
                           f"{', '.join(fmt(x, m) for x in e) or '—'} | "
                           f"{', '.join(_num(p, '.2f') for p in pair) or '—'} | "
                           f"{_num(fit, '.2f')} |")
            for o in failed:
                out.append(f"| `{res.entry.case}` | -gsph_resolution {o.resolution:g} | "
                           f"— | {_cell(o.problem)} | — | — |")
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
        ok, h = _conv_rows(res)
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
