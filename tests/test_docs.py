"""The documentation stays true to the tree: the functions that
docs/equations.md names exist, the README stays a quick start, every relative
link leads to a file (and heading) that exists, and the README's two commands
are the ones the Makefile and CI run.  No simulation."""
import glob
import importlib
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = os.path.join(ROOT, "README.md")
EQUATIONS = os.path.join(ROOT, "docs", "equations.md")
PAGES = [README] + sorted(glob.glob(os.path.join(ROOT, "docs", "*.md")))

PATH = re.compile(r"`(gsph(?:\.\w+)+)`")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
CELL = re.compile(r"(?<!\\)\|")       # table cells; "\|" is a literal bar


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def resolve(dotted):
    """The object at ``dotted``: the longest importable module prefix, then
    attributes down the rest."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        name = ".".join(parts[:i])
        try:
            obj = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if not (name + ".").startswith(e.name + "."):
                raise                    # a real import error inside the module
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def implemented_rows():
    """The rows of the table under "## Implemented" of docs/equations.md."""
    text = read(EQUATIONS).split("## Implemented", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in CELL.split(r)[1:-1]] for r in rows[1:]]   # no header


def slug(heading):
    """GitHub's anchor of a heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(path):
    return {slug(m) for m in re.findall(r"^#+ (.*)$", read(path), flags=re.M)}


@pytest.mark.parametrize("dotted", sorted(set(PATH.findall(read(EQUATIONS)))))
def test_equation_functions_resolve(dotted):
    assert callable(resolve(dotted)), f"{dotted} is not a function"


def test_each_implemented_equation_names_one_function():
    rows = implemented_rows()
    assert len(rows) > 30
    for cells in rows:
        assert len(cells) == 4, cells
        assert re.fullmatch(r"`gsph(\.\w+)+`", cells[2]), f"{cells[0]}: {cells[2]}"


def test_readme_is_a_quick_start():
    assert len(read(README).splitlines()) <= 250


@pytest.mark.parametrize("page", PAGES, ids=lambda p: os.path.relpath(p, ROOT))
def test_relative_links_exist(page):
    base = os.path.dirname(page)
    bad = []
    for target in LINK.findall(read(page)):
        if re.match(r"[a-z]+:", target):          # http:, https:, mailto:
            continue
        path, _, frag = target.partition("#")
        dest = os.path.normpath(os.path.join(base, path)) if path else page
        if not os.path.exists(dest):
            bad.append(target)
        elif frag and dest.endswith(".md") and frag not in anchors(dest):
            bad.append(target + " (no such heading)")
    assert not bad, f"{os.path.relpath(page, ROOT)}: broken links {bad}"


def test_the_two_commands():
    blocks = re.findall(r"^```[^\n]*\n(.*?)^```", read(README), flags=re.M | re.S)
    commands = {" ".join(line.split("#")[0].split()) for b in blocks
                for line in b.splitlines() if line.startswith("make")}
    assert commands == {"make run", "make test"}
    make = read(os.path.join(ROOT, "Makefile"))
    assert re.search(r"^run:", make, flags=re.M) and re.search(r"^test:", make, flags=re.M)
    ci = [line.strip() for line in read(os.path.join(ROOT, ".ci", "run")).splitlines()]
    assert "make test" in ci


def test_the_option_reference_is_the_options_table():
    """docs/options.md is what ``python -m solvers.options_reference``
    writes from the declared options (regenerate it after adding one)."""
    from solvers.options_reference import reference
    assert read(os.path.join(ROOT, "docs", "options.md")) == reference()


def test_the_option_reference_does_not_depend_on_the_cases_load_order():
    import cases
    from solvers.options_reference import reference
    for name in reversed(cases.CASES):
        cases.load(name)
    assert read(os.path.join(ROOT, "docs", "options.md")) == reference()


def test_help_and_the_option_reference_agree():
    """``gsph -help`` and docs/options.md list the same options with the
    same defaults."""
    from conftest import run_gsph
    out = run_gsph("-help").stdout
    helped = dict(re.findall(r"^  -(gsph_\w+) <([^>]*)>", out, flags=re.M))
    page = read(os.path.join(ROOT, "docs", "options.md"))
    entries = dict(re.findall(r"^`-(gsph_\w+) <[^>]*>` · \w+ · default (\S+)", page,
                              flags=re.M))
    rows = dict(re.findall(r"^\| `-(gsph_\w+)` \| \w+ \| (\S+) \|", page, flags=re.M))
    listed = {**entries, **rows}
    assert set(listed) == set(helped)
    for name, default in listed.items():
        assert default.strip("`") == (helped[name] or "—"), (name, default, helped[name])


def test_each_restriction_names_declared_options_and_is_in_the_reference():
    from gsph import options
    from gsph.config import CAPABILITIES
    page = read(os.path.join(ROOT, "docs", "options.md"))
    for cap in CAPABILITIES:
        assert cap.options and all(n in options.table() for n in cap.options), cap.restriction
        for name in cap.options:
            entry = page.split(f"### `-{name}`\n", 1)[1].split("\n### ", 1)[0]
            assert f"- {cap.restriction}\n" in entry, (name, cap.restriction)


DATE = re.compile(r"\d{4}-\d\d-\d\d")
HISTORY = re.compile(r"previous stop|this branch|the issue|the stop before|on or before")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: os.path.relpath(p, ROOT))
def test_pages_say_what_is(page):
    """A date stands only in a figure's "Measured on DATE with ..." line,
    and no page tells the story of how it got there."""
    bad = []
    for n, line in enumerate(read(page).splitlines(), 1):
        dated = len(DATE.findall(line))
        if dated != len(re.findall(r"[Mm]easured on \d{4}-\d\d-\d\d", line)) \
                or HISTORY.search(line):
            bad.append(f"{n}: {line[:80]}")
    assert not bad, f"{os.path.relpath(page, ROOT)}: {bad}"
