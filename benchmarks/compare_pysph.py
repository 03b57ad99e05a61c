"""gsph beside PySPH on the same machine: time to solution on the dam break
and the elliptical drop, with each code's error.

What it does
------------
1. Installs PySPH 1.0b2 in its own virtual environment the first time
   (``--pysph-venv``, default ``.venv-pysph``; ``python3 -m venv``, ``pip``).
2. Warms both codes' caches (gsph's numba kernels, PySPH's compiled
   extensions, serial and OpenMP); times gsph's first-run compilation apart.
3. Runs, alternating the codes, ``--repeat`` times each, serially (one core
   each: ``OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1``, ``taskset -c --cpu`` where
   it exists), then on every core (PySPH ``--openmp``, gsph under ``mpiexec
   -n <cores>``): PySPH ``dam_break_2d`` (WCSPH; 2278 fluid + 1660 boundary
   particles) to ``--tf-dam`` (0.9 s; it crashes near 0.94 s) against gsph's ``dam_break`` on the same problem (``DAM_GEOMETRY``:
   the 1 m x 2 m column in PySPH's 4 m x 4 m tank, the experiment's 4a) at
   the same spacing (``-gsph_dam_break_nx 34``: 2312 fluid + 1225 wall
   particles, gsph's wall one row at dx/3, PySPH's four at dx); PySPH
   ``elliptical_drop`` (5025 particles) to ``--tf-drop`` (0.0076 s) against
   gsph's at dx = 0.025 (5024).
4. Time to solution: the wall seconds of the whole process, launch to the
   end time with each code's default output on disk (PySPH's plotting
   post-processing not run).  The table adds each code's loop seconds, its
   CPU seconds and peak RSS (``/usr/bin/time -v``).  Errors: the dam break's
   front against Koshizuka & Oka (1996) (``cases/data``), the RMS over the
   data points within the run of ``(Z - Z_exp) / Z_exp``, Z = x_front / a at
   T = t sqrt(2 g / a), each code's front interpolated at the data's T; the
   drop's semi-major axis against the exact ODE.
5. Prints the table, the four time-to-solution lines (each code's best
   repeat; ``FAILED`` with the reason where a code did not reach the end,
   ``n/a`` without PySPH), the same from CPU seconds, the front errors and
   gsph's dam-break time per phase (``-log_view``).

gsph runs its defaults (linear MLS with delta-SPH and shifting; the dam
break with the leapfrog at CFL 0.5 and ``-gsph_mls_cond_max 8``, the drop with the leapfrog at 0.5).
``--fast-sets`` runs, beside them, the named faster set of the dam break,
the fastest run with an error under PySPH's (docs/benchmarks.md, "Beside
PySPH"): ``FAST_DAM`` (``-gsph_shape shepard -gsph_delta 0 -gsph_shift 0
-gsph_scheme leapfrog -gsph_cfl 0.7``), as the case ``dam_break_fast``;
``--gsph-drop-options`` and ``--gsph-dam-options`` add options to the
default runs.

``--tiny`` runs both codes at a toy size and short time (a smoke test);
``--no-pysph`` runs gsph alone (no network, no PySPH; the speed-up lines say
n/a).

    .venv/bin/python benchmarks/compare_pysph.py --repeat 2   # the real comparison
    .venv/bin/python benchmarks/compare_pysph.py --tiny --no-pysph
"""
from __future__ import annotations

import argparse
import csv
import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from reports import (PHASES, cpu_seconds, event_seconds, failure, peak_rss_mb,
                     provenance)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")
TIME = "/usr/bin/time"
PYSPH_VERSION = "1.0b2"
FRONT_DATA = os.path.join(ROOT, "cases", "data", "koshizuka_oka_1996_front.csv")
G = 9.81
#: PySPH's dam_break_2d: the 1 m x 2 m column in a 4 m x 4 m tank (the
#: experiment's 4a tank; gsph's own default is 8a)
DAM_GEOMETRY = ["-gsph_dam_break_a", "1.0", "-gsph_dam_break_tank_length", "4.0"]
FAST_DAM = ["-gsph_shape", "shepard", "-gsph_delta", "0", "-gsph_shift", "0",
               "-gsph_scheme", "leapfrog", "-gsph_cfl", "0.7"]
