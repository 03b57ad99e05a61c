"""``gsph-study``: run one case over a matrix of method choices and compare.

    gsph-study -gsph_study mass -gsph_case elliptical_drop -gsph_output_dir out/study
    gsph-study -gsph_study quadrature -gsph_case hydrostatic -ts_max_time 0.1
    gsph-study -gsph_study mass,quadrature -gsph_study_mass consistent,lumped \\
        -gsph_study_jobs 2 -gsph_case elliptical_drop -gsph_elliptical_drop_dx 0.1
    gsph-study -help

``-gsph_study`` names the axes to vary (mass, quadrature, shape, move; the
values of each are the choices of its ``-gsph_<axis>`` option, or the subset
given by ``-gsph_study_<axis>``); the matrix is their Cartesian product.  Each
configuration is a separate ``gsph`` process (``-gsph_study_jobs`` at once)
that writes to ``<output_dir>/<axis>-<value>_<axis>-<value>/`` and gets every
other option of the command line.  The study writes ``study.csv``,
``study.md`` and PNG plots of the error, energy drift, wall time and mass-KSP
iterations to ``<output_dir>`` (default ``out/study_<case>``).

Exit status: 0 the study ran (some configurations may have diverged: they are
recorded as unstable with the step, time and cause), 2 bad input (one line
naming the option; nothing written) or every configuration rejected its
options, 128 + signal number after SIGINT/SIGTERM (forwarded once to the
running ``gsph`` processes, which write their checkpoints; the tables hold the
configurations that finished).
"""
from __future__ import annotations

import csv
import itertools
import json
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import Any

AXES = ("mass", "quadrature", "shape", "move")
GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")
STOP_LINE = re.compile(r"run stopped at step (\d+), t = (\S+) s: (.*)$")

# summary.json entries copied to the table (in this order)
SUMMARY_KEYS = ("error", "error_measure", "energy_drift", "momentum_drift",
                "mass_drift", "wall_seconds", "steps", "particle_steps_per_second",
                "mass_ksp_iterations_mean", "max_rss_mb", "n_fluid")
COLUMNS = (("configuration",) + AXES
           + ("status", "exit_status", "stable", "stop_step", "stop_time", "cause")
           + SUMMARY_KEYS + ("start_time", "end_time", "process_seconds", "directory",
                             "command"))

# (file, summary key, axis label, log scale)
PLOTS = (("study_error.png", "error", "error", True),
         ("study_energy_drift.png", "energy_drift", "|energy drift|", True),
         ("study_wall_seconds.png", "wall_seconds", "wall time [s]", False),
         ("study_ksp_iterations.png", "mass_ksp_iterations_mean",
          "mean mass-KSP iterations per solve", False))


@dataclass
class Run:
    """One configuration of the matrix and, once it ran, its record."""
    varied: dict[str, str]          # the study's axes -> value
    values: dict[str, str]          # all four axes -> value
    directory: str
    row: dict[str, Any] = field(default_factory=dict)
    proc: subprocess.Popen | None = None
    start: float = 0.0
    command: str = ""               # the gsph command line that reproduces the row

    @property
    def name(self) -> str:
        return "_".join(f"{a}-{v}" for a, v in self.varied.items())

    @property
    def label(self) -> str:
        return " / ".join(self.varied.values())


def declare() -> None:
    """The study's own options (group "study"); never passed to the runs."""
    from gsph import options
    g = "study"
    options.declare("gsph_study", str, "", "comma list of the axes to vary: "
                    + ", ".join(AXES), group=g)
    for axis in AXES:
        choices = options.table()[f"gsph_{axis}"].choices
        options.declare(f"gsph_study_{axis}", str, "", f"comma list of the "
                        f"-gsph_{axis} values to run (default all: "
                        f"{', '.join(choices)})", group=g)
    options.declare("gsph_study_jobs", int, 2, "configurations run at once "
                    "(separate gsph processes)", group=g, positive=True)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    import petsc4py
    petsc4py.init(argv)
    from petsc4py import PETSc

    import cases
    from gsph import options

    cases.declare_all()
    declare()
    db = PETSc.Options()
    if db.hasName("help") or db.hasName("h"):
        print(__doc__.split("\n\n")[1].replace("\\\\", "\\"))
        options.print_help()
        print("\n  every option but -gsph_study* and -gsph_output_dir (the study's "
              "directory) is passed to each gsph run; -gsph_png defaults to 0 there")
        return 0
    try:
        runs, passed, out_dir, jobs = _plan(argv[1:], db)
        _prepare_dir(out_dir)
    except options.OptionError as exc:
        print(f"gsph-study: error: {exc}", file=sys.stderr)
        return 2
    for msg in options.unknown_options():
        print(f"gsph-study: warning: {msg}", file=sys.stderr)
    print(f"gsph-study: {len(runs)} configurations of case "
          f"{options.get('gsph_case')} ({', '.join(r.name for r in runs)}), "
          f"{jobs} at a time, in {os.path.abspath(out_dir)}", flush=True)
    signum = _execute(runs, passed, jobs)
    done = [r for r in runs if r.row]
    _write_results(done, out_dir)
    print(_markdown(done))
    print(f"gsph-study: results in {os.path.abspath(out_dir)} (study.csv, "
          f"study.md, {', '.join(p[0] for p in PLOTS)}; one directory per "
          f"configuration)")
    if signum:
        return 128 + signum
    if done and all(r.row["exit_status"] == 2 for r in done):
        print(f"gsph-study: error: every configuration rejected its options, e.g. "
              f"{done[0].name}: {done[0].row['cause']}", file=sys.stderr)
        return 2
    return 0


