"""The method page, the references and the glossary stay complete: every
equation number docs/equations.md maps to code is stated on docs/method.md,
every work the docs and the code cite by "Author (year)" is in
docs/references.md, and every option the glossary names exists.  No
simulation."""
import glob
import os
import re

import pytest

from test_docs import implemented_rows, read

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = os.path.join(ROOT, "docs")
SOURCES = ([os.path.join(ROOT, "README.md")] + sorted(glob.glob(os.path.join(DOCS, "*.md")))
           + sorted(glob.glob(os.path.join(ROOT, "gsph", "*.py")))
           + sorted(glob.glob(os.path.join(ROOT, "gsph", "templates", "*.py.in")))
           + sorted(glob.glob(os.path.join(ROOT, "cases", "*.py"))))

#: "Lind et al. 2012", "Cummins & Rudman (1999)", "Morris, Fox & Zhu 1997",
#: "Monaghan's (1994)", "Oosterom and Strackee 1983"
CITATION = re.compile(r"\b([A-Z][a-zà-ÿ]+(?:-[A-Z][a-zà-ÿ]+)?)(?:'s)?"
                      r"(?: et al\.|(?:,? (?:&|and) [A-Z][a-zà-ÿ]+)|(?:, [A-Z][a-zà-ÿ]+ "
                      r"(?:&|and) [A-Z][a-zà-ÿ]+))?,? \(?((?:19|20)\d\d)\)?")


def numbers(text):
    """Every equation number in ``text``, ranges ``(a)-(b)`` expanded."""
    out = set()
    for a, b in re.findall(r"\((\d{1,3})\)(?:-\((\d{1,3})\))?", text):
        out.update(range(int(a), int(b or a) + 1))
    return out


def test_every_mapped_equation_is_stated_on_the_method_page():
    mapped = set()
    for cells in implemented_rows():
        mapped |= numbers(cells[0])
    assert len(mapped) > 40
    missing = sorted(mapped - numbers(read(os.path.join(DOCS, "method.md"))))
    assert not missing, f"docs/method.md states no equation {missing}"


def citations():
    found = set()
    for path in SOURCES:
        for name, year in CITATION.findall(read(path)):
            if year.startswith("202") and int(year) >= 2025:     # the docs' own dates
                continue
            found.add((name, year, os.path.relpath(path, ROOT)))
    return found


def test_the_citation_pattern_finds_the_known_forms():
    text = ("Lind et al. 2012; Cummins & Rudman (1999); Morris, Fox & Zhu 1997; "
            "Monaghan's (1994); Oosterom and Strackee 1983")
    assert {(n, y) for n, y in CITATION.findall(text)} == {
        ("Lind", "2012"), ("Cummins", "1999"), ("Morris", "1997"), ("Monaghan", "1994"),
        ("Oosterom", "1983")}


def test_every_cited_work_is_in_the_references():
    entries = [e for e in read(os.path.join(DOCS, "references.md")).split("\n- ")[1:]]
    found = citations()
    assert len({(n, y) for n, y, _ in found}) > 12
    missing = sorted({(n, y, where) for n, y, where in found
                      if not any(n in e and f"({y})" in e for e in entries)})
    assert not missing, f"cited but not in docs/references.md: {missing}"


@pytest.mark.parametrize("page", ["glossary.md", "method.md"])
def test_the_options_a_page_names_exist(page):
    from gsph import options
    declared = options.table()
    named = set(re.findall(r"`-(gsph_\w+)", read(os.path.join(DOCS, page))))
    assert named
    unknown = sorted(n for n in named if n not in declared)
    assert not unknown, f"docs/{page} names options that do not exist: {unknown}"