#: gsph's log events shown per phase (the stabilisers' pair passes included)
EVENTS = PHASES + ("gsph.regularisation", "gsph.halo", "gsph.migrate")
#: PySPH's example modules and application classes
PYSPH_APPS = {"dam_break_2d": "DamBreak2D", "elliptical_drop": "EllipticalDrop"}
LINE = "time-to-solution speed-up (PySPH wall s / gsph wall s), {}: {}"


def cores() -> list[int]:
    return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [0]


def mode_env(serial: bool) -> dict:
    """One thread each when serial; OpenMP on every core otherwise (gsph's
    ranks stay single-threaded)."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env["OMP_NUM_THREADS"] = "1" if serial else str(len(cores()))
    return env


def pin(serial: bool, cpu: int) -> list[str]:
    return ["taskset", "-c", str(cpu)] if serial and shutil.which("taskset") else []


def ensure_pysph(venv: str) -> tuple[str, float]:
    """The PySPH interpreter, installing it the first time; the seconds it took."""
    py = os.path.join(venv, "bin", "python")
    check = [py, "-c", f"import pysph, sys; sys.exit(pysph.__version__ != '{PYSPH_VERSION}')"]
    if os.path.exists(py) and subprocess.run(check, capture_output=True).returncode == 0:
        return py, 0.0
    t0 = time.perf_counter()
    subprocess.run(["/usr/bin/python3", "-m", "venv", venv], check=True)
    subprocess.run([py, "-m", "pip", "install", "-q", f"pysph=={PYSPH_VERSION}"], check=True)
    return py, time.perf_counter() - t0


# ------------------------------------------------------------------ errors
def reference_front() -> np.ndarray:
    """Koshizuka & Oka's (T, Z) rows (the file's comments name the source)."""
    with open(FRONT_DATA) as f:
        rows = [l for l in f if l.strip() and l[0] not in "#T"]
    return np.array([[float(v) for v in l.split(",")] for l in rows])


def front_error(t, x, a: float) -> float:
    """RMS of (Z - Z_exp) / Z_exp over the data points with T up to the
    run's last time, the run's front Z = x/a interpolated at their T."""
    ref = reference_front()
    T, Z = np.asarray(t) * np.sqrt(2.0 * G / a), np.asarray(x) / a
    m = ref[:, 0] <= T.max() + 1e-12
    d = (np.interp(ref[m, 0], T, Z) - ref[m, 1]) / ref[m, 1]
    return float(np.sqrt(np.mean(d ** 2)))


# ------------------------------------------------------------------- PySPH
PYSPH_RESULT = """import json, sys
import numpy as np
from pysph.solver.utils import get_files, iter_output
out, case = sys.argv[1], sys.argv[2]
fs = get_files(out)
if case == "dam_break_2d":   # the front: the largest fluid x (x = 0 at the left wall)
    tx = [(sd["t"], float(a.get("x").max())) for sd, a in iter_output(fs, "fluid")]
    print(json.dumps({"front_t": [t for t, _ in tx], "front_x": [x for _, x in tx],
                      "final_time": tx[-1][0]}))
else:                        # the semi-major axis, the first output's to the last's
    _, a0 = next(iter_output(fs[:1], "fluid"))
    sd, a1 = next(iter_output(fs[-1:], "fluid"))
    print(json.dumps({"semi_major_axis": float(np.abs(a1.y).max() / np.abs(a0.y).max()),
                      "final_time": sd["t"]}))
