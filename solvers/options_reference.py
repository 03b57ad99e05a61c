"""The option reference, ``docs/options.md``, written from the options table.

    python -m solvers.options_reference > docs/options.md

Every ``-gsph_*`` option the solver and the built-in cases declare, by group:
for the solver's, an entry each as PETSc's manual pages have (synopsis, type,
default, valid values, help, the restrictions of gsph.config.CAPABILITIES
that name it, and see-also); each case's parameters in one table.  The same
options ``gsph -help`` prints, so the page cannot drift from the code (``tests/test_docs.py``
checks that the file is this module's output).
"""
from __future__ import annotations

import re
import sys

HEAD = """# Options

Every `-gsph_*` option, as `gsph -help` lists it: the solver's, an entry
each (synopsis, type, default, what is valid, what it does, the
combinations it does not run in, related options), then each built-in
case's parameters (`-gsph_<case>_*`) in a table per case. Options go through the PETSc options
database only (`-name value` on the command line);
PETSc's own (`-ts_*`, `-log_view`, the solvers' `-mass_ksp_*`, `-mass_pc_*`,
`-init_ksp_*`, `-pressure_ksp_*`, `-pressure_pc_*`) are PETSc's. A value
outside what is valid is refused with one line naming the option and exit
status 2. This page is written by `python -m solvers.options_reference`;
back to the [user guide](guide.md#options).
"""


def _valid(o) -> str:
    """What a given value may be."""
    from gsph.options import range_text
    if o.choices:
        out = ", ".join(f"`{c}`" for c in o.choices)
        return out + (f", or a file `*{o.files}`" if o.files else "")
    if o.type is bool:
        return "`0`, `1`"
    if o.low is not None or o.high is not None or o.positive or o.nonnegative:
        return range_text(o)
    return ""


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _default(o) -> str:
    default = str(o.default).lower() if o.type is bool else o.default
    return f"`{_cell(default)}`" if str(default) != "" else "—"


def _synopsis(o) -> str:
    """``-name <value>`` as PETSc's manual pages write it."""
    if o.choices:
        value = "|".join(o.choices) + (f"|FILE{o.files}" if o.files else "")
    else:
        value = {bool: "0|1", int: "n", float: "x"}.get(o.type, "string")
    return f"`-{o.name} <{value}>`"


NAMED = re.compile(r"-(gsph_\w+)")


def see_also(table: dict, capabilities) -> dict[str, list[str]]:
    """Each option's related options: those its help names, those whose help
    names it, those a restriction names with it, and its family by name
    (``gsph_mass`` and ``gsph_mass_solver``)."""
    rel: dict[str, set[str]] = {n: set() for n in table}

    def link(a, b):
        if a != b and a in table and b in table:
            rel[a].add(b)
            rel[b].add(a)
    for name, o in table.items():
        for other in NAMED.findall(o.help):
            link(name, other)
        parent = name.rsplit("_", 1)[0]
        if parent in table and table[parent].group == o.group:
            link(name, parent)
    for cap in capabilities:
        for a in cap.options:
            for b in cap.options:
                link(a, b)
    order = {n: i for i, n in enumerate(table)}
    return {n: sorted(r, key=order.get) for n, r in rel.items()}


def restrictions(capabilities) -> dict[str, list[str]]:
    """Each option's restrictions from gsph.config.CAPABILITIES."""
    out: dict[str, list[str]] = {}
    for cap in capabilities:
        for name in cap.options:
            out.setdefault(name, []).append(cap.restriction)
    return out


def _link(name: str, solver: set) -> str:
    return f"[`-{name}`](#-{name})" if name in solver else f"`-{name}`"


def entry(o, restricted: list[str], related: list[str], solver: set) -> str:
    """One option's reference entry."""
    valid = _valid(o) if not o.choices else ""       # the synopsis lists the choices
    lines = [f"### `-{o.name}`", "", f"{_synopsis(o)} · {o.type.__name__} · default "
             f"{_default(o)}" + (f" · valid: {valid}" if valid else ""), "",
             o.help.replace("\n", " ")]
    if restricted:
        lines += ["", "Restrictions:", ""] + [f"- {r}" for r in restricted]
    if related:
        lines += ["", "See also: " + ", ".join(_link(n, solver) for n in related) + "."]
    return "\n".join(lines)


def reference() -> str:
    """The page's text."""
    import cases
    from gsph import options
    for name in cases.CASES:               # each case declares its options
        cases.load(name)
    # the solver's options as gsph.options declares them, then the built-in
    # cases' in their list's order (not the order this process loaded them
    # in); a case file's or a tool's own options are left out
    table = options.table()
    groups: dict[str, list] = {}
    for name in options.SOLVER_OPTIONS:
        groups.setdefault(table[name].group, []).append(table[name])
    builtin = {f"case {name}" for name in cases.CASES}
    case_groups: dict[str, list] = {}
    for o in table.values():
        if o.group in builtin:
            case_groups.setdefault(o.group, []).append(o)
    for name in cases.CASES:
        if f"case {name}" in case_groups:
            groups[f"case {name}"] = case_groups[f"case {name}"]
    from gsph.config import CAPABILITIES
    solver = set(options.SOLVER_OPTIONS)
    related = see_also({n: table[n] for n in options.SOLVER_OPTIONS}, CAPABILITIES)
    restricted = restrictions(CAPABILITIES)
    out = [HEAD]
    for g, opts in groups.items():
        out.append(f"\n## {g}\n")
        if g in builtin:                # a case's parameters: one table
            out.append("| option | type | default | valid | what |\n|---|---|---|---|---|")
            out += [f"| `-{o.name}` | {o.type.__name__} | {_default(o)} | "
                    f"{_cell(_valid(o))} | {_cell(o.help)} |" for o in opts]
            continue
        out.append("\n\n".join(entry(o, restricted.get(o.name, []), related[o.name], solver)
                               for o in opts) + "\n")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    sys.stdout.write(reference())
