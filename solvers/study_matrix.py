"""The matrix of a ``gsph-study`` (solvers/study.py): the study's own
options, the configurations (the Cartesian product of the varied axes) and
the options of the command line passed to every run."""
from __future__ import annotations

import itertools
import math
import os
import subprocess
from dataclasses import dataclass, field
from typing import Any

AXES = ("mass", "quadrature", "shape", "move", "resolution")
#: the axes whose values are the choices of their -gsph_<axis> option; the
#: resolution's are numbers > 0 (-gsph_resolution, the case's size scale)
CHOICE_AXES = AXES[:4]
RESOLUTIONS = "0.5,1,2"


@dataclass
class Run:
    """One configuration of the matrix and, once it ran, its record."""
    varied: dict[str, str]          # the study's axes -> value
    values: dict[str, str]          # every axis -> value
    directory: str
    row: dict[str, Any] = field(default_factory=dict)
    proc: subprocess.Popen | None = None
    start: float = 0.0
    command: str = ""               # the gsph command line that reproduces the row
    extra: list[str] = field(default_factory=list)   # options of this run alone (last)

    @property
    def name(self) -> str:
        return "_".join(f"{a}-{v}" for a, v in self.varied.items())

    @property
    def label(self) -> str:
        return " / ".join(self.varied.values())


def declare() -> None:
    """The study's own options (group "study"); never passed to the runs."""
    from gsph import options
    g = "study"
    options.declare("gsph_study", str, "", "comma list of the axes to vary: "
                    + ", ".join(AXES), group=g)
    for axis in CHOICE_AXES:
        choices = options.table()[f"gsph_{axis}"].choices
        options.declare(f"gsph_study_{axis}", str, "", f"comma list of the "
                        f"-gsph_{axis} values to run (default all: "
                        f"{', '.join(choices)})", group=g)
    options.declare("gsph_study_resolution", str, "", "comma list of the "
                    "-gsph_resolution values (numbers > 0) to run (default "
                    f"{RESOLUTIONS})", group=g)
    options.declare("gsph_study_jobs", int, 2, "configurations run at once "
                    "(separate gsph processes)", group=g, positive=True)


def _split_options(args: list[str]) -> list[tuple[str, str | None]]:
    """The command line as (name without '-', value or None), in order, the
    way PETSc reads it: a value is the token after a name unless it is itself
    a name (a negative number is a value)."""
    def is_name(tok: str) -> bool:
        if not tok.startswith("-") or len(tok) < 2:
            return False
        try:
            float(tok)
            return False
        except ValueError:
            return True

    out: list[tuple[str, str | None]] = []
    i = 0
    while i < len(args):
        tok = args[i]
        if not is_name(tok):        # a stray value: PETSc ignores it too
            i += 1
            continue
        if i + 1 < len(args) and not is_name(args[i + 1]):
            out.append((tok.lstrip("-"), args[i + 1]))
            i += 2
        else:
            out.append((tok.lstrip("-"), None))
            i += 1
    return out


def _comma_list(name: str, choices: tuple[str, ...]) -> list[str]:
    """The values of a comma-list option, each one of ``choices``, in the
    order given, without repeats."""
    from gsph import options
    raw = options.get(name)
    values = list(dict.fromkeys(v.strip() for v in raw.split(",") if v.strip()))
    bad = [v for v in values if v not in choices]
    if bad or (raw.strip() and not values):
        what = (f"unknown value {', '.join(map(repr, bad))}" if bad
                else "no value in the list")
        raise options.OptionError(f"-{name} {raw!r}: {what}; valid choices: "
                                  + ", ".join(choices))
    return values


def _text(r: float) -> str:
    """A resolution as Python's shortest repr without a trailing '.0'."""
    text = repr(r)
    return text[:-2] if text.endswith(".0") else text


def _resolutions(name: str) -> list[str]:
    """The values of -gsph_study_resolution, each a number > 0, in the order
    given, without repeats (1 and 1.0 are one), as :func:`_text` (they name
    the directories)."""
    from gsph import options
    raw = options.get(name)
    tokens = [v.strip() for v in raw.split(",") if v.strip()]
    out: dict[float, str] = {}
    bad = []
    for tok in tokens:
        try:        # float() reads 1_0 as 10, PETSc would not
            r = float(tok) if "_" not in tok else math.nan
        except ValueError:
            r = math.nan
        if not (math.isfinite(r) and r > 0):
            bad.append(tok)
            continue
        out.setdefault(r, _text(r))
    if bad or (raw.strip() and not out):
        what = (f"{', '.join(map(repr, bad))} not a number > 0" if bad
                else "no value in the list")
        raise options.OptionError(f"-{name} {raw!r}: {what}; give numbers > 0, "
                                  f"e.g. {RESOLUTIONS}")
    return list(out.values())


def plan(args: list[str], db) -> tuple[list[Run], list[str], str, int]:
    """Validate the command line; the runs, the options passed to every run,
    the study directory and the number of jobs.  Raises OptionError."""
    from gsph import options
    table = options.table()
    study_opts = {k for k, o in table.items() if o.group == "study"}
    for name in table:                      # types, choices, ranges of all
        if db.hasName(name):
            options.get(name)
    axes = _comma_list("gsph_study", AXES)
    if not axes:
        raise options.OptionError("-gsph_study: name the axes to vary (comma "
                                  "list of " + ", ".join(AXES) + ")")
    chosen = {}
    for axis in AXES:
        name = f"gsph_study_{axis}"
        if axis in axes:
            if db.hasName(f"gsph_{axis}"):
                raise options.OptionError(
                    f"-gsph_{axis}: the study varies {axis}; choose its values "
                    f"with -{name}")
            if axis in CHOICE_AXES:
                choices = table[f"gsph_{axis}"].choices
                chosen[axis] = _comma_list(name, choices) or list(choices)
            else:
                chosen[axis] = _resolutions(name) or RESOLUTIONS.split(",")
        elif db.hasName(name):
            raise options.OptionError(
                f"-{name}: {axis} is not an axis of -gsph_study "
                f"{options.get('gsph_study')!r}; add it there to vary it")
    fixed = {a: options.get(f"gsph_{a}") for a in AXES if a not in axes}
    if "resolution" in fixed:
        fixed["resolution"] = _text(fixed["resolution"])
    out_dir = (options.get("gsph_output_dir")
               or os.path.join("out", f"study_{options.get('gsph_case')}"))

    passed: list[str] = []
    for name, value in _split_options(args):
        if name in study_opts or name == "gsph_output_dir":
            continue
        passed += [f"-{name}"] + ([value] if value is not None else [])
    if not db.hasName("gsph_png"):
        passed += ["-gsph_png", "0"]

    runs = []
    for combo in itertools.product(*(chosen[a] for a in axes)):
        varied = dict(zip(axes, combo))
        run = Run(varied, {a: varied.get(a, fixed.get(a)) for a in AXES}, "")
        run.directory = os.path.abspath(os.path.join(out_dir, run.name))
        runs.append(run)
    return runs, passed, out_dir, options.get("gsph_study_jobs")
