"""PETSc's own options checked before anything is built, and PETSc errors
turned into gsph's one-line messages.

A ``-*_ksp_type``, ``-*_pc_type``, ``-ts_type`` or ``-ts_<x>_type`` value
that this PETSc does not offer would otherwise fail inside
``setFromOptions`` half-way through the set-up of a run.
:func:`check_types` tries each value given on a throw-away object of its
class (on ``COMM_SELF``, so every rank decides alike without
communicating) and raises :class:`~gsph.options.OptionError` naming the
option, the value and what is valid.  :func:`describe` gives the one line
of a :class:`PETSc.Error` (its innermost message, the option it names);
:func:`is_bad_input` tells the errors of a value given (an unknown type, a
wrong or out-of-range argument) from the others.
"""
from __future__ import annotations

import re

from petsc4py import PETSc

from .options import OptionError

# PETSc's error codes of a bad argument (petscerror.h): wrong (62), out of
# range (63), incompatible (75), unknown option value (83), unknown type (86)
BAD_INPUT_CODES = (62, 63, 75, 83, 86)
#: the prefix of the throw-away TS's options (removed again at once)
TRIAL_PREFIX = "typecheck_"


def _set_type(cls):
    def trial(value: str) -> None:
        obj = cls().create(PETSc.COMM_SELF)
        try:
            obj.setType(value)
        finally:
            obj.destroy()
    return trial


def _ts_subtype(sub: str):
    """The trial of ``-ts_<sub>_type``: a TS of type ``sub`` (when ``sub``
    is one, e.g. rk, ssp, arkimex; else the default, e.g. for adapt) set up
    from the option under :data:`TRIAL_PREFIX`."""
    def trial(value: str) -> None:
        db = PETSc.Options()
        names = [f"{TRIAL_PREFIX}ts_{sub}_type"]
        obj = PETSc.TS().create(PETSc.COMM_SELF)
        try:
            obj.setOptionsPrefix(TRIAL_PREFIX)
            if sub != "python" and _accepts(_set_type(PETSc.TS), sub):
                names.append(f"{TRIAL_PREFIX}ts_type")
                db.setValue(names[-1], sub)
            db.setValue(names[0], value)
            obj.setFromOptions()
        finally:
            for n in names:
                db.delValue(n)
            obj.destroy()
    return trial


_KSP, _PC, _TS = _set_type(PETSc.KSP), _set_type(PETSc.PC), _set_type(PETSc.TS)
_SUBTYPE = re.compile(r"^ts_(\w+)_type$")


def _accepts(trial, value: str) -> bool:
    try:
        trial(value)
    except PETSc.Error:
        return False
    return True


def offered(trial, names) -> list[str]:
    """The names of ``names`` (a petsc4py type class) that ``trial``
    accepts in this PETSc build, sorted."""
    out = set()
    for key in dir(names):
        value = getattr(names, key)
        if not key.startswith("_") and isinstance(value, str) and _accepts(trial, value):
            out.add(value)
    return sorted(out)


def _problem(name: str, value: str) -> str | None:
    """What is wrong with the type option ``name`` = ``value``, or None
    (also for options that name no type)."""
    if re.search(r"(^|_)ksp_type$", name):
        what, trial, names = "KSP type", _KSP, PETSc.KSP.Type
    elif re.search(r"(^|_)pc_type$", name):
        what, trial, names = "PC type", _PC, PETSc.PC.Type
    elif name == "ts_type":
        what, trial, names = "TS type", _TS, PETSc.TS.Type
    elif _SUBTYPE.match(name):
        trial = _ts_subtype(_SUBTYPE.match(name).group(1))
        try:
            trial(value)
        except PETSc.Error as exc:      # PETSc's message lists the valid values
            return f"not valid in this PETSc: {_innermost(exc).replace(TRIAL_PREFIX, '')}"
        return None
    else:
        return None
    if value and _accepts(trial, value):
        return None
    return f"not a {what} of this PETSc; valid: " + ", ".join(offered(trial, names))


def check_types(db=None) -> None:
    """An :class:`OptionError` for the first type option in the database
    whose value this PETSc does not offer (module doc)."""
    db = db if db is not None else PETSc.Options()
    for name, raw in sorted(db.getAll().items()):
        if name.startswith(TRIAL_PREFIX):
            continue
        value = str(raw).strip()
        why = _problem(name, value)
        if why is not None:
            raise OptionError(f"-{name} {value!r}: {why}")


def _lines(exc: PETSc.Error) -> list[str]:
    lines = [re.sub(r"^\[\d+\]\s*", "", ln).strip() for ln in str(exc).splitlines()]
    return [ln for ln in lines if ln and not ln.startswith("error code")]


def _innermost(exc: PETSc.Error) -> str:
    text = [ln for ln in _lines(exc) if not re.search(r"\(\) at ", ln)]
    return text[-1] if text else "no message"


def describe(exc: PETSc.Error, db=None) -> str:
    """One line for a PETSc error: its innermost message, the function and
    the code, after the options whose values the message quotes."""
    where = [ln.split(" at ")[0] for ln in _lines(exc) if re.search(r"\(\) at ", ln)]
    msg = _innermost(exc)
    line = (f"PETSc error {getattr(exc, 'ierr', '?')} in "
            f"{where[-1] if where else 'PETSc'}: {msg}")
    named = quoted_options(msg, db)
    return (" ".join(f"-{k} {v!r}" for k, v in named) + ": " + line) if named else line


def quoted_options(msg: str, db=None) -> list[tuple[str, str]]:
    """The options of the database whose value (a word other than a plain
    number or switch) the message quotes, e.g. ``Input string abc``."""
    db = db if db is not None else PETSc.Options()
    out = []
    for k, v in sorted(db.getAll().items()):
        v = str(v).strip()
        if (not v or re.fullmatch(r"[-+0-9.eE]+|true|false|yes|no", v)
                or k.startswith(TRIAL_PREFIX)):
            continue
        if re.search(rf"(^|\s){re.escape(v)}(\s|$|[.,;:])", msg):
            out.append((k, v))
    return out


def is_bad_input(exc: PETSc.Error) -> bool:
    """Whether the error is of a bad argument (:data:`BAD_INPUT_CODES`)."""
    return getattr(exc, "ierr", None) in BAD_INPUT_CODES
