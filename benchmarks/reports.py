"""Reading what a benchmark's processes report: PETSc ``-log_view``, the
``/usr/bin/time -v`` figures and gsph's stop line.  Shared by the benchmark
scripts (run as scripts from this directory, so ``from reports import ...``)."""
from __future__ import annotations

import re

from solvers.record import provenance   # noqa: F401 (the scripts' JSON records)

#: gsph's PETSc log events, one per phase of an evaluation (the stresses are
#: computed inside the force kernel, so ``gsph.forces`` holds both; with nodal
#: quadrature ``gsph.nodal`` is shape functions, stresses, forces and rates in
#: one pass, and ``-gsph_fused 0`` times them apart)
PHASES = ("gsph.neighbors", "gsph.shape", "gsph.nodal", "gsph.forces", "gsph.walls",
          "gsph.rates",
          "gsph.mass.assemble", "gsph.mass.solve", "gsph.integrate", "gsph.output")


def event_seconds(text: str, names) -> dict[str, float]:
    """Seconds per event of ``names`` from the -log_view event table (its
    columns: name, count max, count ratio, time max, ...; the maximum over
    ranks under MPI)."""
    out = {}
    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0] in names and len(parts) > 3:
            try:
                out[parts[0]] = float(parts[3])
            except ValueError:
                pass
    return out


def peak_rss_mb(text: str) -> float:
    """The largest "Maximum resident set size" in ``text`` (one report per
    process: several under mpiexec), in MiB; NaN if none."""
    kb = [int(m) for m in re.findall(r"Maximum resident set size \(kbytes\):\s*(\d+)", text)]
    return max(kb) / 1024.0 if kb else float("nan")


def cpu_seconds(text: str) -> float:
    """User + system seconds of the process and its children (one report):
    what the run cost the cores, whatever else shares them."""
    t = re.findall(r"(?:User|System) time \(seconds\):\s*([0-9.]+)", text)
    return sum(map(float, t)) if len(t) == 2 else float("nan")


def elapsed_seconds(text: str) -> float:
    """The process's wall seconds (one report); NaN if none."""
    m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\):\s*([\d:.]+)", text)
    if not m:
        return float("nan")
    sec = 0.0
    for part in m.group(1).split(":"):
        sec = sec * 60.0 + float(part)
    return sec


def failure(text: str) -> str:
    """Why a run failed, from its output: gsph's stop message, else its
    one-line error, else the last exception line, else the last line that is
    not /usr/bin/time's or mpiexec's."""
    stop = re.search(r"run stopped at step \d+, t = [^:]+: [^;\n]*", text)
    if stop:
        return stop.group(0)
    msgs = re.findall(r"^gsph:\s*(.*)$", text, re.M)
    if msgs:
        return msgs[0].strip()
    errs = re.findall(r"^(?:\w+\.)*\w*(?:Error|Exception)\b.*$", text, re.M)
    if errs:
        return errs[-1].strip()
    lines = [l for l in text.splitlines() if l.strip() and l[0] not in "\t-"
             and not l.startswith("Command exited")]
    return lines[-1].strip() if lines else ""
