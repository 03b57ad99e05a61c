"""What the case API derives from a case's geometry and physics alone:
the particle spacing, the sound speed, the wall models of the mesh cases,
and the refusal of a case too large for the memory (:mod:`gsph.case_api`
and :mod:`gsph.case_dam_break` share them)."""
from __future__ import annotations

import numpy as np

from . import geometry

G = 9.81
#: the wall models of the cases of triangle meshes (-gsph_wall_model case):
#: a dam break's tank and obstacles are facets (no wall particles); a tank
#: at rest keeps the particles, on which the cylinder tank stays nearer rest
#: (docs/known-problems.md 14)
TANK_WALLS = "particles"
DAM_BREAK_WALLS = "facets"


def sound_speed(opts: dict, speed: float, height: float, g: float = G) -> float:
    """c0: ``-gsph_c0`` where given, else ten times the larger of the
    expected flow speed and the shallow-water wave speed sqrt(g H), so the
    density varies by about 1 % (the Mach number 0.1 squared)."""
    if opts["c0"] > 0:
        return float(opts["c0"])
    return 10.0 * max(float(speed), float(np.sqrt(g * height)))


def spacing_dx(opts: dict, spacing: float) -> float:
    """The particle spacing: the case's ``spacing`` (m) over
    ``-gsph_resolution``."""
    if not spacing > 0:
        raise geometry.GeometryError(f"spacing {spacing!r}: must be > 0 (m)")
    return float(spacing) / opts["resolution"]


def refuse_oversize(what: str, n: int, opts: dict, dim: int) -> None:
    """A GeometryError where ``n`` particles would not fit in the memory
    available (the driver's estimate, one figure for both)."""
    from solvers import limits
    need, avail = limits.memory_estimate(n, opts, dim=dim), limits.mem_available()
    if avail is not None and need > avail:
        raise geometry.GeometryError(
            f"{what} about {n:.3g} particles, an estimated {need / 2**30:.3g} GiB, more "
            f"than the {avail / 2**30:.3g} GiB of memory available: are the coordinates "
            f"in metres and the spacing what you meant?")
