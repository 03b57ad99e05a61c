"""docs/record.json is the record of the validation set's figures that the
docs cite: its table in docs/validation.md is the one solvers/record.py
writes from it (regenerate with ``python -m solvers.record docs/record.json
--write docs/validation.md``), and it says where it comes from.  No
simulation."""
import json
import os
import re

from solvers import record

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REC = os.path.join(ROOT, "docs", "record.json")


def test_the_record_says_where_it_comes_from():
    rec = json.load(open(REC))
    assert rec["format"] == "gsph-record-1" and rec["level"] == "full"
    assert rec["command"].startswith("gsph-validate -gsph_validate_level full")
    assert re.fullmatch(r"[0-9a-f]{40}", rec["commit"]) and rec["dirty"] is False
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", rec["date"]) and "cores" in rec["machine"]
    assert len(rec["figures"]) >= 13
    assert all(e["status"] == "ok" and e["value"] is not None for e in rec["figures"])


def test_the_validation_page_shows_the_record():
    page = open(os.path.join(ROOT, "docs", "validation.md"), encoding="utf-8").read()
    assert record.block(page) == record.table(json.load(open(REC)))


#: the README case table's figures that the record holds: (case, measure)
README_FIGURES = [("dam_break", "front_max"), ("hydrostatic", "pressure_rms"),
                  ("hydrostatic", "max_speed"), ("elliptical_drop", "semi_major_axis"),
                  ("poiseuille", "profile"), ("taylor_green", "max_speed"),
                  ("cavity", "centerlines"), ("standing_wave", "period")]


def test_the_readme_states_the_record_figures():
    """Each validation-set figure of the README's case table is the
    record's, as its table formats it."""
    from solvers.validate_tables import fmt
    from solvers.validate_set import Measure
    rec = {(e["case"], e["measure"]): e for e in json.load(open(REC))["figures"]}
    readme = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    rows = {line.split("|")[1].strip().strip("`"): line
            for line in readme.splitlines() if line.startswith("| `")}
    for case, key in README_FIGURES:
        e = rec[(case, key)]
        shown = fmt(e["value"], Measure(key, e["what"], e["reference"], e["unit"]))
        assert shown in rows[case], (case, key, shown, rows[case])