"""


def run_pysph_app(py: str, case: str, app_class: str, args: list[str], out: str,
                  serial: bool, cpu: int, result: str, work: str) -> dict:
    """PySPH's ``case`` example (class ``app_class``) with ``args`` into
    ``out`` under ``/usr/bin/time -v``: the record of the process (status,
    seconds, peak RSS, particles per array, steps, output files), then the
    result script ``result`` run on its output (its JSON added)."""
    shutil.rmtree(out, ignore_errors=True)
    app = f"from pysph.examples.{case} import {app_class} as A; A().run()"
    cmd = [TIME, "-v", *pin(serial, cpu), py, "-c", app, *args]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=work, env=mode_env(serial))
    total = time.perf_counter() - t0
    rec = {"code": "PySPH", "case": case, "serial": serial,
           "command": f"python -m pysph.examples.{case} " + " ".join(args),
           "status": "ok" if proc.returncode == 0 else f"exit {proc.returncode}",
           "peak_rss_mb": peak_rss_mb(proc.stderr), "process_seconds": total,
           "cpu_seconds": cpu_seconds(proc.stderr)}
    # "No of particles:" then one "  name: count" line per array (and a
    # "Total:" line when there are several)
    block = proc.stdout.split("No of particles:")[-1].split("-----")[0]
    counts = {n: int(c) for n, c in re.findall(r"^\s*(\w+):\s*(\d+)", block, re.M)}
    rec["n_fluid"] = counts.get("fluid", 0)
    rec["particles"] = sum(c for n, c in counts.items() if n != "Total")
    m = re.search(r"Run took:\s*([0-9.eE+-]+)", proc.stdout)
    rec["loop_seconds"] = float(m.group(1)) if m else float("nan")
    rec["outputs"] = len(glob.glob(os.path.join(out, "*_[0-9][0-9][0-9][0-9][0-9].*")))
    prof = os.path.join(out, "profile_info.csv")
    if os.path.exists(prof):
        with open(prof) as f:
            rec["steps"] = sum(int(row["calls"]) for row in csv.DictReader(f)
                               if row["function"] == "Integrator.stage1")
    if proc.returncode != 0:
        rec["message"] = failure(proc.stdout + proc.stderr)
        return rec
    q = subprocess.run([py, "-c", result, out, case], capture_output=True, text=True)
    if q.returncode == 0:
        rec.update(json.loads(q.stdout))
    else:
        rec["status"], rec["message"] = "no result", failure(q.stderr)
    return rec


def run_pysph(py: str, case: str, tf: float, work: str, serial: bool, cpu: int,
              tag: str = "") -> dict:
    # the drop keeps its first and last output (for its semi-major axis)
    keep = ["--pfreq", "1000000000"] if case == "elliptical_drop" else []
    out = os.path.join(work, f"pysph_{case}{tag}")
    args = ["--tf", repr(tf), "-d", out, *keep, *([] if serial else ["--openmp"])]
    rec = run_pysph_app(py, case, PYSPH_APPS[case], args, out, serial, cpu, PYSPH_RESULT,
                        work)
    rec["target_time"] = tf
    if "front_t" in rec:
        rec["front_error"] = front_error(rec.pop("front_t"), rec.pop("front_x"), 1.0)
    return rec


# -------------------------------------------------------------------- gsph
def run_gsph(args: list[str], name: str, work: str, serial: bool = True, cpu: int = 0,
             target: float | None = None, env: dict | None = None) -> dict:
    out = os.path.join(work, f"gsph_{name}")
    shutil.rmtree(out, ignore_errors=True)
    ranks = [] if serial else ["mpiexec", "-n", str(len(cores()))]
    cmd = [TIME, "-v", *pin(serial, cpu), *ranks, GSPH, *args, "-gsph_output_dir", out,
           "-gsph_png", "0", "-gsph_monitor_every", "-1", "-log_view"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                          env=env or mode_env(serial))
    total = time.perf_counter() - t0
    rec = {"code": "gsph", "case": name, "serial": serial, "target_time": target,
           "command": " ".join([*ranks, "gsph", *args]),
           "status": "ok" if proc.returncode == 0 else f"exit {proc.returncode}",
           "peak_rss_mb": peak_rss_mb(proc.stderr), "process_seconds": total,
           "cpu_seconds": cpu_seconds(proc.stderr)}
    summ = os.path.join(out, "summary.json")
    if proc.returncode == 0 and os.path.exists(summ):
        with open(summ) as f:
            s = json.load(f)
        rec.update(particles=s["n_fluid"] + s["n_wall"] + s.get("n_fixed", 0),
                   steps=s["steps"], loop_seconds=s["wall_seconds"],
                   final_time=s["final_time"])
        if "semi_major_axis" in s:
            rec["semi_major_axis"] = s["semi_major_axis"]
        rec["phases"] = event_seconds(proc.stdout, EVENTS)
    else:
        rec["message"] = failure(proc.stdout + proc.stderr)
    front = os.path.join(out, "front.csv")
    if os.path.exists(front) and "-gsph_dam_break_a" in args:   # also for a run
        f = np.genfromtxt(front, delimiter=",", names=True)        # that stopped
        a = float(args[args.index("-gsph_dam_break_a") + 1])
        rec["front_error"] = front_error(f["t"], f["x_front"], a)
        rec.setdefault("final_time", float(f["t"][-1]))
    return rec


# ------------------------------------------------------------------- table
def finish(rec: dict) -> dict:
    if "semi_major_axis" in rec and rec.get("final_time"):
        sys.path.insert(0, ROOT)
        from cases.elliptical_drop import exact_semi_major_axis
        ex = exact_semi_major_axis(rec["final_time"])
        rec["semi_major_axis_error"] = abs(rec["semi_major_axis"] - ex) / ex
    return rec


def fmt(v, spec: str, scale: float = 1.0, unit: str = "") -> str:
    return f"{scale * v:{spec}}{unit}" if isinstance(v, (int, float)) and np.isfinite(v) else ""


def print_table(recs: list[dict]) -> None:
    head = ("code", "case", "cores", "particles", "steps", "end s", "wall s",
            "loop s", "CPU s", "peak RSS MiB", "front err", "semi-major err")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in recs:
        cells = [r["code"], r["case"], "1" if r["serial"] else f"all ({len(cores())})",
                 str(r.get("particles", "")), str(r.get("steps", "")),
                 fmt(r.get("final_time"), ".4g"), fmt(r["process_seconds"], ".1f"),
                 fmt(r.get("loop_seconds"), ".1f"), fmt(r.get("cpu_seconds"), ".1f"),
                 fmt(r["peak_rss_mb"], ".0f"),
                 fmt(r.get("front_error"), ".1f", 100, " %"),
                 fmt(r.get("semi_major_axis_error"), ".3f", 100, " %")]
        if r["status"] != "ok":
            cells[6] = f"FAILED: {r['status']} {r.get('message', '')}"
        print("| " + " | ".join(cells) + " |")


def speedup(recs: list[dict], gcase: str, pcase: str, serial: bool, pysph: bool,
            key: str = "process_seconds") -> str:
    """Best PySPH time over best gsph time, each over its repeats that reached the end."""
    def runs(code, case):
        return [r for r in recs if r["code"] == code and r["case"] == case
                and r["serial"] == serial]
    g, p = runs("gsph", gcase), runs("PySPH", pcase)
    gok, pok = ([r[key] for r in rs if r["status"] == "ok"] for rs in (g, p))
    if not g:
        return "n/a (gsph not run)"
    if not gok:
        return f"FAILED (gsph: {g[-1]['status']}, {g[-1].get('message', '')})"
    if not pysph:
        return f"n/a (PySPH not run; gsph {min(gok):.1f} s)"
    if not pok:
        return f"FAILED (PySPH: {p[-1]['status']}, {p[-1].get('message', '')})"
    return f"{min(pok) / min(gok):.2f}"


def phase_line(r: dict) -> str:
    """ms per step and share of the loop seconds of each event; "other" is
    the loop's time outside them (the TS, the cases' per-step work, waits)."""
    ph = {k[5:]: v for k, v in r.get("phases", {}).items() if v > 0}
    ph["other"] = max(r["loop_seconds"] - sum(ph.values()), 0.0)
    steps = max(r.get("steps", 1), 1)
    return ", ".join(f"{p} {1e3 * t / steps:.2f} ms ({100 * t / r['loop_seconds']:.0f} %)"
                     for p, t in sorted(ph.items(), key=lambda kv: -kv[1]))


def write_results(recs: list[dict], json_path: str | None) -> int:
    """Write the records to ``json_path`` if given; the exit status: 0 when
    every run ended ok (both comparisons end so)."""
    if json_path:
        with open(json_path, "w") as f:
            json.dump({**provenance(), "results": recs}, f, indent=2, default=str)
    return 0 if all(r["status"] == "ok" for r in recs) else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pysph-venv", default=os.path.join(ROOT, ".venv-pysph"))
    ap.add_argument("--tf-dam", type=float, default=0.9)
    ap.add_argument("--tf-drop", type=float, default=0.0076)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cpu", type=int, default=cores()[-1],
                    help="the core the serial runs are pinned to (default: the last)")
    ap.add_argument("--gsph-dam-options", default="",
                    help="gsph options of the dam break beyond its size and end "
                         "(default: none, gsph's defaults)")
    ap.add_argument("--gsph-drop-options", default="",
                    help="gsph options of the drop beyond its size and end "
                         "(default: none, gsph's defaults)")
    ap.add_argument("--fast-sets", action="store_true",
                    help="also run the dam break's named faster set: "
                         f"{' '.join(FAST_DAM)}")
    ap.add_argument("--serial-only", action="store_true", help="skip the all-cores pair")
    ap.add_argument("--tiny", action="store_true", help="toy sizes and times (smoke test)")
    ap.add_argument("--no-pysph", action="store_true", help="run gsph only")
    ap.add_argument("--json", help="write the records to this file")
    ap.add_argument("--no-jit-timing", action="store_true",
                    help="skip the two runs with an empty numba cache that time the "
                         "first-run compilation (the smoke test's 20 s)")
    a = ap.parse_args(argv)
    tf_dam, tf_drop = (0.02, 0.0005) if a.tiny else (a.tf_dam, a.tf_drop)
    nx, drop_dx = (6, 0.2) if a.tiny else (34, 0.025)
    dam = ["-gsph_case", "dam_break", *DAM_GEOMETRY, "-gsph_dam_break_nx", str(nx),
           "-ts_max_time", repr(tf_dam), *a.gsph_dam_options.split()]
    drop = ["-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", repr(drop_dx),
            "-ts_max_time", repr(tf_drop), *a.gsph_drop_options.split()]
    gsph_runs = {"dam_break": dam, "elliptical_drop": drop}
    if a.fast_sets:
        gsph_runs.update(dam_break_fast=dam + FAST_DAM)
    pairs = [(g, "dam_break_2d" if g.startswith("dam") else "elliptical_drop")
             for g in gsph_runs]
    py = None
    if not a.no_pysph:
        py, secs = ensure_pysph(a.pysph_venv)
        print(f"PySPH {PYSPH_VERSION}: " + (f"installed in {secs:.0f} s" if secs else
                                          "already installed (reused)"), flush=True)
    modes = [True] if a.serial_only else [True, False]
    recs: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="gsph-vs-pysph-") as work:
        # first-run JIT compile time: a tiny dam break and drop with an empty
        # numba cache, then again with the cache just filled (the difference
        # is the compilation every later run is spared)
        tiny = [["-gsph_case", "dam_break", "-gsph_dam_break_nx", "4", "-ts_max_steps", "2"],
                ["-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.25",
                 "-ts_max_steps", "2"]]
        if not a.no_jit_timing:
            env = dict(mode_env(True), NUMBA_CACHE_DIR=os.path.join(work, "numba-cache"))
            cold = sum(run_gsph(t, f"cold{i}", work, env=env)["process_seconds"]
                       for i, t in enumerate(tiny))
            warm = sum(run_gsph(t, f"warm{i}", work, env=env)["process_seconds"]
                       for i, t in enumerate(tiny))
            print(f"gsph first-run JIT compilation: {cold - warm:.1f} s (tiny runs with "
                  f"an empty numba cache {cold:.1f} s, with it filled {warm:.1f} s; the "
                  f"project's cache is reused by the runs below)", flush=True)
        r = run_gsph(tiny[0] + a.gsph_dam_options.split(), "warmup", work)
        print(f"gsph warm-up with the project's cache: {r['process_seconds']:.1f} s, "
              f"{r['status']}", flush=True)
        if py is not None:   # PySPH compiles each example once per mode, then caches it
            for serial in modes:
                t0 = time.perf_counter()
                st = [run_pysph(py, c, 1e-4, work, serial, a.cpu, "_warmup")["status"]
                      for c in PYSPH_APPS]
                print(f"PySPH warm-up ({'serial' if serial else 'OpenMP'}): "
                      f"{time.perf_counter() - t0:.1f} s, {', '.join(st)}", flush=True)
        for serial in modes:
            for k in range(a.repeat):
                order = [("gsph", "dam_break"), ("PySPH", "dam_break_2d"),
                         ("gsph", "elliptical_drop"), ("PySPH", "elliptical_drop")]
                order += [("gsph", g) for g in gsph_runs if g.endswith("_fast")]
                for code, case in order:
                    if code == "PySPH" and py is None:
                        continue
                    if code == "gsph":
                        dm = case.startswith("dam_break")
                        r = run_gsph(gsph_runs[case], case, work, serial, a.cpu,
                                     tf_dam if dm else tf_drop)
                    else:
                        r = run_pysph(py, case, tf_dam if case == "dam_break_2d" else tf_drop,
                                      work, serial, a.cpu)
                    recs.append(finish(r))
                    print(f"  {code} {case} {'serial' if serial else 'all cores'}: "
                          f"{r['status']} {r['process_seconds']:.1f} s", flush=True)
    print()
    print_table(recs)
    print()
    for serial in modes:
        for g, p in pairs:
            label = g if serial else f"{g} all cores"
            print(LINE.format(label, speedup(recs, g, p, serial, py is not None)))
    if py is not None:   # a cross-check that the other jobs on the cores do not inflate
        parts = []
        for serial in modes:
            for g, p in pairs:
                q = speedup(recs, g, p, serial, True, key="cpu_seconds")
                parts.append(f"{g}{'' if serial else ' all cores'} {q}")
        print("the same from CPU seconds (PySPH CPU s / gsph CPU s): " + ", ".join(parts))
    print()
    for serial in modes:
        errs = {f"{code} {case}": [r["front_error"] for r in recs if r["code"] == code and
                                   r["case"] == case and r["serial"] == serial
                                   and "front_error" in r]
                for code, case in (("gsph", "dam_break"), ("gsph", "dam_break_fast"),
                                   ("PySPH", "dam_break_2d"))}
        print(f"front error against Koshizuka & Oka, RMS of (Z - Z_exp)/Z_exp "
              f"({'serial' if serial else 'all cores'}): " + ", ".join(
                  f"{c} {100 * min(v):.1f} %" for c, v in errs.items() if v))
    for r in recs:
        if r["code"] == "gsph" and r.get("phases") and r["case"].startswith("dam_break"):
            print(f"gsph {r['case']} {'serial' if r['serial'] else 'all cores'} "
                  f"time per step by phase (-log_view): {phase_line(r)}")
    return write_results(recs, a.json)


if __name__ == "__main__":
    sys.exit(main())
