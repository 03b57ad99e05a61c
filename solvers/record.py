"""The record of the validation set's figures: what ``gsph-validate``
measured, with the commit, the machine, the command and the date, as JSON
(``record.json`` beside its report).  ``docs/record.json`` (level full) and
``docs/record-cases.json`` (level cases) are the records the docs cite:
``docs/validation.md`` holds their tables between the markers ``<!-- record
-->`` and ``<!-- /record -->`` (``<!-- record cases -->`` ...), which ``python -m
solvers.record docs/record.json --write docs/validation.md`` rewrites and
``tests/test_record.py`` compares, so a figure cannot drift from what was
measured.

    python -m solvers.record out/validate_full/record.json     # its table
    python -m solvers.record REC --write docs/validation.md     # into a page
"""
from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys

from solvers.validate_tables import (CONVERGENCE_TEXT, RUNS_TEXT, convergence_rows,
                                     convergence_table, fmt, run_rows, runs_table)
from solvers.validate_set import Measure

#: the record the docs cite for each level
DOC_RECORDS = {"full": "docs/record.json", "cases": "docs/record-cases.json"}
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def commit() -> dict:
    """The tree's commit and whether it had changes (None where it is not a
    git checkout)."""
    def git(*args):
        p = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
        return p.stdout.strip() if p.returncode == 0 else None
    rev = git("rev-parse", "HEAD")
    dirty = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": rev, "dirty": None if dirty is None else bool(dirty)}


def machine() -> str:
    """The processor's model and the cores this process may use."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    n = len(os.sched_getaffinity(0))
    return f"{model}, {n} core{'s' if n != 1 else ''}, {platform.system()}"


def provenance(argv: list[str] | None = None) -> dict:
    """Where a benchmark's JSON comes from: the date, the command (the script
    relative to the tree), the machine and the commit."""
    import shlex
    import time
    argv = list(sys.argv if argv is None else argv)
    if argv and os.path.isabs(argv[0]) and argv[0].startswith(ROOT + os.sep):
        argv[0] = os.path.relpath(argv[0], ROOT)
    return {"date": time.strftime("%Y-%m-%d"), "command": shlex.join(["python", *argv]),
            "machine": machine(), **commit()}


def figures(results) -> list[dict]:
    """One entry per measure of each case's own run (the convergence runs
    are the report's)."""
    out = []
    for res in results:
        s = res.main.summary
        for m in res.entry.measures:
            v = res.main.values.get(m.key, math.nan) if res.main.ok else math.nan
            out.append({"case": res.entry.case, "measure": m.key, "what": m.what,
                        "reference": m.reference, "unit": m.unit,
                        "value": v if math.isfinite(v) else None,
                        "status": "ok" if res.main.ok else res.main.problem,
                        "n_fluid": s.get("n_fluid"), "steps": s.get("steps"),
                        "wall_seconds": s.get("wall_seconds")})
    return out


def write(path: str, level: str, results, command: str, date: str, seconds: float,
          tree: dict | None = None) -> None:
    """record.json of ``results``; ``tree``: :func:`commit` as the runs
    started (default: now)."""
    from gsph.output import _atomic_path
    rec = {"format": "gsph-record-1", "level": level, "date": date, "command": command,
           "machine": machine(), "seconds": seconds, **(tree or commit()),
           "figures": figures(results), "runs": run_rows(results),
           "convergence": convergence_rows(results)}
    with open(_atomic_path(path), "w") as f:
        json.dump(rec, f, indent=1)
        f.write("\n")
    os.replace(_atomic_path(path), path)


def table(rec: dict) -> str:
    """The record's figures as the docs show them, with where they come from."""
    rev = (rec.get("commit") or "unknown")[:10] + (" (with changes)" if rec.get("dirty") else "")
    out = [f"Measured on {rec['date']} with `{rec['command']}`, commit {rev}, on "
           f"{rec['machine']} ({rec['seconds']:.0f} s; "
           f"`{DOC_RECORDS.get(rec['level'], 'record.json')}`):", "",
           "| case | measure | reference | gsph | fluid particles | steps |",
           "|---|---|---|---|---|---|"]
    for e in rec["figures"]:
        m = Measure(e["measure"], e["what"], e["reference"], e["unit"])
        gsph = fmt(e["value"], m) if e["value"] is not None else e["status"]
        out.append(f"| `{e['case']}` | {e['what']} | {e['reference']} | {gsph} | "
                   f"{e['n_fluid'] if e['n_fluid'] is not None else '—'} | "
                   f"{e['steps'] if e['steps'] is not None else '—'} |")
    if rec.get("runs"):
        out += ["", RUNS_TEXT, ""] + runs_table(rec["runs"])
    if rec.get("convergence"):
        out += ["", CONVERGENCE_TEXT, ""] + convergence_table(rec["convergence"])
    return "\n".join(out) + "\n"


def markers(level: str) -> tuple[str, str]:
    """A page's markers around the table of a level's record."""
    name = "record" if level == "full" else f"record {level}"
    return f"<!-- {name} -->", f"<!-- /{name} -->"


def block(text: str, level: str = "full") -> str:
    """The part of a page between the markers of a level's record."""
    begin, end = markers(level)
    if begin not in text or end not in text:
        raise ValueError(f"the page has no {begin} ... {end} block")
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n") + "\n"


def rewrite(page: str, rec: dict) -> None:
    text = open(page, encoding="utf-8").read()
    block(text, rec["level"])
    BEGIN, END = markers(rec["level"])
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    with open(page, "w", encoding="utf-8") as f:
        f.write(f"{head}{BEGIN}\n{table(rec)}{END}{tail}")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0].startswith("-"):
        print(__doc__.split("\n\n")[-1].rstrip(), file=sys.stderr)
        return 2
    rec = json.load(open(argv[0]))
    if len(argv) == 3 and argv[1] == "--write":
        rewrite(argv[2], rec)
    else:
        print(table(rec), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
