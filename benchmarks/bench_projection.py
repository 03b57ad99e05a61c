"""How the projection's step grows with the particle count.

What it measures
----------------
The dam break under ``-gsph_scheme projection`` at three sizes (default
``--nx 71,141,283``: 10,082, 39,762 and 160,178 fluid particles, the column
nx x 2nx) for a fixed number of steps each, with ``-log_view``; per size:

- the loop's seconds a step (``wall_seconds`` of ``summary.json`` over the
  steps), and per particle;
- the share of the step in the pressure solve (``gsph.pressure.solve``:
  assembly, the KSP set-up, GAMG's and the solve), in its boundary
  (``gsph.pressure.boundary``) and in the evaluation without pressure;
- the pressure KSP's iterations a step (``summary.json``).

A cost that is O(n) keeps the seconds per particle-step constant; GAMG's
iterations stay bounded if its hierarchy fits the problem.  The first
steps from rest solve with the zero guess; ``--steps`` sets how many are
timed (all from t = 0).

Run (from the repository root, after ``make install``)::

    .venv/bin/python benchmarks/bench_projection.py
    .venv/bin/python benchmarks/bench_projection.py --nx 20,40 --steps 5

Plain standard library; one core (``NUMBA_NUM_THREADS=1``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from reports import event_seconds, provenance

GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")
EVENTS = ("gsph.pressure.solve", "gsph.pressure.boundary", "gsph.nodal", "gsph.neighbors",
          "KSPSolve", "PCSetUp")


def run(nx: int, steps: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="gsph_projection_") as tmp:
        out = os.path.join(tmp, "out")
        cmd = [GSPH, "-gsph_case", "dam_break", "-gsph_scheme", "projection",
               "-gsph_dam_break_nx", str(nx), "-ts_max_steps", str(steps),
               "-gsph_output_dir", out, "-gsph_monitor_every", "-1", "-gsph_png", "0",
               "-gsph_dam_break_output_every", "1e9", "-log_view"]
        p = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                           env=dict(os.environ, NUMBA_NUM_THREADS="1"))
        if p.returncode != 0:
            raise SystemExit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
        s = json.load(open(os.path.join(out, "summary.json")))
    return {"nx": nx, "particles": s["n_fluid"], "steps": s["steps"],
            "seconds": s["wall_seconds"], "iterations": s["pressure_ksp_iterations_mean"],
            "events": event_seconds(p.stdout, EVENTS)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nx", default="71,141,283", help="comma list of column resolutions")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--json", help="write the records here")
    a = ap.parse_args(argv)
    recs = [run(int(n), a.steps) for n in a.nx.split(",")]
    print(f"the projection's dam break, {a.steps} steps from rest, one core")
    print(f"{'nx':>4} {'particles':>9} {'s/step':>8} {'us/particle-step':>16} "
          f"{'solve %':>8} {'boundary %':>10} {'KSP its':>8}")
    for r in recs:
        per = r["seconds"] / r["steps"]
        ev = r["events"]
        print(f"{r['nx']:>4} {r['particles']:>9} {per:>8.3f} "
              f"{1e6 * per / r['particles']:>16.2f} "
              f"{100 * ev.get('gsph.pressure.solve', 0.0) / r['seconds']:>8.1f} "
              f"{100 * ev.get('gsph.pressure.boundary', 0.0) / r['seconds']:>10.1f} "
              f"{r['iterations']:>8.1f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({**provenance(), "results": recs}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
