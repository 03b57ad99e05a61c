"""``gsph-validate``: run the validation set and write its report.

    gsph-validate -gsph_validate_level quick -gsph_output_dir out/validate
    gsph-validate -gsph_validate_level full -gsph_output_dir out/validate_full
    gsph-validate -gsph_validate_cases dam_break,poiseuille -gsph_mass consistent
    gsph-validate -help

The set (solvers/validate_set.py): the dam-break front against Koshizuka &
Oka, the elliptical drop, the hydrostatic tank, Poiseuille, Taylor-Green, the
standing wave and the cavity (skipped with a line while their cases are
not in gsph), each a separate ``gsph`` run with its level's options (quick:
small and short, about a minute in all; full: each case with its defaults
to its own end), and for the front, the tank, Poiseuille and Taylor-Green
three runs at -gsph_resolution steps for the convergence table.  Every
option but -gsph_validate_* and -gsph_output_dir is passed to each run,
after the level's own (so it wins: -gsph_mass consistent validates the
consistent mass); -gsph_case, -gsph_resolution, -gsph_probes and
-gsph_restart are the set's.  The report goes to -gsph_output_dir (default
out/validate_<level>; the level cases runs the README's other cases,
solvers/validate_cases.py): validation.md (the table of case, measure,
reference, gsph's error and a peer's where known; the runs; the convergence
orders), validation.csv, record.json (the figures with the commit, the
machine, the command and the date: solvers/record.py), and the plots validation_front.png,
validation_probes.png, validation_centerlines.png (with a cavity run),
validation_convergence.png; one directory per run.

Exit status: 0 every run of the set reached its end, 1 some did not (the
report gives each one's step, time and cause), 2 bad input (one line naming
the option; nothing run) or every run rejected its options, 128 + signal
number after SIGINT/SIGTERM (forwarded to the running ``gsph`` processes;
the report holds the runs that finished).
"""
from __future__ import annotations

import os
import shlex
import sys
import time

from solvers.study_matrix import Run, _comma_list, _split_options
from solvers import record
from solvers.run import prepare_dir
from solvers.study_runner import (COLUMNS, driver_options, execute, stop_status,
                                  gsph_command, result)
from solvers.validate_report import CaseResult, Outcome, write
from solvers import validate_cases, validate_set
from solvers.validate_set import LEVELS, Entry, read_summary

#: the validation set, then the cases level's entries
SET = validate_set.SET + validate_cases.SET

#: options the set chooses per run: refused on the command line
OWN = ("gsph_case", "gsph_resolution", "gsph_probes", "gsph_restart")


def declare() -> None:
    """The driver's own options (group "validate"); never passed to the runs."""
    from gsph import options
    g = "validate"
    options.declare("gsph_validate_level", str, "quick", "quick: small sizes and short "
                    "runs (about a minute); full: each case with its defaults to its "
                    "end, and the convergence runs; cases: the README's other cases "
                    "with their defaults (solvers/validate_cases.py)", choices=LEVELS, group=g)
    options.declare("gsph_validate_cases", str, "", "comma list of the set's cases to "
                    "run (default all: " + ", ".join(e.case for e in SET) + ")", group=g)
    options.declare("gsph_validate_jobs", int, 1, "runs at once (separate gsph "
                    "processes)", group=g, positive=True)
    options.declare("gsph_validate_reuse", bool, False, "do not run again a run whose "
                    "directory holds the summary.json of the same gsph command (after "
                    "an interruption, or to rewrite the report)", group=g)


def getter(args: list[str]):
    """``get(name)``: an option as a run with ``args`` sees it (its last value
    there, else the declared default)."""
    from gsph import options
    given = dict(_split_options(args))

    def get(name: str):
        opt = options.table()[name]
        return opt.type(given[name]) if given.get(name) is not None else opt.default
    return get


def _run(entry: Entry, args: list[str], resolution: float, directory: str) -> Run:
    varied = {"case": entry.case}
    if resolution != 1.0:
        varied["resolution"] = f"{resolution:g}"
    return Run(varied, {}, os.path.abspath(directory), extra=list(args))


