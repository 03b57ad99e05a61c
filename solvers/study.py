"""``gsph-study``: run one case over a matrix of method choices and compare.

    gsph-study -gsph_study mass -gsph_case elliptical_drop -gsph_output_dir out/study
    gsph-study -gsph_study quadrature -gsph_case hydrostatic -ts_max_time 0.1
    gsph-study -gsph_study mass,resolution -gsph_study_resolution 0.5,1,2 \\
        -gsph_study_jobs 1 -gsph_case elliptical_drop
    gsph-study -gsph_study mass,quadrature -gsph_study_mass consistent,lumped \\
        -gsph_study_jobs 2 -gsph_case elliptical_drop -gsph_elliptical_drop_dx 0.1
    gsph-study -help

``-gsph_study`` names the axes to vary (mass, quadrature, shape, move: the
values of each are the choices of its ``-gsph_<axis>`` option, or the subset
given by ``-gsph_study_<axis>``; resolution: the ``-gsph_resolution`` values
of ``-gsph_study_resolution``, default 0.5,1,2); the matrix is their Cartesian
product.  Each configuration is a separate ``gsph`` process
(``-gsph_study_jobs`` at once) that writes to
``<output_dir>/<axis>-<value>_<axis>-<value>/`` and gets every other option of
the command line.  The study writes ``study.csv``,
``study.md``, PNG plots of the error, energy drift, wall time and mass-KSP
iterations, and of the error against the wall time (study_error_cost.png),
to ``<output_dir>`` (default ``out/study_<case>``).  Where the fluid particle
count of a series does not grow with the resolution (a case that ignores
``-gsph_resolution``), a warning says so.

Exit status: 0 the study ran (some configurations may have diverged: they are
recorded as unstable with the step, time and cause), 2 bad input (one line
naming the option; nothing written) or every configuration rejected its
options, 128 + signal number after SIGINT/SIGTERM (forwarded once to the
running ``gsph`` processes, which write their checkpoints; the tables hold the
configurations that finished).
"""
from __future__ import annotations

import os
import sys

from solvers.study_matrix import declare, plan
from solvers.study_report import (COST_PLOT, PLOTS, markdown, resolution_warnings,
                                  write_results)
from solvers.run import prepare_dir
from solvers.study_runner import driver_options, execute, stop_status


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    db = driver_options(argv, declare)
    from gsph import options

    if db.hasName("help") or db.hasName("h"):
        print(__doc__.split("\n\n")[1].replace("\\\\", "\\"))
        options.print_help()
        print("\n  every option but -gsph_study* and -gsph_output_dir (the study's "
              "directory) is passed to each gsph run; -gsph_png defaults to 0 there")
        return 0
    try:
        runs, passed, out_dir, jobs = plan(argv[1:], db)
        prepare_dir(out_dir)
    except options.OptionError as exc:
        print(f"gsph-study: error: {exc}", file=sys.stderr)
        return 2
    for msg in options.unknown_options():
        print(f"gsph-study: warning: {msg}", file=sys.stderr)
    print(f"gsph-study: {len(runs)} configurations of case "
          f"{options.get('gsph_case')} ({', '.join(r.name for r in runs)}), "
          f"{jobs} at a time, in {os.path.abspath(out_dir)}", flush=True)
    signum = execute(runs, passed, jobs)
    done = [r for r in runs if r.row]
    write_results(done, out_dir)
    print(markdown(done))
    for msg in resolution_warnings(done):
        print(f"gsph-study: {msg}", file=sys.stderr)
    print(f"gsph-study: results in {os.path.abspath(out_dir)} (study.csv, "
          f"study.md, {', '.join(p[0] for p in PLOTS)}, {COST_PLOT}; one "
          f"directory per configuration)")
    status = stop_status(runs, signum, "gsph-study", "configuration")
    return 0 if status is None else status


if __name__ == "__main__":
    sys.exit(main())
