"""Case definitions: one module per case, each with ``setup(res) -> CaseSetup``
and its parameters declared as ``-gsph_<case>_*`` options."""
from __future__ import annotations

import importlib

CASES = ("dam_break", "hydrostatic", "elliptical_drop", "taylor_green", "poiseuille",
         "two_fluid_dam_break", "gate", "drop_impact", "mould_filling", "standing_wave",
         "cavity", "dam_break_3d", "hydrostatic_3d", "drop_3d", "lobovsky", "jet_impact")


def load(name: str):
    """The case module ``name`` (raises ValueError listing valid names)."""
    if name not in CASES:
        raise ValueError(f"-gsph_case {name!r}: unknown case; valid choices: "
                         + ", ".join(CASES))
    return importlib.import_module(f"cases.{name}")


def declare_all() -> None:
    """Import every case so that its options appear under -help."""
    for name in CASES:
        importlib.import_module(f"cases.{name}")
