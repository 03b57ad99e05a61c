"""gsph beside PySPH on the same machine: the dam break and the elliptical drop.

What it does
------------
1. Makes sure PySPH 1.0b2 is installed in its own virtual environment
   (``--pysph-venv``, default ``.venv-pysph`` in the repository root): created
   with ``python3 -m venv`` and ``pip install pysph==1.0b2`` the first time,
   reused afterwards (the time it took is printed).
2. Runs, alternating the two codes, ``--repeat`` times each:

   - PySPH ``dam_break_2d`` (WCSPH, Wendland quintic, PEC; 3938 particles) to
     ``--tf-dam`` (default 0.9 s: its default crashes near 0.94 s, its issue
     #384) against gsph's ``dam_break`` with the same column (a = 1 m, so the
     same 1 m x 2 m column, 2 m/s scale and 0.9 s) at ``nx = 34`` (3945
     particles, the nearest count), lumped mass, nodal quadrature, Shepard
     functions (linear MLS does not finish the dam break yet, docs/known-problems.md);
   - PySPH ``elliptical_drop`` (5025 particles) to ``--tf-drop`` (0.0076 s)
     against gsph's ``elliptical_drop`` at dx = 0.025 (5024 particles),
     lumped mass, MLS, and for both the semi-major-axis error against the
     exact ODE (``cases.elliptical_drop.exact_semi_major_axis``).

   Each run goes under ``/usr/bin/time -v`` (peak RSS).  particle-steps/s =
   (fluid + wall particles) x time steps / solver wall seconds: PySPH's
   "Run took" (its ``cpu_time``) and steps (``Integrator.stage1`` calls of
   its profile); gsph's ``wall_seconds`` and ``steps`` of summary.json.
   Start-up and JIT compilation are outside both loops.  gsph's numba kernels
   are compiled on first use and cached on disk: the script reports the
   compilation separately (two tiny runs with an empty cache against the
   same with the cache filled), then warms the project's own cache.
3. Prints one table (code, case, particles, steps, wall s, particle-steps/s,
   peak RSS MiB, B/particle, semi-major-axis error) and the gsph/PySPH
   ratios, and gsph's time per phase from ``-log_view`` for its runs.

``--tiny`` runs both codes at a toy size and short time (a smoke test);
``--no-pysph`` runs gsph alone (no network, no PySPH).

    .venv/bin/python benchmarks/compare_pysph.py            # the real comparison
    .venv/bin/python benchmarks/compare_pysph.py --tiny --no-pysph
"""
from __future__ import annotations

import argparse
import csv
import glob
import json
import os
import re
import subprocess
import sys
import tempfile
import time

from logview import PHASES, event_seconds

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")
TIME = "/usr/bin/time"
PYSPH_VERSION = "1.0b2"
def _env():
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def peak_rss_mb(stderr: str) -> float:
    m = re.search(r"Maximum resident set size \(kbytes\):\s*(\d+)", stderr)
    return int(m.group(1)) / 1024.0 if m else float("nan")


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


# ------------------------------------------------------------------- PySPH
def run_pysph(py: str, example: str, tf: float, work: str) -> dict:
    out = os.path.join(work, f"pysph_{example}")
    # the drop keeps its first and last output (for its semi-major axis); the
    # dam break writes none (its post-processing would need matplotlib)
    keep = (["--pfreq", "1000000000"] if example == "elliptical_drop"
            else ["--disable-output"])
    cmd = [TIME, "-v", py, "-m", f"pysph.examples.{example}", "--tf", repr(tf),
           "-d", out, *keep]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=work)
    total = time.perf_counter() - t0
    rec = {"code": "PySPH", "case": example, "command": " ".join(cmd[2:]),
           "status": "ok" if proc.returncode == 0 else f"exit {proc.returncode}",
           "peak_rss_mb": peak_rss_mb(proc.stderr), "process_seconds": total}
    # "No of particles:" then one "  name: count" line per array (and a
    # "Total:" line when there are several)
    block = proc.stdout.split("No of particles:")[-1].split("-----")[0]
    counts = [int(c) for name, c in re.findall(r"^\s*(\w+):\s*(\d+)", block, re.M)
              if name != "Total"]
    rec["particles"] = sum(counts)
    m = re.search(r"Run took:\s*([0-9.eE+-]+)", proc.stdout)
    rec["wall_seconds"] = float(m.group(1)) if m else float("nan")
    m = re.search(r"Setup took:\s*([0-9.eE+-]+)", proc.stdout)
    rec["setup_seconds"] = float(m.group(1)) if m else float("nan")
    rec["steps"] = 0
    prof = os.path.join(out, "profile_info.csv")
    if os.path.exists(prof):
        with open(prof) as f:
            for row in csv.DictReader(f):
                if row["function"] == "Integrator.stage1":
                    rec["steps"] = int(row["calls"])
    if example == "elliptical_drop" and proc.returncode == 0:
        # the semi-major axis of PySPH's last output (its own file format)
        code = ("import sys, numpy as np\n"
                "from pysph.solver.utils import load, get_files\n"
                "fs = get_files(sys.argv[1]); a0 = load(fs[0])['arrays']['fluid'];"
                " a1 = load(fs[-1])\n"
                "print(np.abs(a1['arrays']['fluid'].y).max() / np.abs(a0.y).max(),"
                " a1['solver_data']['t'])\n")
        q = subprocess.run([py, "-c", code, out], capture_output=True, text=True)
        if q.returncode == 0:
            b, t = map(float, q.stdout.split())
            rec["semi_major_axis"], rec["final_time"] = b, t
    if proc.returncode != 0:
        rec["message"] = (proc.stderr.strip().splitlines() or [""])[-1]
    return rec


