"""The code's shape as the developers' guide asks it: no import cycles, no
private name used across modules, no branch on the dimension outside the
table of operations, modules of at most ~400 lines, and an evaluation as
its stages with observers."""
import ast
import os
import re

import numpy as np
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


def test_every_module_is_at_most_400_lines():
    long = {m: len(lines) for m, (_, lines) in _modules().items() if len(lines) > 400}
    assert long == {}


def test_an_observer_sees_each_evaluation_as_its_stages_left_it():
    """Evaluator.evaluate runs the stages of STAGES in turn over one record;
    an observer appended to the evaluator sees each finished record, whose
    rates are those the evaluation returns."""
    from conftest import make_sim
    from gsph.evaluation import STAGES

    assert STAGES == ("prepare", "interior", "dissipation", "walls", "boundary_nodes", "mass",
                      "stabilisers")
    seen = []

    class Keep:
        def seen(self, record):
            seen.append(record)

    sim = make_sim("dam_break", gsph_dam_break_nx="8")
    try:
        sim.evaluator.observers.append(Keep())
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        ev = sim.evaluate(x, v, rho)
        assert len(seen) == 1 and sim.evaluator.stats.n_evaluations >= 1
        r = seen[0]
        assert r.acc is ev.acceleration and r.vmove is ev.move_velocity
        assert r.drho is ev.density_rate and r.terms is ev.terms
        assert r.acc.shape == (sim.n_fluid, 2) and np.isfinite(r.acc).all()
    finally:
        sim.destroy()