def plan(args: list[str], db):
    """Validate the command line; the results to fill (each entry's runs),
    the runs to execute, the skipped cases' lines, the level, the output
    directory and the jobs.  Raises OptionError."""
    import cases
    from gsph import options
    table = options.table()
    for name in table:                      # types, choices, ranges of all
        if db.hasName(name):
            options.get(name)
    for name in OWN:
        if db.hasName(name):
            raise options.OptionError(f"-{name}: the validation set chooses it for each "
                                      f"run; size a case with its own options")
    level = options.get("gsph_validate_level")
    chosen = _comma_list("gsph_validate_cases", tuple(e.case for e in SET))
    out_dir = options.get("gsph_output_dir") or os.path.join("out", f"validate_{level}")
    mine = {k for k, o in table.items() if o.group == "validate"} | {"gsph_output_dir"}
    passed: list[str] = []
    for name, value in _split_options(args):
        if name not in mine:
            passed += [f"-{name}"] + ([value] if value is not None else [])
    if not db.hasName("gsph_png"):
        passed = ["-gsph_png", "0"] + passed
    results, runs, skipped = [], {}, []

    def once(entry, run_args, resolution, directory, probes=()) -> Outcome:
        """The run of these options, made once (probes do not change a run)."""
        key = (entry.case, resolution, tuple(run_args))
        if key not in runs:
            runs[key] = _run(entry, run_args + list(probes), resolution, directory)
        return Outcome(runs[key], resolution)

    for entry in SET:
        if chosen and entry.case not in chosen:
            continue
        if level not in entry.options:
            continue
        if entry.case not in cases.CASES:
            skipped.append(f"case {entry.case} not available")
            continue
        base = list(entry.options[level])
        points = entry.probes(getter(base + passed)) if entry.probes else []
        probes = (["-gsph_probes", ";".join(f"{x:.9g},{y:.9g}" for x, y in points)]
                  if points else [])
        res = CaseResult(entry, once(entry, base + passed, 1.0,
                                     os.path.join(out_dir, entry.case), probes))
        res.main.probes = points
        conv = entry.convergence.get(level)
        for r in (conv.resolutions if conv else ()):
            a = base + list(conv.options) + passed
            o = once(entry, a, r, os.path.join(out_dir, f"{entry.case}_resolution-{r:g}"))
            if o.run is res.main.run:
                o.probes = points
            res.convergence.append(o)
        results.append(res)
    return results, list(runs.values()), skipped, level, out_dir, \
        options.get("gsph_validate_jobs")


def reuse(runs: list[Run]) -> list[Run]:
    """Fill the row of each run finished before with the same command (its
    summary.json); the runs left to execute."""
    import json
    left = []
    for run in runs:
        path = os.path.join(run.directory, "summary.json")
        command = " ".join(["gsph", *gsph_command(run, [])[1:]])
        try:
            with open(path) as f:
                summary = json.load(f)
        except (OSError, ValueError):
            summary = {}
        if summary.get("command") != command:
            left.append(run)
            continue
        run.command = command
        run.row = {k: "" for k in COLUMNS}
        run.row.update(configuration=run.name, status="ok", exit_status=0, stable=True,
                       process_seconds=summary.get("wall_seconds", ""),
                       directory=run.directory, command=command, reused=True)
    return left


def read(results: list[CaseResult]) -> None:
    """Each finished run's summary and measures (the problem otherwise)."""
    for res in results:
        for o in [res.main, *res.convergence]:
            row = o.run.row
            if not row:
                o.problem = "not run (interrupted)"
                continue
            if row["status"] != "ok":
                o.problem = result(row)
                continue
            try:
                o.summary = read_summary(o.run.directory)
                o.values = res.entry.read(o.run.directory, o.summary)
            except (OSError, KeyError, ValueError, IndexError) as exc:
                o.problem = f"cannot read the measures: {type(exc).__name__}: {exc}"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    db = driver_options(argv, declare)
    from gsph import options

    if db.hasName("help") or db.hasName("h"):
        print(__doc__.split("\n\n")[1].replace("\\\\", "\\"))
        print(__doc__.split("\n\n")[2])
        options.print_help()
        print("\n  every option but -gsph_validate* and -gsph_output_dir (the report's "
              "directory) is passed to each gsph run; -gsph_png defaults to 0 there")
        return 0
    try:
        results, runs, skipped, level, out_dir, jobs = plan(argv[1:], db)
        prepare_dir(out_dir)
    except options.OptionError as exc:
        print(f"gsph-validate: error: {exc}", file=sys.stderr)
        return 2
    for msg in options.unknown_options():
        print(f"gsph-validate: warning: {msg}", file=sys.stderr)
    for line in skipped:
        print(f"gsph-validate: {line}", flush=True)
    print(f"gsph-validate: level {level}, {len(runs)} runs of "
          f"{', '.join(r.entry.case for r in results) or 'no case'}, {jobs} at a time, "
          f"in {os.path.abspath(out_dir)}", flush=True)
    start, tree = time.time(), record.commit()      # the tree the runs run on
    todo = reuse(runs) if options.get("gsph_validate_reuse") else runs
    if len(todo) < len(runs):
        print(f"gsph-validate: {len(runs) - len(todo)} runs reused, {len(todo)} to run",
              flush=True)
    signum = execute(todo, [], jobs, prog="gsph-validate")
    read(results)
    command = shlex.join(["gsph-validate", *argv[1:]])
    seconds, date = time.time() - start, time.strftime("%Y-%m-%d")
    figures = write(out_dir, level, results, skipped, command, seconds, date)
    record.write(os.path.join(out_dir, "record.json"), level, results, command, date, seconds,
                 tree)
    with open(os.path.join(out_dir, "validation.md")) as f:
        print(f.read().split("\nThe runs")[0].rstrip())
    print(f"gsph-validate: report in {os.path.abspath(out_dir)} (validation.md, "
          f"validation.csv, record.json{''.join(', ' + f for f in figures)}; one "
          f"directory per run)")
    status = stop_status(runs, signum, "gsph-validate", "run")
    if status is not None:
        return status
    failed = [o for res in results for o in [res.main, *res.convergence] if not o.ok]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