# -------------------------------------------------------------------- gsph
def run_gsph(args: list[str], name: str, work: str, env: dict | None = None) -> dict:
    out = os.path.join(work, f"gsph_{name}")
    cmd = [TIME, "-v", GSPH, *args, "-gsph_output_dir", out, "-gsph_png", "0",
           "-gsph_monitor_every", "-1", "-log_view"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env or _env(), cwd=ROOT)
    total = time.perf_counter() - t0
    rec = {"code": "gsph", "case": name, "command": " ".join(["gsph", *args]),
           "status": "ok" if proc.returncode == 0 else f"exit {proc.returncode}",
           "peak_rss_mb": peak_rss_mb(proc.stderr), "process_seconds": total}
    summ = os.path.join(out, "summary.json")
    if proc.returncode == 0 and os.path.exists(summ):
        with open(summ) as f:
            s = json.load(f)
        rec.update(particles=s["n_fluid"] + s["n_wall"] + s.get("n_fixed", 0),
                   steps=s["steps"], wall_seconds=s["wall_seconds"],
                   final_time=s["final_time"])
        if "semi_major_axis" in s:
            rec["semi_major_axis"] = s["semi_major_axis"]
        rec["phases"] = {p: t for p, t in event_seconds(proc.stdout, PHASES).items()}
    else:
        rec["message"] = (proc.stderr.strip().splitlines() or [""])[-1]
    return rec


# ------------------------------------------------------------------- table
def finish(rec: dict) -> dict:
    ok = rec.get("status") == "ok" and rec.get("wall_seconds", 0) > 0
    rec["particle_steps_per_second"] = (rec["particles"] * rec["steps"] / rec["wall_seconds"]
                                        if ok else float("nan"))
    rec["bytes_per_particle"] = (rec["peak_rss_mb"] * 2 ** 20 / rec["particles"]
                                 if rec.get("particles") else float("nan"))
    if "semi_major_axis" in rec and rec.get("final_time"):
        sys.path.insert(0, ROOT)
        from cases.elliptical_drop import exact_semi_major_axis
        ex = exact_semi_major_axis(rec["final_time"])
        rec["semi_major_axis_error"] = abs(rec["semi_major_axis"] - ex) / ex
    return rec


def print_table(recs: list[dict]) -> None:
    head = ("code", "case", "particles", "steps", "wall s", "particle-steps/s",
            "peak RSS MiB", "B/particle", "semi-major err")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in recs:
        err = r.get("semi_major_axis_error")
        cells = (r["code"], r["case"], str(r.get("particles", "")), str(r.get("steps", "")),
                 f"{r.get('wall_seconds', float('nan')):.2f}",
                 f"{r['particle_steps_per_second']:.3g}", f"{r['peak_rss_mb']:.0f}",
                 f"{r['bytes_per_particle']:.0f}",
                 f"{100 * err:.3f} %" if err is not None else "")
        if r["status"] != "ok":
            cells = cells[:2] + (f"FAILED: {r['status']} {r.get('message', '')}",) + ("",) * 6
        print("| " + " | ".join(cells) + " |")


