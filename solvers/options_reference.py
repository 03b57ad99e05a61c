"""The option reference, ``docs/options.md``, written from the options table.

    python -m solvers.options_reference > docs/options.md

Every ``-gsph_*`` option the solver and the built-in cases declare, by group,
with its type, default, valid values and help: the same table ``gsph -help``
prints, so the page cannot drift from the code (``tests/test_docs.py``
checks that the file is this module's output).
"""
from __future__ import annotations

import sys

HEAD = """# Options

Every `-gsph_*` option, as `gsph -help` lists it: the solver's, then each
built-in case's (`-gsph_<case>_*`). Options go through the PETSc options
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
    out = [HEAD]
    for g, opts in groups.items():
        out.append(f"\n## {g}\n\n| option | type | default | valid | what |\n|---|---|---|---|---|")
        for o in opts:
            default = str(o.default).lower() if o.type is bool else o.default
            shown = f"`{_cell(default)}`" if str(default) != "" else "—"
            out.append(f"| `-{o.name}` | {o.type.__name__} | {shown} | "
                       f"{_cell(_valid(o))} | {_cell(o.help)} |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    sys.stdout.write(reference())
