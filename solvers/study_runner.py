"""Running the configurations of a ``gsph-study`` (solvers/study.py): one
``gsph`` process each, a few at once, and the row of the table read back
from each run's exit status, stop line and summary.json."""
from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from typing import Any

from solvers.study_matrix import AXES, Run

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


def driver_options(argv: list[str], declare):
    """A driver's start (gsph-study, gsph-validate): PETSc initialised on
    ``argv``, every case's options and the driver's own (``declare``)
    declared; returns the options database."""
    import petsc4py
    petsc4py.init(argv)
    from petsc4py import PETSc

    import cases
    cases.declare_all()
    declare()
    return PETSc.Options()


def all_rejected(runs: list[Run]) -> Run | None:
    """A finished run, if every finished run rejected its options (exit 2)."""
    done = [r for r in runs if r.row]
    return done[0] if done and all(r.row["exit_status"] == 2 for r in done) else None


def stop_status(runs: list[Run], signum: int, prog: str, what: str) -> int | None:
    """The driver's exit status where its runs did not all get their chance:
    128 + the signal that stopped them, or 2 with its one-line error where
    every finished run (a ``what``) rejected its options; None otherwise."""
    if signum:
        return 128 + signum
    bad = all_rejected(runs)
    if bad is not None:
        print(f"{prog}: error: every {what} rejected its options, e.g. "
              f"{bad.name}: {bad.row['cause']}", file=sys.stderr)
        return 2
    return None


def execute(runs: list[Run], passed: list[str], jobs: int, prog: str = "gsph-study") -> int:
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
                print(f"{prog}: [{sum(1 for r in runs if r.row)}/{len(runs)}] "
                      f"{run.name}: {result(run.row)}", flush=True)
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
    cmd = gsph_command(run, passed)
    run.command = shlex.join(["gsph", *cmd[1:]])
    with open(os.path.join(run.directory, "stdout.txt"), "w") as out, \
            open(os.path.join(run.directory, "stderr.txt"), "w") as err:
        run.start = time.time()
        run.proc = subprocess.Popen(cmd, stdout=out, stderr=err,
                                    stdin=subprocess.DEVNULL,
                                    start_new_session=True)


def gsph_command(run: Run, passed: list[str]) -> list[str]:
    """The gsph process of a run: the options of every run, its directory,
    its axes' values and its own options."""
    cmd = [GSPH, *passed, "-gsph_output_dir", run.directory]
    for axis, value in run.varied.items():
        cmd += [f"-gsph_{axis}", value]
    return cmd + run.extra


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


def result(row: dict[str, Any]) -> str:
    """The outcome of one run in words (the cause up to its first '; ',
    which is where the names of the worst particles begin)."""
    if row["status"] == "ok":
        return "ok"
    cause = row["cause"].split("; ")[0]
    if row["status"] == "unstable" and row["stop_step"] != "":
        return (f"unstable at step {row['stop_step']} (t = {row['stop_time']:.6g} s)"
                f": {cause}")
    return f"{row['status']}: {cause}" if cause else row["status"]
