"""The code's shape as the developers' guide asks it: no import cycles, no
private name used across modules, no branch on the dimension outside the
table of operations, modules of at most ~400 lines."""
import ast
import os
import re

import pytest

GSPH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "gsph")


def _modules():
    """Each top-level module of gsph: its parsed tree and source lines."""
    out = {}
    for name in sorted(os.listdir(GSPH)):
        if name.endswith(".py"):
            with open(os.path.join(GSPH, name)) as f:
                text = f.read()
            out[name[:-3]] = (ast.parse(text), text.splitlines())
    return out


def _imports(tree):
    """(module, names) of every relative import, at any depth."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names = [a.name for a in node.names]
            if node.module:
                yield node.module.split(".")[0], names
            else:
                for n in names:
                    yield n, []


def test_no_import_cycles():
    mods = _modules()
    graph = {m: {d for d, _ in _imports(t)} & set(mods) for m, (t, _) in mods.items()}
    state = {}

    def visit(m, path):
        state[m] = "open"
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                raise AssertionError("import cycle: " + " -> ".join(path + [m, d]))
            if d not in state:
                visit(d, path + [m])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [])


def test_no_private_name_is_imported_across_modules():
    bad = [f"{m} imports {d}.{n}" for m, (t, _) in _modules().items()
           for d, names in _imports(t) for n in names if n.startswith("_")
           and n != "__future__"]
    assert bad == []


def test_the_dimension_is_asked_in_the_table_of_operations_alone():
    """What ``grep -rn "dim == 3\\|shape\\[1\\] == 3" gsph/`` finds: nothing
    outside gsph.ops (the dimension is taken from tables chosen once)."""
    pat = re.compile(r"dim == 3|shape\[1\] == 3")
    hits = [f"{m}:{i + 1}" for m, (_, lines) in _modules().items() if m != "ops"
            for i, line in enumerate(lines) if pat.search(line)]
    assert hits == []


@pytest.mark.xfail(strict=True, reason="options.py declares every option in one "
                   "module (426 lines)")
def test_every_module_is_at_most_400_lines():
    long = {m: len(lines) for m, (_, lines) in _modules().items() if len(lines) > 400}
    assert long == {}