def ratios(recs: list[dict]) -> list[tuple[str, float]]:
    out = []
    for g, p in (("dam_break", "dam_break_2d"), ("elliptical_drop", "elliptical_drop")):
        def best(code, case):
            v = [r["particle_steps_per_second"] for r in recs
                 if r["code"] == code and r["case"] == case and r["status"] == "ok"]
            return max(v) if v else float("nan")
        den = best("PySPH", p)
        out.append((g, best("gsph", g) / den if den > 0 else float("nan")))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pysph-venv", default=os.path.join(ROOT, ".venv-pysph"))
    ap.add_argument("--tf-dam", type=float, default=0.9)
    ap.add_argument("--tf-drop", type=float, default=0.0076)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--tiny", action="store_true", help="toy sizes and times (smoke test)")
    ap.add_argument("--no-pysph", action="store_true", help="run gsph only")
    ap.add_argument("--json", help="write the records to this file")
    ap.add_argument("--no-jit-timing", action="store_true",
                    help="skip the two runs with an empty numba cache that time the "
                         "first-run compilation (the smoke test's 20 s)")
    a = ap.parse_args(argv)
    tf_dam, tf_drop = (0.02, 0.0005) if a.tiny else (a.tf_dam, a.tf_drop)
    nx, drop_dx = (6, 0.2) if a.tiny else (34, 0.025)
    dam = ["-gsph_case", "dam_break", "-gsph_dam_break_a", "1.0", "-gsph_dam_break_nx",
           str(nx), "-gsph_shape", "shepard", "-ts_max_time", repr(tf_dam)]
    drop = ["-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", repr(drop_dx),
            "-ts_max_time", repr(tf_drop)]
    py = None
    if not a.no_pysph:
        py, secs = ensure_pysph(a.pysph_venv)
        print(f"PySPH {PYSPH_VERSION}: " + (f"installed in {secs:.0f} s" if secs else
                                          "already installed (reused)"), flush=True)
    recs: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="gsph-vs-pysph-") as work:
        # first-run JIT compile time: a tiny dam break and drop with an empty
        # numba cache, then again with the cache just filled (the difference
        # is the compilation every later run is spared)
        tiny = [["-gsph_case", "dam_break", "-gsph_dam_break_nx", "4", "-ts_max_steps", "2"],
                ["-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.25",
                 "-ts_max_steps", "2"]]
        if not a.no_jit_timing:
            env = dict(_env(), NUMBA_CACHE_DIR=os.path.join(work, "numba-cache"))
            cold = sum(run_gsph(t, f"cold{i}", work, env)["process_seconds"]
                       for i, t in enumerate(tiny))
            warm = sum(run_gsph(t, f"warm{i}", work, env)["process_seconds"]
                       for i, t in enumerate(tiny))
            print(f"gsph first-run JIT compilation: {cold - warm:.1f} s (tiny runs with "
                  f"an empty numba cache {cold:.1f} s, with it filled {warm:.1f} s; the "
                  f"project's cache is reused by the runs below)", flush=True)
        r = run_gsph(tiny[0], "warmup", work)
        print(f"gsph warm-up with the project's cache: {r['process_seconds']:.1f} s, "
              f"{r['status']}", flush=True)
        for k in range(a.repeat):
            for code, case in (("gsph", "dam_break"), ("PySPH", "dam_break_2d"),
                               ("gsph", "elliptical_drop"), ("PySPH", "elliptical_drop")):
                if code == "PySPH" and py is None:
                    continue
                if code == "gsph":
                    r = run_gsph(dam if case == "dam_break" else drop, case, work)
                else:
                    r = run_pysph(py, case, tf_dam if case == "dam_break_2d" else tf_drop, work)
                recs.append(finish(r))
                print(f"  {code} {case}: {r['status']}", flush=True)
    print()
    print_table(recs)
    print()
    for case, q in ratios(recs):
        print(f"gsph / PySPH particle-steps/s, {case}: {q:.2f}")
    for r in recs:
        if r["code"] == "gsph" and r.get("phases"):
            tot = sum(r["phases"].values()) or 1.0
            parts = ", ".join(f"{p[5:]} {100 * t / tot:.0f} %" for p, t in
                              sorted(r["phases"].items(), key=lambda kv: -kv[1]) if t > 0)
            print(f"gsph {r['case']} time by phase (-log_view): {parts}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"results": recs}, f, indent=2, default=str)
    return 0 if all(r["status"] == "ok" for r in recs) else 1


if __name__ == "__main__":
    sys.exit(main())