# --------------------------------------------------------------------------
# The matrix and the command lines
# --------------------------------------------------------------------------
def _split_options(args: list[str]) -> list[tuple[str, str | None]]:
    """The command line as (name without '-', value or None), in order, the
    way PETSc reads it: a value is the token after a name unless it is itself
    a name (a negative number is a value)."""
    def is_name(tok: str) -> bool:
        if not tok.startswith("-") or len(tok) < 2:
            return False
        try:
            float(tok)
            return False
        except ValueError:
            return True

    out: list[tuple[str, str | None]] = []
    i = 0
    while i < len(args):
        tok = args[i]
        if not is_name(tok):        # a stray value: PETSc ignores it too
            i += 1
            continue
        if i + 1 < len(args) and not is_name(args[i + 1]):
            out.append((tok.lstrip("-"), args[i + 1]))
            i += 2
        else:
            out.append((tok.lstrip("-"), None))
            i += 1
    return out


def _comma_list(name: str, choices: tuple[str, ...]) -> list[str]:
    """The values of a comma-list option, each one of ``choices``, in the
    order given, without repeats."""
    from gsph import options
    raw = options.get(name)
    values = list(dict.fromkeys(v.strip() for v in raw.split(",") if v.strip()))
    bad = [v for v in values if v not in choices]
    if bad or (raw.strip() and not values):
        what = (f"unknown value {', '.join(map(repr, bad))}" if bad
                else "no value in the list")
        raise options.OptionError(f"-{name} {raw!r}: {what}; valid choices: "
                                  + ", ".join(choices))
    return values


def _plan(args: list[str], db) -> tuple[list[Run], list[str], str, int]:
    """Validate the command line; the runs, the options passed to every run,
    the study directory and the number of jobs.  Raises OptionError."""
    from gsph import options
    table = options.table()
    study_opts = {k for k, o in table.items() if o.group == "study"}
    for name in table:                      # types, choices, ranges of all
        if db.hasName(name):
            options.get(name)
    axes = _comma_list("gsph_study", AXES)
    if not axes:
        raise options.OptionError("-gsph_study: name the axes to vary (comma "
                                  "list of " + ", ".join(AXES) + ")")
    chosen = {}
    for axis in AXES:
        name = f"gsph_study_{axis}"
        if axis in axes:
            if db.hasName(f"gsph_{axis}"):
                raise options.OptionError(
                    f"-gsph_{axis}: the study varies {axis}; choose its values "
                    f"with -{name}")
            choices = table[f"gsph_{axis}"].choices
            chosen[axis] = _comma_list(name, choices) or list(choices)
        elif db.hasName(name):
            raise options.OptionError(
                f"-{name}: {axis} is not an axis of -gsph_study "
                f"{options.get('gsph_study')!r}; add it there to vary it")
    fixed = {a: options.get(f"gsph_{a}") for a in AXES if a not in axes}
    out_dir = (options.get("gsph_output_dir")
               or os.path.join("out", f"study_{options.get('gsph_case')}"))

    passed: list[str] = []
    for name, value in _split_options(args):
        if name in study_opts or name == "gsph_output_dir":
            continue
        passed += [f"-{name}"] + ([value] if value is not None else [])
    if not db.hasName("gsph_png"):
        passed += ["-gsph_png", "0"]

    runs = []
    for combo in itertools.product(*(chosen[a] for a in axes)):
        varied = dict(zip(axes, combo))
        run = Run(varied, {a: varied.get(a, fixed.get(a)) for a in AXES}, "")
        run.directory = os.path.abspath(os.path.join(out_dir, run.name))
        runs.append(run)
    return runs, passed, out_dir, options.get("gsph_study_jobs")


def _prepare_dir(path: str) -> None:
    from gsph.options import OptionError
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"-gsph_output_dir {path!r}: cannot create: "
                          f"{exc.strerror}") from None
    if not os.access(path, os.W_OK):
        raise OptionError(f"-gsph_output_dir {path!r}: not writable")


