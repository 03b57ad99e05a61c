"""The machinery of gsph's options: the declaration table, reading and
validating values from the PETSc options database, ``-help``.

The PETSc options database is the only options system of gsph.  petsc4py has
no ``PetscOptionsBegin``, so each option is declared once (name, type,
default, choices, help) with :func:`declare`; :func:`read` takes the values
out of ``PETSc.Options`` and validates them, :func:`print_help` lists them
under ``-help``.  The solver's own options are declared in
:mod:`gsph.options`; case modules declare their parameters under the prefix
``-gsph_<case>_``.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Any, Sequence

from petsc4py import PETSc


class OptionError(ValueError):
    """A bad value for a command-line option (the message names it)."""


@dataclass
class Option:
    name: str                      # without the leading '-'
    type: type                     # float, int, bool, str
    default: Any
    help: str
    choices: Sequence[str] | None = None
    group: str = "general"
    #: a value given must be > 0 (lengths, times, counts), or >= 0; the
    #: default need not be (-1: "not given", the case's own value)
    positive: bool = False
    nonnegative: bool = False
    #: the closed interval a value given must lie in (None: unbounded on
    #: that side), and why, for the message
    low: float | None = None
    high: float | None = None
    why: str = ""
    #: a file name ending so (".py") is valid besides the choices
    files: str | None = None


_TABLE: dict[str, Option] = {}


def declare(name: str, type_: type, default: Any, help: str, *,
            choices: Sequence[str] | None = None, group: str = "general",
            positive: bool = False, nonnegative: bool = False,
            low: float | None = None, high: float | None = None,
            why: str = "", files: str | None = None) -> Option:
    """Declare an option (idempotent for identical redeclarations)."""
    opt = Option(name, type_, default, help, tuple(choices) if choices else None,
                 group, positive, nonnegative, low, high, why, files)
    _TABLE[name] = opt
    return opt


def table() -> dict[str, Option]:
    return dict(_TABLE)


def _parse_bool(raw: str) -> bool:
    low = raw.strip().lower()
    if low in ("", "1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise ValueError(raw)


def _convert(opt: Option, raw: str) -> Any:
    if opt.type is bool:
        return _parse_bool(raw)
    if opt.type is int:
        return int(raw)
    if opt.type is float:
        return float(raw)
    return raw


def get(name: str, options: PETSc.Options | None = None) -> Any:
    """Read and validate one declared option."""
    opt = _TABLE[name]
    db = options if options is not None else PETSc.Options()
    given = db.hasName(name)
    if given:
        raw = db.getString(name, "")
        try:
            value = _convert(opt, raw)
        except ValueError:
            raise OptionError(f"-{name} {raw!r}: expected a {opt.type.__name__}"
                              ) from None
    else:
        value = opt.default
    if (opt.choices is not None and value not in opt.choices
            and not (opt.files and str(value).endswith(opt.files))):
        raise OptionError(f"-{name} {value!r}: unknown value; valid choices: "
                          + ", ".join(opt.choices)
                          + (f", or a file name ending in {opt.files}" if opt.files else ""))
    if opt.type in (int, float):
        if not math.isfinite(value):
            raise OptionError(f"-{name} {value!r}: must be a finite number")
        if given and opt.positive and value <= 0:
            raise OptionError(f"-{name} {value!r}: must be > 0")
        if given and opt.nonnegative and value < 0:
            raise OptionError(f"-{name} {value!r}: must be >= 0")
        if given and not in_range(opt, value):
            raise OptionError(f"-{name} {value!r}: must be in {range_text(opt)}"
                              + (f" ({opt.why})" if opt.why else ""))
    return value


def in_range(opt: Option, value: float) -> bool:
    return ((opt.low is None or value >= opt.low)
            and (opt.high is None or value <= opt.high))


def range_text(opt: Option) -> str:
    """``[low, high]``; ``(0, high]`` for a positive option without a low."""
    lo = (f"[{opt.low:g}" if opt.low is not None else "(0" if opt.positive
          else "[0" if opt.nonnegative else "(-inf")
    hi = "inf)" if opt.high is None else f"{opt.high:g}]"
    return f"{lo}, {hi}"


def check_given(options: PETSc.Options | None = None) -> None:
    """Validate every declared option the database holds, also those that
    the run does not read (another case's parameters): a bad value is bad
    input wherever it is."""
    db = options if options is not None else PETSc.Options()
    for name in sorted(db.getAll()):
        if name in _TABLE:
            get(name, db)


def read(names: Sequence[str] | None = None) -> dict[str, Any]:
    """Read every declared option (or ``names``) into a dict keyed without
    the ``gsph_`` prefix."""
    keys = names if names is not None else list(_TABLE)
    out = {}
    for k in keys:
        short = k[5:] if k.startswith("gsph_") else k
        out[short] = get(k)
    return out


def set_default(name: str, value: Any) -> None:
    """Put ``value`` in the database unless the user gave the option."""
    db = PETSc.Options()
    if not db.hasName(name):
        db.setValue(name, value)


def case_default(opts: dict[str, Any], name: str, value: Any) -> None:
    """A case's own default for a general option (``name`` without the
    ``gsph_`` prefix): ``opts[name] = value`` unless the user gave
    ``-gsph_<name>``.  The paper's cases use it for the shape functions and
    the scheme that run them to the end."""
    if PETSc.Options().hasName("gsph_" + name):
        return
    opt = _TABLE["gsph_" + name]
    if opt.choices is not None and value not in opt.choices:
        raise ValueError(f"case default -gsph_{name} {value!r} not in {opt.choices}")
    opts[name] = opt.type(value)


def paper_case_defaults(opts: dict[str, Any]) -> None:
    """The defaults of the paper's example cases (a user's -gsph_scheme
    wins): the leapfrog of the paper's implementation listing (I-X)."""
    case_default(opts, "scheme", "leapfrog")


def unknown_options(options: PETSc.Options | None = None) -> list[str]:
    """Messages for ``-gsph_*`` options in the database that nothing declares
    (misspellings), each with the closest declared name."""
    import difflib
    db = options if options is not None else PETSc.Options()
    out = []
    for name in sorted(db.getAll()):
        if name.startswith("gsph_") and name not in _TABLE:
            close = difflib.get_close_matches(name, list(_TABLE), n=1)
            hint = f"; did you mean -{close[0]}?" if close else ""
            out.append(f"unknown option -{name} (ignored){hint}")
    return out


def print_help(file=None) -> None:
    """List every declared option with type, default, choices and help."""
    f = file or sys.stdout
    groups: dict[str, list[Option]] = {}
    for opt in _TABLE.values():
        groups.setdefault(opt.group, []).append(opt)
    print("gsph options (PETSc options database; -help also lists PETSc's own)",
          file=f)
    for g, opts in groups.items():
        print(f"\n  {g}:", file=f)
        for o in opts:
            default = o.default if o.type is not bool else str(o.default).lower()
            line = f"  -{o.name} <{default}> ({o.type.__name__})"
            if o.choices:
                line += " choices: " + "|".join(o.choices)
                if o.files:
                    line += f"|FILE{o.files}"
            if o.low is not None or o.high is not None:
                line += " range: " + range_text(o)
            print(line, file=f)
            print(f"        {o.help}", file=f)
    print("\n  solvers: -mass_ksp_* / -mass_pc_* (consistent mass solve), "
          "-pressure_ksp_* / -pressure_pc_* (the projection's pressure solve), "
          "-init_ksp_* / -init_pc_* (initial velocity parameters (99)), "
          "-ts_* (time stepping; default a TS python type running the "
          "predictor-corrector (108)-(110))", file=f)
