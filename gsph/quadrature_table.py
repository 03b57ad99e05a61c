"""Every quadrature variant of the weak form by its ``-gsph_quadrature``
name: nodal (41)-(44) and background cells (45)-(47) of
:mod:`gsph.quadrature`, and the moving points (48)-(54) of
:mod:`gsph.moving_points`."""
from __future__ import annotations

from .moving_points import AttachedQuadrature, NodalStressQuadrature, StressPointQuadrature
from .quadrature import BackgroundQuadrature, NodalQuadrature


def quadratures() -> dict:
    """Every variant by its ``-gsph_quadrature`` name."""
    return {"nodal": NodalQuadrature, "background": BackgroundQuadrature,
            "attached": AttachedQuadrature, "stress_points": StressPointQuadrature,
            "nodal_stress": NodalStressQuadrature}


def make_quadrature(name: str):
    QUADRATURES = quadratures()
    try:
        return QUADRATURES[name]()
    except KeyError:
        raise ValueError(f"-gsph_quadrature {name!r}: unknown; valid choices: "
                         + ", ".join(QUADRATURES)) from None
