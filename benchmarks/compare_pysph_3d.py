"""gsph beside PySPH on the same machine: time to solution of the 3D dam
break at a matched fluid particle count and end time.

What it does
------------
1. Installs PySPH 1.0b2 in its own virtual environment the first time
   (``--pysph-venv``, default ``.venv-pysph``), as ``compare_pysph.py`` does.
2. Warms both codes' caches (gsph's numba kernels, PySPH's compiled
   extensions) with short runs at a coarse spacing.
3. Runs, alternating the codes, ``--repeat`` times each, serially (one core
   each: ``OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1``, ``taskset -c --cpu`` where
   it exists): PySPH ``dam_break_3d`` (WCSPH, Wendland quintic, EPEC,
   adaptive step; the SPHERIC test 2: a 1.228 x 1 x 0.55 m column at the left
   end of a 3.22 x 1 x 1 m tank, an obstacle 0.16 x 0.4 x 0.161 m at x = 2.5 m;
   boundary and obstacle particles on the lattice at dx) to ``--tf`` (0.2 s),
   against gsph ``dam_break_3d`` with ``GEOMETRY`` (the same column in the
   same tank, its walls boundary particles at dx/3 on the faces) at
   ``-gsph_dam_break_3d_nx`` (``--nx``, 40: dx = a/40 = 0.0307 m, 23,040 fluid
   particles) to the same end time: once with gsph's defaults for the case
   and once with ``FAST_OPTIONS``.  PySPH's ``--dx`` is the one within 6 % of
   gsph's that gives it the fluid count closest to gsph's (``matched_dx``:
   0.0305 m, 23,040 at nx 40).
4. Time to solution: the wall seconds of the whole process, launch to the
   end time, each code with its default output on disk (PySPH: every 100
   steps, its ``pfreq``, and the last; gsph: every 0.02 s; PySPH's
   post-processing not run).  The table adds each code's loop seconds, CPU
   seconds and peak RSS (``/usr/bin/time -v``), both codes' fluid and total
   particle counts, the steps and the front (the largest fluid x) at the end.
5. Prints the table and the time-to-solution lines (each code's best
   repeat; ``FAILED`` with the reason where a code did not reach the end,
   ``n/a`` without PySPH), the same from CPU seconds.

gsph has no obstacle: the comparison is of cost at matched size and end
time, not of the same flow.  Up to 0.2 s the front stays short of the
obstacle (1.6 m against its face at 2.42 m), so the two flows differ by
their methods and walls only; the fronts are printed as a check.

``FAST_OPTIONS`` (``-gsph_shape shepard -gsph_delta 0 -gsph_shift 0
-gsph_cfl 0.7``) is the configuration that ``compare_pysph.py`` runs on the
2D dam break; ``--gsph-fast-options`` replaces it (an empty string: skip it).
``--tiny`` runs at a toy size and short time (a smoke test); ``--no-pysph``
runs gsph alone (no network, no PySPH; the speed-up lines say n/a).

    .venv/bin/python benchmarks/compare_pysph_3d.py --repeat 2   # the real comparison
    .venv/bin/python benchmarks/compare_pysph_3d.py --tiny --no-pysph
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import tempfile

import numpy as np

from compare_pysph import (LINE, PYSPH_VERSION, cores, ensure_pysph, fmt,
                           run_gsph, run_pysph_app, speedup, write_results)

A, HEIGHT, LENGTH, WIDTH, TANK_HEIGHT = 1.228, 0.55, 3.22, 1.0, 1.0
#: PySPH's dam_break_3d tank and column (pysph/examples/_db_geometry.py)
GEOMETRY = ["-gsph_dam_break_3d_a", repr(A), "-gsph_dam_break_3d_height", repr(HEIGHT),
            "-gsph_dam_break_3d_tank_length", repr(LENGTH),
            "-gsph_dam_break_3d_width", repr(WIDTH),
            "-gsph_dam_break_3d_tank_height", repr(TANK_HEIGHT)]
FAST_OPTIONS = ["-gsph_shape", "shepard", "-gsph_delta", "0", "-gsph_shift", "0",
                "-gsph_cfl", "0.7"]
CASE = "dam_break_3d"

# The counts PySPH prints per array, its steps, its front at the last output.
PYSPH_RESULT = """import json, sys
from pysph.solver.utils import get_files, load
d = load(get_files(sys.argv[1])[-1])
print(json.dumps({"final_time": d["solver_data"]["t"],
                  "x_front_final": float(d["arrays"]["fluid"].get("x").max())}))
"""


def pysph_fluid_count(dx: float) -> int:
    """PySPH's fluid particles at spacing dx: its lattice (np.mgrid from one
    layer outside the tank, nboundary_layers 1) inside its column's bounds."""
    e = 0.1 * dx
    x = np.mgrid[-dx:LENGTH + dx + e:dx]
    y = np.mgrid[-0.5 * WIDTH - dx:0.5 * WIDTH + dx + e:dx]
    z = np.mgrid[-dx:TANK_HEIGHT + dx + e:dx]
    return int(((x > 0) & (x <= A)).sum() * (np.abs(y) < 0.5 * WIDTH).sum()
               * ((z > 0) & (z <= HEIGHT)).sum())


def matched_dx(n_fluid: int, dx0: float) -> float:
    """The spacing within 6 % of dx0 that gives PySPH the fluid count closest
    to gsph's (its strict and closed bounds and gsph's whole layers differ by
    a layer: 5 % of the particles at the same dx), the nearest to dx0 of ties."""
    cands = dx0 * (1.0 + 0.001 * np.arange(-60, 61))
    return float(min(cands, key=lambda d: (abs(pysph_fluid_count(d) - n_fluid),
                                           abs(d - dx0))))