# --------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------
def _execute(runs: list[Run], passed: list[str], jobs: int) -> int:
    """Run every configuration, ``jobs`` at once; fills each ``Run.row``.
    Returns the number of a SIGINT/SIGTERM that stopped the study, else 0.
    The runs sit in their own sessions, so a signal reaches them once, from
    here (a second one stops them at once, as for gsph)."""
    pending = list(runs)
    running: list[Run] = []
    caught: list[int] = []

    def forward(signum, frame):
        caught.append(signum)
        for r in running:
            if r.proc is not None and r.proc.poll() is None:
                r.proc.send_signal(signum)

    old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while pending or running:
            while pending and len(running) < jobs and not caught:
                run = pending.pop(0)
                _start(run, passed)
                running.append(run)
            for run in [r for r in running if r.proc.poll() is not None]:
                running.remove(run)
                _record(run, time.time())
                print(f"gsph-study: [{sum(1 for r in runs if r.row)}/{len(runs)}] "
                      f"{run.name}: {_result(run.row)}", flush=True)
            if caught and not running:
                break
            time.sleep(0.02)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return caught[0] if caught else 0


def _start(run: Run, passed: list[str]) -> None:
    os.makedirs(run.directory, exist_ok=True)
    stale = os.path.join(run.directory, "summary.json")
    if os.path.exists(stale):
        os.remove(stale)
    cmd = [GSPH, *passed, "-gsph_output_dir", run.directory]
    for axis, value in run.varied.items():
        cmd += [f"-gsph_{axis}", value]
    run.command = shlex.join(["gsph", *cmd[1:]])
    with open(os.path.join(run.directory, "stdout.txt"), "w") as out, \
            open(os.path.join(run.directory, "stderr.txt"), "w") as err:
        run.start = time.time()
        run.proc = subprocess.Popen(cmd, stdout=out, stderr=err,
                                    stdin=subprocess.DEVNULL,
                                    start_new_session=True)


def _record(run: Run, end: float) -> None:
    """The row of a finished run: exit status, the stop line of stderr and
    the figures of its summary.json."""
    rc = run.proc.returncode
    with open(os.path.join(run.directory, "stderr.txt")) as f:
        err = [line.rstrip("\n") for line in f if line.strip()]
    row: dict[str, Any] = {k: "" for k in COLUMNS}
    row.update(configuration=run.name, **run.values, exit_status=rc,
               stable=rc == 0, start_time=f"{run.start:.6f}",
               end_time=f"{end:.6f}", process_seconds=end - run.start,
               directory=run.directory, command=run.command)
    if rc == 0:
        row["status"] = "ok"
        with open(os.path.join(run.directory, "summary.json")) as f:
            summary = json.load(f)
        for k in SUMMARY_KEYS:
            row[k] = "" if summary.get(k) is None else summary[k]
    else:
        stop = next((m for m in map(STOP_LINE.search, err) if m), None)
        if stop is not None:
            row.update(stop_step=int(stop.group(1)), stop_time=float(stop.group(2)),
                       cause=stop.group(3))
        else:
            msgs = [line for line in err if line.startswith("gsph: ")
                    and not line.startswith("gsph: warning:")]
            row["cause"] = ((msgs or err or [""])[-1].removeprefix("gsph: ")
                            .removeprefix("error: "))
        row["status"] = {2: "bad input", 3: "unstable"}.get(
            rc, "interrupted" if rc in (128 + signal.SIGINT, 128 + signal.SIGTERM,
                                        -signal.SIGINT, -signal.SIGTERM)
            else f"failed (exit {rc})")
    run.row = row


# --------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------
def _result(row: dict[str, Any]) -> str:
    """The outcome of one run in words (the cause up to its first '; ',
    which is where the names of the worst particles begin)."""
    if row["status"] == "ok":
        return "ok"
    cause = row["cause"].split("; ")[0]
    if row["status"] == "unstable" and row["stop_step"] != "":
        return (f"unstable at step {row['stop_step']} (t = {row['stop_time']:.6g} s)"
                f": {cause}")
    return f"{row['status']}: {cause}" if cause else row["status"]


def _fmt(value: Any, spec: str) -> str:
    return format(value, spec) if isinstance(value, (int, float)) and \
        not isinstance(value, bool) else str(value)


def _markdown(runs: list[Run]) -> str:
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
        cells = [run.name, _result(r), _fmt(r["error"], ".3e"),
                 _fmt(r["energy_drift"], ".2e"), _fmt(r["momentum_drift"], ".2e"),
                 _fmt(r["mass_drift"], ".2e"), _fmt(r["steps"], "d"),
                 _fmt(r["wall_seconds"], ".2f"),
                 _fmt(r["particle_steps_per_second"], ".3g"),
                 _fmt(r["mass_ksp_iterations_mean"], ".1f"),
                 _fmt(r["max_rss_mb"], ".0f"), _fmt(r["n_fluid"], "d")]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def _write_results(runs: list[Run], out_dir: str) -> None:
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
        f.write(_markdown(runs) + "\n")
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


if __name__ == "__main__":
    sys.exit(main())
