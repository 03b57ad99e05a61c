"""The tables of the validation report that its record keeps too: the runs
and the convergence, as plain rows (JSON) and as Markdown, so that
``gsph-validate``'s validation.md (solvers/validate_report.py) and the
docs' copy of a record (solvers/record.py) show the same figures the same
way."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from solvers.study_runner import result
from solvers.validate_set import Measure


def orders(h, e) -> tuple[list[float], float]:
    """Observed orders of errors ``e`` at spacings ``h``: p = log(e_i/e_j) /
    log(h_i/h_j) between neighbours, and the least-squares slope of log e
    against log h over all (NaN where an error is not > 0)."""
    h, e = np.asarray(h, dtype=float), np.asarray(e, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        le, lh = np.where(e > 0, np.log(e), np.nan), np.log(h)
        pair = [float((le[i] - le[i + 1]) / (lh[i] - lh[i + 1])) for i in range(len(h) - 1)]
    fit = float(np.polyfit(lh, le, 1)[0]) if len(h) > 1 and np.isfinite(le).all() else math.nan
    return pair, fit


def fmt(value: float, measure: Measure) -> str:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        return "—"
    if measure.unit == "%":
        return f"{100.0 * value:.3g} %"
    return f"{value:.3g} {measure.unit}"


def num(value: Any, spec: str) -> str:
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    return format(value, spec) if ok else "—"


def cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _finite(v):
    return v if isinstance(v, (int, float)) and math.isfinite(v) else None


def outcome_text(o) -> str:
    """A run's result in words (an Outcome of solvers/validate_report.py)."""
    if not o.run.row:
        return o.problem
    return result(o.run.row) + (" (an earlier run's)" if o.run.row.get("reused") else "")


def unique_runs(results) -> list[tuple[Any, Any]]:
    """(case result, outcome) per distinct run, in the set's order."""
    seen: dict[int, tuple[Any, Any]] = {}
    for res in results:
        for o in [res.main, *res.convergence]:
            seen.setdefault(id(o.run), (res, o))
    return list(seen.values())


def run_rows(results) -> list[dict]:
    """One row per distinct run: what it is, its size, its end and its result."""
    out = []
    for res, o in unique_runs(results):
        s = o.summary
        out.append({"case": res.entry.case,
                    "run": "the case" if o is res.main else f"-gsph_resolution {o.resolution:g}",
                    "n_fluid": s.get("n_fluid"), "dx": _finite(s.get("dx")),
                    "final_time": _finite(s.get("final_time")), "steps": s.get("steps"),
                    "wall_seconds": _finite(s.get("wall_seconds")),
                    "result": outcome_text(o)})
    return out


def runs_table(rows: list[dict]) -> list[str]:
    out = ["| case | run | fluid particles | dx | end time | steps | solver s | result |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| `{r['case']}` | {r['run']} | "
                   f"{r['n_fluid'] if r['n_fluid'] is not None else '—'} | "
                   f"{num(r['dx'], '.4g')} | {num(r['final_time'], '.4g')} | "
                   f"{r['steps'] if r['steps'] is not None else '—'} | "
                   f"{num(r['wall_seconds'], '.1f')} | {cell(r['result'])} |")
    return out


def convergence_runs(res) -> tuple[list, list[float]]:
    """A case result's convergence runs with values, coarse to fine, and
    their spacings."""
    ok = sorted((o for o in res.convergence if o.ok), key=lambda o: -o.summary["dx"])
    return ok, [o.summary["dx"] for o in ok]


def convergence_rows(results) -> list[dict]:
    """Per measure of each case with convergence runs: the spacings coarse to
    fine and the errors there; and the runs without values."""
    out = []
    for res in results:
        if not res.convergence:
            continue
        ok, h = convergence_runs(res)
        for m in res.entry.measures:
            out.append({"case": res.entry.case, "measure": m.key, "what": m.what,
                        "unit": m.unit, "dx": h,
                        "values": [_finite(o.values.get(m.key, math.nan)) for o in ok]})
        out += [{"case": res.entry.case, "failed": f"-gsph_resolution {o.resolution:g}",
                 "problem": o.problem} for o in res.convergence if not o.ok]
    return out


def convergence_table(rows: list[dict]) -> list[str]:
    out = ["| case | measure | dx | error | order | fit |", "|---|---|---|---|---|---|"]
    for r in rows:
        if "failed" in r:
            out.append(f"| `{r['case']}` | {r['failed']} | — | {cell(r['problem'])} | — | — |")
            continue
        m = Measure(r["measure"], r["what"], "", r["unit"])
        e = [math.nan if v is None else v for v in r["values"]]
        pair, fit = orders(r["dx"], e) if len(e) > 1 else ([], math.nan)
        out.append(f"| `{r['case']}` | {r['what']} | "
                   f"{', '.join(f'{x:.3g}' for x in r['dx']) or '—'} | "
                   f"{', '.join(fmt(x, m) for x in e) or '—'} | "
                   f"{', '.join(num(p, '.2f') for p in pair) or '—'} | {num(fit, '.2f')} |")
    return out


CONVERGENCE_TEXT = ("Each measure at three resolutions (`-gsph_resolution`, coarse to fine), "
                    "h = dx; the observed order between neighbours, p = log(e1/e2) / "
                    "log(h1/h2), and the least-squares slope of log e against log h.")
RUNS_TEXT = ("The runs (their commands are in each run's `summary.json`; solver s: its "
             "`wall_seconds`, the time-step loop):")
