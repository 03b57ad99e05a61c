"""Throughput and memory of the 3D dam break, serial, at growing size.

What it measures
----------------
For each ``-gsph_dam_break_3d_nx`` of ``--sizes`` the installed ``gsph``
driver runs ``dam_break_3d`` (its defaults: linear MLS with the
stabilisers, lumped mass, the leapfrog) for ``--steps`` steps under
``/usr/bin/time -v`` in a temporary directory (no PNG), in a tank of
``--tank`` (length, height) column widths a: by default 4a x 2a, lower and
shorter than the case's 8a x 4a.  The case's walls are planes (no wall
particles); with ``--gsph-options "-gsph_wall_model particles"`` they are
the paper's wall particles at dx/3, 9 per dx^2 of wall: the case's tank has
720 nx^2 of them (208,000 beside 9,826 fluid particles at nx 17), 4a x 2a
216 nx^2.  The column is a x 2a x a (width a), 2 nx^3 fluid particles.

Reported per size: fluid and wall particles, the loop's wall seconds
(``wall_seconds`` of summary.json: set-up and compilation excluded),
fluid particle-steps per second, peak RSS, and the bytes per particle
(fluid + wall, and per fluid particle) of the peak RSS less that of a
tiny run (nx 3), the memory that grows with the problem.

Run: ``.venv/bin/python benchmarks/bench_dam_break_3d.py [--sizes 17,37,79]``
(nx 79: about 1M fluid particles; 1.35M wall particles with the particle walls).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from reports import elapsed_seconds, failure, peak_rss_mb

GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")


def run(nx: int, steps: int, tank, extra) -> dict:
    with tempfile.TemporaryDirectory() as out:
        cmd = ["/usr/bin/time", "-v", GSPH, "-gsph_case", "dam_break_3d",
               "-gsph_dam_break_3d_nx", str(nx), "-ts_max_steps", str(steps),
               "-gsph_dam_break_3d_tank_length", str(tank[0] * 0.05715),
               "-gsph_dam_break_3d_tank_height", str(tank[1] * 0.05715),
               "-gsph_output_dir", out, "-gsph_png", "0", "-gsph_monitor_every", "-1",
               "-gsph_output_every", "100", *extra]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        text = proc.stdout + proc.stderr
        if proc.returncode != 0:
            return {"nx": nx, "failed": failure(text)}
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
    return {"nx": nx, "fluid": s["n_fluid"], "wall": s["n_wall"], "steps": s["steps"],
            "loop_s": s["wall_seconds"], "elapsed_s": elapsed_seconds(text),
            "rss_mb": peak_rss_mb(text)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="17,37", help="nx values (17: ~10k, 37: ~100k, "
                    "79: ~1M fluid particles)")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--tank", default="4,2", help="tank length,height in column widths a")
    ap.add_argument("--gsph-options", default="", help="extra gsph options")
    args = ap.parse_args(argv)
    tank = [float(v) for v in args.tank.split(",")]
    extra = args.gsph_options.split()
    base = run(3, 2, tank, extra)           # fills the numba cache; the RSS baseline
    if "failed" in base:
        print(f"warm-up failed: {base['failed']}")
        return 1
    print(f"{'nx':>4} {'fluid':>9} {'wall':>9} {'steps':>5} {'loop s':>8} "
          f"{'fluid p-steps/s':>15} {'peak MiB':>9} {'dB/particle':>11} {'dB/fluid':>9}")
    bad = 0
    for nx in (int(v) for v in args.sizes.split(",")):
        r = run(nx, args.steps, tank, extra)
        if "failed" in r:
            print(f"{nx:>4} FAILED: {r['failed']}")
            bad = 1
            continue
        grow = (r["rss_mb"] - base["rss_mb"]) * 1024 ** 2
        print(f"{nx:>4} {r['fluid']:>9} {r['wall']:>9} {r['steps']:>5} {r['loop_s']:>8.2f} "
              f"{r['fluid'] * r['steps'] / r['loop_s']:>15.3g} {r['rss_mb']:>9.0f} "
              f"{grow / (r['fluid'] + r['wall']):>11.0f} {grow / r['fluid']:>9.0f}")
    return bad


if __name__ == "__main__":
    sys.exit(main())