def run_pysph(py: str, dx: float, tf: float, work: str, cpu: int, tag: str = "") -> dict:
    out = os.path.join(work, f"pysph_{CASE}{tag}")
    args = ["--dx", repr(dx), "--tf", repr(tf), "-d", out]
    rec = run_pysph_app(py, CASE, "DamBreak3D", args, out, True, cpu, PYSPH_RESULT, work)
    rec["target_time"] = tf
    return rec


def gsph_run(args: list[str], name: str, work: str, cpu: int, tf: float) -> dict:
    """compare_pysph's gsph run, with the fluid count, the outputs and the
    front from its summary."""
    tag = name.replace(" ", "_")
    rec = run_gsph(args, tag, work, True, cpu, tf)
    rec["case"] = name
    out = os.path.join(work, f"gsph_{tag}")
    summ = os.path.join(out, "summary.json")
    if os.path.exists(summ):
        with open(summ) as f:
            s = json.load(f)
        rec.update(n_fluid=s["n_fluid"], x_front_final=s.get("x_front_final"))
    rec["outputs"] = len(glob.glob(os.path.join(out, "particles_*.h5")))
    return rec


def print_table(recs: list[dict]) -> None:
    head = ("code", "config", "fluid", "particles", "steps", "end s", "wall s", "loop s",
            "CPU s", "peak RSS MiB", "outputs", "front m")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in recs:
        cells = [r["code"], r["case"], str(r.get("n_fluid", "")), str(r.get("particles", "")),
                 str(r.get("steps", "")), fmt(r.get("final_time"), ".4g"),
                 fmt(r["process_seconds"], ".1f"), fmt(r.get("loop_seconds"), ".1f"),
                 fmt(r.get("cpu_seconds"), ".1f"), fmt(r["peak_rss_mb"], ".0f"),
                 str(r.get("outputs", "")), fmt(r.get("x_front_final"), ".3f")]
        if r["status"] != "ok":
            cells[6] = f"FAILED: {r['status']} {r.get('message', '')}"
        print("| " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pysph-venv", default=os.path.join(os.path.dirname(
        os.path.dirname(os.path.abspath(__file__))), ".venv-pysph"))
    ap.add_argument("--nx", type=int, default=40,
                    help="particles along the column's 1.228 m (both codes' dx = a/nx)")
    ap.add_argument("--tf", type=float, default=0.2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cpu", type=int, default=cores()[-1],
                    help="the core the runs are pinned to (default: the last)")
    ap.add_argument("--gsph-fast-options", default=" ".join(FAST_OPTIONS),
                    help="the second gsph configuration (default: %(default)s; '' skips it)")
    ap.add_argument("--tiny", action="store_true", help="toy size and time (smoke test)")
    ap.add_argument("--no-pysph", action="store_true", help="run gsph only")
    ap.add_argument("--json", help="write the records to this file")
    a = ap.parse_args(argv)
    nx, tf = (6, 0.01) if a.tiny else (a.nx, a.tf)
    dx = A / nx
    base = ["-gsph_case", CASE, *GEOMETRY, "-gsph_dam_break_3d_nx", str(nx),
            "-ts_max_time", repr(tf)]
    configs = {CASE: base}
    if a.gsph_fast_options.strip():
        configs[f"{CASE} fast"] = base + a.gsph_fast_options.split()
    py = None
    if not a.no_pysph:
        py, secs = ensure_pysph(a.pysph_venv)
        print(f"PySPH {PYSPH_VERSION}: " + (f"installed in {secs:.0f} s" if secs else
                                          "already installed (reused)"), flush=True)
    print(f"dx = {dx:.6g} m (nx {nx} along a = {A} m), end time {tf} s; gsph has no "
          f"obstacle (PySPH's stands at x = 2.5 m)", flush=True)
    recs: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="gsph-vs-pysph-3d-") as work:
        # one step at the real size: the numba cache warm, gsph's fluid count
        for name, args in configs.items():
            r = gsph_run(args + ["-ts_max_steps", "1"], "warmup", work, a.cpu, tf)
            print(f"gsph warm-up ({name}): {r['process_seconds']:.1f} s, {r['status']}",
                  flush=True)
        pdx = matched_dx(r.get("n_fluid", 0), dx)
        print(f"PySPH --dx {pdx:.6g}: {pysph_fluid_count(pdx)} fluid particles against "
              f"gsph's {r.get('n_fluid')} (at dx {dx:.6g}: {pysph_fluid_count(dx)})", flush=True)
        if py is not None:   # PySPH compiles the example once, then caches it
            r = run_pysph(py, A / 4, 1e-4, work, a.cpu, "_warmup")
            print(f"PySPH warm-up: {r['process_seconds']:.1f} s, {r['status']}", flush=True)
        for k in range(a.repeat):
            for name, args in configs.items():
                recs.append(gsph_run(args, name, work, a.cpu, tf))
                if py is not None and name == CASE:   # alternate with gsph's defaults
                    recs.append(run_pysph(py, pdx, tf, work, a.cpu))
            for r in recs[-len(configs) - (py is not None):]:
                print(f"  {k + 1}/{a.repeat} {r['code']} {r['case']}: {r['status']} "
                      f"{r['process_seconds']:.1f} s", flush=True)
    print()
    print_table(recs)
    print()
    for name in configs:
        print(LINE.format(name, speedup(recs, name, CASE, True, py is not None)))
    if py is not None:
        print("the same from CPU seconds (PySPH CPU s / gsph CPU s): " + ", ".join(
            f"{name} {speedup(recs, name, CASE, True, True, key='cpu_seconds')}"
            for name in configs))
    print("gsph has no obstacle: the times compare cost at matched size and end time, "
          "not the same flow")
    return write_results(recs, a.json)


if __name__ == "__main__":
    sys.exit(main())
