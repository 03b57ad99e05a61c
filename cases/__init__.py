"""Case definitions: one module per case, each with ``setup(opts) -> CaseSetup``
and its parameters declared as ``-gsph_<case>_*`` options.

``-gsph_case path/to/my_case.py`` runs a case file of the user's, anywhere
on disk, written as the modules here are: ``setup(opts)`` returning a
:class:`gsph.case.CaseSetup`, and optionally ``particle_count(opts)`` (the
memory check before the set-up; without it the check counts the set-up's
particles) and ``SIZE`` (the options that set the particle count).
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys

CASES = ("dam_break", "hydrostatic", "elliptical_drop", "taylor_green", "poiseuille",
         "two_fluid_dam_break", "gate", "drop_impact", "mould_filling", "standing_wave",
         "cavity", "dam_break_3d", "hydrostatic_3d", "drop_3d", "lobovsky", "jet_impact", "poiseuille_3d")


def load(name: str):
    """The case module ``name``, or the case file at that path (raises
    ValueError listing valid names)."""
    if name.endswith(".py"):
        return load_file(name)
    if name not in CASES:
        raise ValueError(f"-gsph_case {name!r}: unknown case; valid choices: "
                         + ", ".join(CASES))
    return importlib.import_module(f"cases.{name}")


def declare_all() -> None:
    """Import every case so that its options appear under -help."""
    for name in CASES:
        importlib.import_module(f"cases.{name}")


def load_file(path: str):
    """A user's case file as a module (ValueError with one line where it
    cannot serve: missing, failing to import, without ``setup``)."""
    if not os.path.isfile(path):
        raise ValueError(f"-gsph_case {path!r}: no such file")
    full = os.path.abspath(path)
    name = "gsph_case_" + hashlib.sha1(full.encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, full)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:      # noqa: BLE001 - the user's code, reported in one line
        del sys.modules[name]
        raise ValueError(f"-gsph_case {path!r}: importing it failed: "
                         f"{type(exc).__name__}: {' '.join(str(exc).split())}") from None
    if not callable(getattr(module, "setup", None)):
        del sys.modules[name]
        raise ValueError(f"-gsph_case {path!r}: defines no setup(opts) returning a "
                         f"gsph.case.CaseSetup")
    module.SIZE = tuple(getattr(module, "SIZE", ()))
    if not callable(getattr(module, "particle_count", None)):
        module.particle_count = None
    return module
