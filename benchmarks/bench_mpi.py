"""Strong scaling of ``gsph`` from 1 to 2 MPI ranks on the dam break.

What it measures
----------------
The named configuration ``dam_break-<N>k-lumped`` (default nx = 224:
100,352 fluid + 10,753 wall particles, linear MLS, lumped mass, nodal
quadrature) runs for a fixed number of steps, first on one rank, then under
``mpiexec -n 2``, each under ``/usr/bin/time -v`` with ``-log_view``; the
runs alternate ``--repeat`` times and the best loop time of each rank count
is kept.  Printed per rank count:

- particle-steps/s: (fluid + wall) x steps / loop seconds (``wall_seconds``
  of ``summary.json``: the time-stepping loop only);
- peak RSS MiB: the largest process's "Maximum resident set size";
- parallel efficiency: T1 / (P TP);
- the fraction of the loop in halo exchange (``gsph.halo``) and in
  migration (``gsph.migrate``, which includes the TS rebuild), from the
  ``-log_view`` event table (maximum over ranks);
- migrations and rebalances (``summary.json``).

The 100k run's 100 steps are too short for particles to change ranks, so a
second configuration, ``dam_break-10k-lumped-to-0.05s`` (nx = 60, to
t = 0.05 s, Shepard functions, the front crossing the cut), runs on both rank
counts to show the cost of migration (each one rebuilds the TS).

Run (from the repository root, after ``make install``)::

    .venv/bin/python benchmarks/bench_mpi.py
    .venv/bin/python benchmarks/bench_mpi.py --nx 100 --steps 20 --repeat 1

Plain standard library.  Each rank runs one numba thread
(``NUMBA_NUM_THREADS=1``), so the one-rank figure is a one-core figure.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from reports import event_seconds, peak_rss_mb, provenance

HERE = os.path.dirname(os.path.abspath(__file__))
GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")
TIME = "/usr/bin/time"
EVENTS = ("gsph.halo", "gsph.migrate", "gsph.neighbors", "gsph.shape",
          "gsph.forces", "gsph.rates", "gsph.walls", "gsph.output")


def env() -> dict:
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                OMPI_MCA_rmaps_base_oversubscribe="1", NUMBA_NUM_THREADS="1")


def run(ranks: int, nx: int, steps: int, extra: list[str], t_end: float | None = None) -> dict:
    with tempfile.TemporaryDirectory(prefix="gsph_mpi_") as tmp:
        out = os.path.join(tmp, "out")
        cmd = [GSPH, "-gsph_case", "dam_break", "-gsph_dam_break_nx", str(nx),
               "-gsph_output_dir", out,
               *(["-ts_max_steps", str(steps)] if t_end is None else ["-ts_max_time", str(t_end)]),
               "-gsph_monitor_every", "-1", "-gsph_png", "0",
               "-gsph_dam_break_output_every", "1e9", "-log_view", *extra]
        # each process appends its report to one file (on stderr the ranks'
        # lines can interleave and hide the figure)
        time_file = os.path.join(tmp, "time.txt")
        timed = [TIME, "-v", "-a", "-o", time_file]
        if ranks > 1:
            cmd = ["mpiexec", "-n", str(ranks), *timed, *cmd]
        else:
            cmd = [*timed, *cmd]
        p = subprocess.run(cmd, capture_output=True, text=True, env=env(),
                           stdin=subprocess.DEVNULL)
        if p.returncode != 0:
            raise SystemExit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
        s = json.load(open(os.path.join(out, "summary.json")))
        report = open(time_file).read() if os.path.exists(time_file) else ""
    n = s["n_fluid"] + s["n_wall"]
    return {"ranks": ranks, "particles": n, "steps": s["steps"],
            "seconds": s["wall_seconds"],
            "pss": n * s["steps"] / s["wall_seconds"],
            "rss_mb": peak_rss_mb(report),
            "events": event_seconds(p.stdout, EVENTS), "migrations": s.get("migrations", 0),
            "rebalances": s.get("rebalances", 0)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nx", type=int, default=224, help="dam-break column resolution")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--no-migration-run", dest="migration_run", action="store_false",
                    help="skip the 10k run to t = 0.05 s")
    ap.add_argument("--json", help="write the records here")
    ap.add_argument("extra", nargs="*", help="more gsph options (after --)")
    a = ap.parse_args(argv)
    best: dict[int, dict] = {}
    for _ in range(a.repeat):
        for r in (1, a.ranks):
            rec = run(r, a.nx, a.steps, a.extra)
            if r not in best or rec["seconds"] < best[r]["seconds"]:
                best[r] = rec
    one = best[1]
    name = f"dam_break-{one['particles'] / 1000:.0f}k-lumped"
    table(f"strong scaling, {name} (nx {a.nx}, {a.steps} steps, best of {a.repeat})", best)
    mig = {}
    if a.migration_run:
        for r in (1, a.ranks):
            # Shepard functions: the MLS dam break stops at the front toe
            # before 0.1 s (docs/known-problems.md)
            mig[r] = run(r, 60, 0, a.extra + ["-gsph_shape", "shepard"], t_end=0.05)
        table("with migrations, dam_break-10k-lumped-to-0.05s (nx 60, Shepard, to t = 0.05 s)", mig)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({**provenance(), "scaling": best, "migration": mig}, f, indent=2)
    return 0


def table(title: str, best: dict[int, dict]) -> None:
    one = best[1]
    print(title)
    print(f"{'ranks':>5} {'particles':>9} {'steps':>6} {'loop s':>8} {'p-steps/s':>10} "
          f"{'eff.':>6} {'halo %':>8} {'migr. %':>8} {'migr.':>6} {'peak RSS MiB':>12}")
    for r in sorted(best):
        b = best[r]
        eff = one["seconds"] / (r * b["seconds"])
        g = 100 * b["events"].get("gsph.halo", 0.0) / b["seconds"]
        m = 100 * b["events"].get("gsph.migrate", 0.0) / b["seconds"]
        print(f"{r:>5} {b['particles']:>9} {b['steps']:>6} {b['seconds']:>8.2f} "
              f"{b['pss']:>10.3g} {eff:>6.1%} {g:>8.1f} {m:>8.1f} {b['migrations']:>6} "
              f"{b['rss_mb']:>12.0f}")


if __name__ == "__main__":
    sys.exit(main())
