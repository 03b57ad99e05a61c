"""The level ``cases`` of ``gsph-validate``: the cases outside the validation
set whose figures the README's case table states, each run with its defaults
to its own end, and the figures read from its output.

These are the cases' own figures, not all of them errors against a
reference: the wall-impact case's sensor readings are in rho g H and its
arrival in t* = t sqrt(g/H) (docs/known-problems.md 9 says why its readings
are not yet a validation).  ``docs/record-cases.json`` is the record of
this level's last run; the README cites it.
"""
from __future__ import annotations

import numpy as np

from solvers.validate_set import Entry, Measure, read_dam_break

#: the rho g H level the wall-impact arrival is read at
ARRIVAL_LEVEL = 0.1


def read_lobovsky(directory: str, summary: dict) -> dict[str, float]:
    """The arrival at the lowest sensor, the 30 mm sensor's run-up mean and
    the lowest reading after the arrival (solvers/wall_pressure.py)."""
    from solvers import wall_pressure
    t, p, _ = wall_pressure.read(directory)
    hit = np.flatnonzero(p[:, 0] >= ARRIVAL_LEVEL)
    fig = wall_pressure.figures(t, p)
    return {"arrival": float(t[hit[0]]) if len(hit) else float("nan"),
            "run_up_30mm": float(fig["mean"][2]), "low": float(min(fig["low"]))}


def read_jet(directory: str, summary: dict) -> dict[str, float]:
    return {"stagnation": abs(summary["stagnation_pressure_error"]),
            "force_central": abs(summary["wall_force_central_error"]),
            "force": abs(summary["wall_force_error"])}


def read_error(directory: str, summary: dict) -> dict[str, float]:
    """The case's own ``error`` of summary.json."""
    return {"error": summary["error"]}


def read_hydrostatic_3d(directory: str, summary: dict) -> dict[str, float]:
    return {"pressure_rms": summary["pressure_rms_relative"],
            "max_speed": summary["max_speed"] / summary["sqrt_gH"]}


def read_dam_break_3d(directory: str, summary: dict) -> dict[str, float]:
    """The front against the 2D case's data (the 3D box is a wide)."""
    return {"front_max": read_dam_break(directory, summary)["front_max"]}


DEFAULTS = {"cases": ()}

SET: tuple[Entry, ...] = (
    Entry("lobovsky",
          (Measure("arrival", f"first reading >= {ARRIVAL_LEVEL:g} rho g H of the 3 mm "
                   "sensor, t sqrt(g/H)", "Lobovsky et al. (2014), sensor 1", unit="t*"),
           Measure("run_up_30mm", "30 mm sensor, mean over t* 3.5-5.5", "Lobovsky et al. "
                   "(2014)", unit="ρgH"),
           Measure("low", "lowest sensor reading after t* = 2.3", "no negative pressure",
                   unit="ρgH")),
          read_lobovsky, DEFAULTS),
    Entry("jet_impact",
          (Measure("stagnation", "stagnation pressure, relative error", "½ ρ U²"),
           Measure("force_central", "force on the wall clear of the outlets, relative "
                   "error", "ρ U² b"),
           Measure("force", "force on the whole wall, relative error", "ρ U² b")),
          read_jet, DEFAULTS),
    Entry("poiseuille_3d",
          (Measure("error", "u over the particles at the end, L2 error / steady u_max",
                   "Morris et al. (1997) start-up series"),),
          read_error, DEFAULTS),
    Entry("drop_3d",
          (Measure("error", "largest semi-axis error at the end", "the ellipsoid ODE"),),
          read_error, DEFAULTS),
    Entry("hydrostatic_3d",
          (Measure("pressure_rms", "particle pressures at the end, RMS error / "
                   "(rho0 g H)", "rho0 g (H - z)"),
           Measure("max_speed", "max speed at the end / sqrt(g H)", "rest")),
          read_hydrostatic_3d, DEFAULTS),
    Entry("dam_break_3d",
          (Measure("front_max", "surge front Z = x/a at the data's T, largest "
                   "\\|Z - Z_exp\\|", "Koshizuka & Oka (1996)", unit="a"),),
          read_dam_break_3d, DEFAULTS),
)
