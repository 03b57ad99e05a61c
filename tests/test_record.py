"""docs/record.json and docs/record-cases.json are the records of the
figures that the docs cite (``gsph-validate`` at the levels full and
cases): their tables in docs/validation.md are the ones solvers/record.py
writes from them (regenerate with ``python -m solvers.record REC --write
docs/validation.md``), the README's case table states their figures, and
each says where it comes from.  No simulation."""
import json
import os
import re

import pytest

from solvers import record
from solvers.validate_set import Measure
from solvers.validate_tables import fmt

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LEVELS = {"full": 14, "cases": 11}          # level -> figures at least


def load(level):
    return json.load(open(os.path.join(ROOT, record.DOC_RECORDS[level])))


@pytest.mark.parametrize("level", sorted(LEVELS))
def test_the_record_says_where_it_comes_from(level):
    rec = load(level)
    assert rec["format"] == "gsph-record-1" and rec["level"] == level
    assert rec["command"].startswith(f"gsph-validate -gsph_validate_level {level}")
    assert re.fullmatch(r"[0-9a-f]{40}", rec["commit"]) and rec["dirty"] is False
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", rec["date"])
    assert re.search(r"\d+ cores?,", rec["machine"]), rec["machine"]
    assert len(rec["figures"]) >= LEVELS[level]
    assert all(e["status"] == "ok" and e["value"] is not None for e in rec["figures"])
    assert {r["case"] for r in rec["runs"]} == {e["case"] for e in rec["figures"]}
    assert all(r["result"].startswith("ok") for r in rec["runs"])


@pytest.mark.parametrize("level", sorted(LEVELS))
def test_the_validation_page_shows_the_record(level):
    page = open(os.path.join(ROOT, "docs", "validation.md"), encoding="utf-8").read()
    assert record.block(page, level) == record.table(load(level))


#: the README case table's figures that the records hold: (case, measure)
README_FIGURES = [("dam_break", "front_max"), ("dam_break", "pressure_noise"),
                  ("hydrostatic", "pressure_rms"), ("hydrostatic", "max_speed"),
                  ("elliptical_drop", "semi_major_axis"), ("poiseuille", "profile"),
                  ("taylor_green", "max_speed"), ("cavity", "centerlines"),
                  ("standing_wave", "period"),
                  ("lobovsky", "arrival"), ("lobovsky", "run_up_30mm"), ("lobovsky", "low"),
                  ("jet_impact", "stagnation"), ("jet_impact", "force_central"),
                  ("jet_impact", "force"), ("poiseuille_3d", "error"),
                  ("dam_break_3d", "front_max"), ("drop_3d", "error"),
                  ("hydrostatic_3d", "pressure_rms"), ("hydrostatic_3d", "max_speed")]


def test_the_readme_states_the_record_figures():
    """Each figure of the README's case table is a record's, as its table
    formats it, and no row of a recorded case states a number with a unit
    that no record holds."""
    rec = {(e["case"], e["measure"]): e for level in LEVELS for e in load(level)["figures"]}
    readme = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    rows = {line.split("|")[1].strip().strip("`"): line
            for line in readme.splitlines() if line.startswith("| `")}
    for case, key in README_FIGURES:
        e = rec[(case, key)]
        shown = fmt(e["value"], Measure(key, e["what"], e["reference"], e["unit"]))
        assert shown in rows[case], (case, key, shown, rows[case])
    recorded = sorted({fmt(e["value"], Measure(k, e["what"], e["reference"], e["unit"]))
                       for (_, k), e in rec.items()}
                      | {f"{r['final_time']:.1f} s" for level in LEVELS     # steady at
                         for r in load(level)["runs"]}, key=len, reverse=True)
    for case in {c for c, _ in README_FIGURES}:
        status = rows[case].split("|")[4]
        for shown in recorded:
            status = status.replace(shown, "")
        stray = re.findall(r"(?<![\w.])\d+(?:\.\d+)?\s*(?:%|ρ|s\b|a\b|U\b)", status)
        assert not stray, (case, stray)


def test_the_validation_page_dates_only_the_records():
    """The validation page's measured figures are the records': every dated
    measurement besides them is in docs/measurements.md."""
    page = open(os.path.join(ROOT, "docs", "validation.md"), encoding="utf-8").read()
    for level in LEVELS:
        begin, end = record.markers(level)
        page = page.split(begin, 1)[0] + page.split(end, 1)[1]
    assert not re.findall(r"[Mm]easured on", page)
