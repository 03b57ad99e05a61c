"""Dam-break (and elliptical-drop) throughput and memory benchmark for the
``gsph`` driver.

What it measures
----------------
For each named configuration (a dam-break column resolution ``nx`` times a
mass treatment, ``lumped`` or ``consistent``) the installed ``gsph`` driver
is run as a subprocess under ``/usr/bin/time -v`` for a fixed number of
time steps (``-ts_max_steps``) into a temporary output directory, once or
``--repeat`` times (the run with the fastest loop is reported: on a shared
machine the slower ones measure the neighbours; the repeats go round all
configurations in turn).  The figures reported per
configuration are:

- particles: fluid + wall particles (from ``summary.json``);
- steps, wall seconds: the steps taken and the wall time of the
  time-stepping loop only (``wall_seconds`` in ``summary.json``: start-up,
  set-up and the initial frame are excluded);
- particle-steps/s: (fluid + wall) x steps / wall seconds;
- peak RSS MiB: "Maximum resident set size" reported by ``/usr/bin/time -v``
  for the whole process (Python, PETSc and numba included);
- B/particle: peak RSS bytes / particles.  At these sizes this is dominated
  by the fixed cost of the interpreter and libraries, so the column
  dB/particle gives (peak RSS - peak RSS of the tiny warm-up run with the
  same mass treatment) / particles, the memory that grows with the problem;
- mean KSP iterations: mean consistent-mass KSP iterations per velocity
  component (both solves of the factored solver; 0 for lumped mass).

After the table it prints, for each size, the consistent/lumped ratio of the
cost per step (wall seconds / steps) and, over the lumped runs, the log-log
slope of cost per step against particle count (1 = linear scaling), and
against the fluid particles alone (the walls' share shrinks from 29 % at
10k to 8 % at 161k, and a wall particle costs far less than a fluid one).

A configuration whose run fails (non-zero exit status, e.g. the consistent
mass KSP not converging) is reported as FAILED with the driver's message;
the remaining configurations still run, and the script exits with status 1.

Default configurations: ``nx`` = 60 and 130, each with lumped and
consistent mass and gsph's default cubic spline (``mass:kernel`` specs
select another kernel, e.g. ``--masses lumped,consistent:wendland2``).
The dam-break case has 2 nx^2 fluid particles and 48 nx + 1 wall particles
(default tank 8a x 4a), so these give 10,081 and 40,041 particles (about 10k
and 40k).  Both mass treatments run 100 steps by default
(``--steps-lumped``, ``--steps-consistent``); the consistent mass uses
gsph's default solver (``-gsph_mass_solver polynomial``, at the lumped time
step; the ratio per simulated second is printed beside the ratio per step,
which differ for a solver with a step of its own, such as ``iterated``).

``--case elliptical_drop`` runs the elliptical drop instead (no walls: every
particle is a fluid particle, so the slope against all particles measures
the cost per particle without the walls' shrinking share); its sizes are the
particles across the diameter, ``-gsph_elliptical_drop_dx`` = 2/size: 113,
226 and 452 give 10,029, 40,128 and 160,480 particles.

Numba compiles its kernels on first use and caches them on disk; the first
process after a fresh install would otherwise pay that cost.  Before
measuring, two warm-up runs per mass treatment at nx = 4 (the drop: 16) for
2 steps fill the cache; the second gives the baseline RSS for dB/particle.
The loop time in ``summary.json`` excludes compilation of kernels that are
already cached.

Run (from the repository root, after ``make install``)::

    .venv/bin/python benchmarks/bench_dam_break.py
    .venv/bin/python benchmarks/bench_dam_break.py --sizes 60 --masses lumped \\
        --steps-lumped 200 --json out/bench.json
    .venv/bin/python benchmarks/bench_dam_break.py --case elliptical_drop \\
        --sizes 113,226,452 --masses lumped --repeat 3

After the table it prints each run's time per step by phase, from
gsph's PETSc log events (``-log_view``): neighbour search, shape functions,
forces (with the stresses), walls, rates, mass assembly, mass solve (KSP),
integration, output.  With nodal quadrature gsph computes the shape
functions, stresses, forces and rates in one pass (``gsph.nodal``); run with
``--gsph-options "-gsph_fused 0"`` for those four apart (``make bench`` does
so once at 10k).

Plain standard library; the ``gsph`` executable is the one next to the
Python interpreter running this script.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time

from reports import PHASES, elapsed_seconds, event_seconds, failure, peak_rss_mb, provenance

GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")
TIME = "/usr/bin/time"
# 10,081 and 40,041 particles; the drop 10,029 and 40,128
DEFAULT_SIZES = {"dam_break": (60, 130), "elliptical_drop": (113, 226)}
MASSES = ("lumped", "consistent", "physical")
KERNELS = ("cubic", "cubic_tensor", "wendland2")


def split_spec(spec: str) -> tuple[str, str | None]:
    """A configuration spec is ``mass`` or ``mass:kernel``."""
    mass, _, kernel = spec.partition(":")
    return mass, (kernel or None)
WARMUP_STEPS = 2
CASES = ("dam_break", "elliptical_drop")
# the tiny warm-up size per case (the drop needs a few particles across its
# kernel support to have shape functions)
WARMUP_SIZE = {"dam_break": 4, "elliptical_drop": 16}


def expected_particles(nx: int, case: str = "dam_break") -> int:
    """Particles of size ``nx``: for the dam break, fluid + wall particles
    of the default tank (2 nx^2 + 48 nx + 1); for the elliptical drop, the
    lattice points of spacing 2/nx inside the unit circle (as the case
    builds them: ``nx`` particles across the diameter)."""
    if case == "dam_break":
        return 2 * nx * nx + 48 * nx + 1
    dx = 2.0 / nx
    xs = [-1.0 + (i + 0.5) * dx for i in range(nx)]
    sq = [x * x for x in xs]
    return sum(1 for a in sq for b in sq if a + b <= 1.0)


def config_name(nx: int, mass: str, case: str = "dam_break") -> str:
    n = expected_particles(nx, case)
    label = (f"{n / 1000:.0f}k" if n >= 10000 else
             f"{n / 1000:.1f}k" if n >= 1000 else str(n))
    return f"{case}-{label}-{mass.replace(':', '-')}"


def gsph_command(nx: int, spec: str, steps: int, out_dir: str,
                 extra: list[str], case: str = "dam_break") -> list[str]:
    mass, kernel = split_spec(spec)
    kern = ["-gsph_kernel", kernel] if kernel else []
    size = (["-gsph_dam_break_nx", str(nx)] if case == "dam_break" else
            ["-gsph_elliptical_drop_dx", repr(2.0 / nx)])
    return [GSPH, "-gsph_case", case, *size,
            "-gsph_mass", mass, *kern, "-gsph_output_dir", out_dir,
            "-ts_max_steps", str(steps), "-gsph_monitor_every", "-1",
            "-gsph_png", "0", f"-gsph_{case}_output_every", "1e9", "-log_view",
            *extra]


def run_one(nx: int, mass: str, steps: int, extra: list[str],
            timeout: float, case: str = "dam_break") -> dict:
    """Run ``gsph`` once; returns a result record (``status`` ok/failed)."""
    rec = {"config": config_name(nx, mass, case), "case": case, "nx": nx,
           "mass": mass, "steps_requested": steps}
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    with tempfile.TemporaryDirectory(prefix="gsph_bench_") as tmp:
        out_dir = os.path.join(tmp, "out")
        cmd = gsph_command(nx, mass, steps, out_dir, extra, case)
        rec["command"] = " ".join(shlex.quote(c) for c in
                                  ["gsph"] + cmd[1:]).replace(out_dir, "<tmp>")
        time_file = os.path.join(tmp, "time.txt")
        use_time = os.access(TIME, os.X_OK)
        full = [TIME, "-v", "-o", time_file, *cmd] if use_time else cmd
        t0 = time.perf_counter()
        try:
            proc = subprocess.Popen(full, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True, env=env)
        except OSError as exc:
            rec.update(status="failed", returncode=None, error=str(exc))
            return rec
        try:
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
            rec.update(status="failed", returncode=None,
                       error=f"timed out after {timeout:g} s")
            return rec
        rec["returncode"] = proc.returncode
        rec["process_seconds"] = time.perf_counter() - t0
        if use_time and os.path.exists(time_file):
            with open(time_file) as f:
                report = f.read()
            for key, value in (("peak_rss_mb", peak_rss_mb(report)),
                               ("process_seconds", elapsed_seconds(report))):
                if value == value:          # not NaN: the report has it
                    rec[key] = value
        summary_path = os.path.join(out_dir, "summary.json")
        if proc.returncode != 0 or not os.path.exists(summary_path):
            rec["status"] = "failed"
            rec["error"] = failure(stderr + "\n" + stdout) or f"exit status {proc.returncode}"
            return rec
        with open(summary_path) as f:
            s = json.load(f)
    rec["phases"] = event_seconds(stdout, PHASES)
    n = int(s["n_fluid"]) + int(s["n_wall"])
    steps_done = int(s["steps"])
    wall = float(s["wall_seconds"])
    rec.update(status="ok", n_fluid=int(s["n_fluid"]), n_wall=int(s["n_wall"]),
               particles=n, steps=steps_done, wall_seconds=wall,
               seconds_per_step=wall / steps_done if steps_done else float("nan"),
               particle_steps_per_second=float(s["particle_steps_per_second"]),
               rhs_evaluations=int(s.get("rhs_evaluations", 0)),
               mass_ksp_iterations_mean=float(s.get("mass_ksp_iterations_mean", 0.0)),
               final_time=float(s.get("final_time", 0.0)),
               summary_max_rss_mb=float(s.get("max_rss_mb", 0.0)))
    if "peak_rss_mb" not in rec:            # no /usr/bin/time: the driver's own figure
        rec["peak_rss_mb"] = rec["summary_max_rss_mb"]
    rec["bytes_per_particle"] = rec["peak_rss_mb"] * 1048576.0 / n
    return rec


def print_phases(records: list[dict]) -> None:
    """Milliseconds per step in each phase (PETSc -log_view events) of the
    runs that finished."""
    ok = [r for r in records if r["status"] == "ok" and r.get("phases")]
    if not ok:
        return
    cols = [p for p in PHASES if any(r["phases"].get(p) for r in ok)]
    print("time per step by phase, ms (-log_view events; gsph.forces includes the stresses, "
          "gsph.nodal is shape functions + stresses + forces + rates in one pass)")
    print(f"{'config':<36}" + "".join(f"{c.replace('gsph.', ''):>14}" for c in cols))
    for r in ok:
        steps = r["steps"] or 1
        print(f"{r['config']:<36}" + "".join(
            f"{1e3 * r['phases'].get(c, 0.0) / steps:>14.2f}" for c in cols))


def loglog_slope(xs: list[float], ys: list[float]) -> float:
    """Least-squares slope of log y against log x."""
    lx = [math.log(x) for x in xs]
    ly = [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    sxx = sum((a - mx) ** 2 for a in lx)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sxx if sxx else float("nan")


def _fmt(v, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def print_table(records: list[dict]) -> None:
    cols = [("config", 36, "s"), ("particles", 10, ","), ("steps", 6, "d"),
            ("wall s", 9, ".3f"), ("particle-steps/s", 17, ".4g"),
            ("peak RSS MiB", 13, ".1f"), ("B/particle", 11, ".0f"),
            ("dB/particle", 12, ".0f"), ("mean KSP its", 13, ".1f")]
    keys = ["config", "particles", "steps", "wall_seconds",
            "particle_steps_per_second", "peak_rss_mb", "bytes_per_particle",
            "marginal_bytes_per_particle", "mass_ksp_iterations_mean"]
    head = " ".join(f"{c:<{w}}" if i == 0 else f"{c:>{w}}"
                    for i, (c, w, _) in enumerate(cols))
    print(head)
    print("-" * len(head))
    for r in records:
        if r["status"] != "ok":
            rss = r.get("peak_rss_mb")
            extra = f", peak RSS {rss:.1f} MiB" if rss else ""
            secs = r.get("process_seconds")
            extra += f", process {secs:.1f} s" if secs else ""
            print(f"{r['config']:<36} FAILED (exit {r.get('returncode')}"
                  f"{extra}): {r.get('error', '')}")
            continue
        cells = []
        for i, ((_, w, spec), k) in enumerate(zip(cols, keys)):
            s = _fmt(r.get(k), spec)
            cells.append(f"{s:<{w}}" if i == 0 else f"{s:>{w}}")
        print(" ".join(cells))


def analyse(records: list[dict]) -> dict:
    ok = {(r["nx"], r["mass"]): r for r in records if r["status"] == "ok"}
    ratios = []
    for nx in sorted({r["nx"] for r in records}):
        for spec in sorted({r["mass"] for r in records}):
            mass, kernel = split_spec(spec)
            if mass != "consistent":
                continue
            suffix = f":{kernel}" if kernel else ""
            lu, co = ok.get((nx, "lumped" + suffix)), ok.get((nx, spec))
            if lu and co and lu["seconds_per_step"] > 0:
                # per simulated second: the consistent mass takes smaller steps
                per_time = ((co["wall_seconds"] / co["final_time"])
                            / (lu["wall_seconds"] / lu["final_time"])
                            if co["final_time"] > 0 and lu["final_time"] > 0 else float("nan"))
                ratios.append({"nx": nx, "particles": lu["particles"],
                               "kernel": kernel or "cubic",
                               "ratio": co["seconds_per_step"] / lu["seconds_per_step"],
                               "ratio_per_time": per_time})
    lumped = sorted((r for r in ok.values() if r["mass"] == "lumped"),
                    key=lambda r: r["particles"])
    slope = slope_fluid = None
    if len({r["particles"] for r in lumped}) >= 2:
        slope = loglog_slope([r["particles"] for r in lumped],
                             [r["seconds_per_step"] for r in lumped])
        slope_fluid = loglog_slope([r["n_fluid"] for r in lumped],
                                   [r["seconds_per_step"] for r in lumped])
    return {"consistent_over_lumped_cost_per_step": ratios,
            "lumped_loglog_slope": slope,
            "lumped_loglog_slope_fluid": slope_fluid,
            "lumped_slope_points": [(r["particles"], r["seconds_per_step"]) for r in lumped]}


def _int_list(text: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma list of integers: {text!r}") from None
    if not vals or min(vals) < 1:
        raise argparse.ArgumentTypeError(f"need positive integers: {text!r}")
    return vals


def _mass_list(text: str) -> list[str]:
    vals = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in vals if split_spec(v)[0] not in MASSES
           or split_spec(v)[1] not in (None, *KERNELS)]
    if not vals or bad:
        raise argparse.ArgumentTypeError(
            f"each entry is mass[:kernel], mass among {', '.join(MASSES)}, kernel "
            f"among {', '.join(KERNELS)}: {text!r}")
    return vals


def _positive(text: str) -> int:
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError("must be >= 1")
    return v


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description="Dam-break throughput/memory benchmark of the gsph driver "
                    "(see the module docstring).")
    p.add_argument("--case", choices=CASES, default="dam_break",
                   help="the case run (default dam_break; elliptical_drop: all "
                        "particles fluid, no walls)")
    p.add_argument("--sizes", type=_int_list, default=None,
                   help="comma list of sizes: -gsph_dam_break_nx values (default "
                        f"{','.join(map(str, DEFAULT_SIZES['dam_break']))}: ~10k and ~40k "
                        "particles), or for the drop the particles across its diameter "
                        f"(default {','.join(map(str, DEFAULT_SIZES['elliptical_drop']))})")
    p.add_argument("--masses", type=_mass_list,
                   default=["lumped", "consistent"],
                   help="comma list of mass[:kernel] configurations (default "
                        "lumped,consistent; "
                        "no kernel = gsph's default, cubic)")
    p.add_argument("--steps-lumped", type=_positive, default=100,
                   help="-ts_max_steps for lumped (and physical) mass (default 100)")
    p.add_argument("--steps-consistent", type=_positive, default=100,
                   help="-ts_max_steps for consistent mass (default 100)")
    p.add_argument("--repeat", type=_positive, default=1,
                   help="runs per configuration; the table shows the one with the "
                        "fastest loop (default 1)")
    p.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    p.add_argument("--gsph-options", default="", metavar="STR",
                   help="extra options appended to every gsph run, e.g. "
                        "'-mass_pc_type icc' (default none)")
    p.add_argument("--timeout", type=float, default=3600.0,
                   help="seconds allowed per run (default 3600)")
    args = p.parse_args(argv)
    case = args.case
    sizes = args.sizes or list(DEFAULT_SIZES[case])
    warm_nx = WARMUP_SIZE[case]

    if not os.access(GSPH, os.X_OK):
        print(f"bench: no gsph executable at {GSPH} (run `make install`)", file=sys.stderr)
        return 2
    extra = shlex.split(args.gsph_options)
    if not os.access(TIME, os.X_OK):
        print(f"bench: note: {TIME} not found; peak RSS is the driver's own "
              "getrusage figure", flush=True)

    print(f"bench: gsph = {os.path.relpath(GSPH, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))}")
    print(f"bench: host {platform.node()}, {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}")
    if extra:
        print(f"bench: extra gsph options: {' '.join(extra)}")

    # Warm-up: fills numba's on-disk kernel cache (first process after a
    # fresh install or a change of the sources compiles everything), then
    # a second tiny run gives the baseline RSS (a compiling process's peak
    # holds the compiler's memory: it made dB/particle negative)
    warmups = {}
    for mass in args.masses:
        run_one(warm_nx, mass, WARMUP_STEPS, extra, args.timeout, case)
        t0 = time.perf_counter()
        w = run_one(warm_nx, mass, WARMUP_STEPS, extra, args.timeout, case)
        w["config"] = f"warm-up-{mass}"
        warmups[mass] = w
        status = "ok" if w["status"] == "ok" else f"FAILED: {w.get('error')}"
        print(f"bench: warm-up (not measured): nx={warm_nx}, {WARMUP_STEPS} steps, "
              f"mass {mass}: {time.perf_counter() - t0:.1f} s, {status}", flush=True)

    # the repeats go round all configurations in turn, so that a slow spell
    # of the shared machine does not hit every run of one configuration
    configs = [(nx, mass) for nx in sizes for mass in args.masses]
    best: dict = {}
    for rep in range(args.repeat):
        for nx, mass in configs:
            if best.get((nx, mass), {}).get("status", "ok") != "ok":
                continue            # failed once: not run again
            steps = (args.steps_consistent if split_spec(mass)[0] == "consistent"
                     else args.steps_lumped)
            print(f"bench: running {config_name(nx, mass, case)} (nx={nx}, "
                  f"~{expected_particles(nx, case):,} particles, {steps} steps"
                  + (f", run {rep + 1} of {args.repeat}" if args.repeat > 1 else "")
                  + ") ...", flush=True)
            q = run_one(nx, mass, steps, extra, args.timeout, case)
            r = best.get((nx, mass))
            if r is None or q["status"] != "ok" or q["wall_seconds"] < r["wall_seconds"]:
                best[(nx, mass)] = q
    records = []
    for nx, mass in configs:
        r = best[(nx, mass)]
        base = warmups.get(mass, {})
        if r["status"] == "ok" and base.get("status") == "ok":
            base_n = base["particles"]
            if r["particles"] > base_n:
                r["marginal_bytes_per_particle"] = (
                    (r["peak_rss_mb"] - base["peak_rss_mb"]) * 1048576.0
                    / (r["particles"] - base_n))
        records.append(r)

    print()
    print_table(records)
    print()
    print_phases(records)
    res = analyse(records)
    print()
    for q in res["consistent_over_lumped_cost_per_step"]:
        print(f"consistent/lumped cost per step, kernel {q['kernel']}, nx={q['nx']} "
              f"({q['particles']:,} particles): {q['ratio']:.2f}x "
              f"(per simulated second: {q['ratio_per_time']:.2f}x)")
    if not res["consistent_over_lumped_cost_per_step"] and \
            any(split_spec(m)[0] == "consistent" for m in args.masses):
        print("consistent/lumped cost per step: n/a (no finished lumped run with the "
              "same kernel and size)")
    if res["lumped_loglog_slope"] is not None:
        pts = ", ".join(f"{n:,}: {s * 1e3:.2f} ms" for n, s in res["lumped_slope_points"])
        print(f"lumped cost per step vs particles, log-log slope: "
              f"{res['lumped_loglog_slope']:.3f} ({pts})")
        # the wall particles (48 nx + 1, a shrinking share) cost little: no
        # shape functions of their own, only the pairs within r0 of (111)
        if case == "dam_break":
            print(f"lumped cost per step vs fluid particles, log-log slope: "
                  f"{res['lumped_loglog_slope_fluid']:.3f}")
    elif "lumped" in args.masses:
        print("lumped log-log slope: n/a (needs two successful lumped sizes)")

    failed = [r["config"] for r in records if r["status"] != "ok"]
    if args.json:
        doc = {"benchmark": case, **provenance(), "cpus": os.cpu_count(),
               "python": platform.python_version(), "gsph": GSPH,
               "extra_options": extra,
               "steps_lumped": args.steps_lumped,
               "steps_consistent": args.steps_consistent, "repeat": args.repeat,
               "warmup": list(warmups.values()), "results": records, **res}
        d = os.path.dirname(os.path.abspath(args.json))
        os.makedirs(d, exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=2)
        print(f"bench: results written to {args.json}")
    if failed:
        print(f"bench: {len(failed)} configuration(s) failed: {', '.join(failed)}",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
