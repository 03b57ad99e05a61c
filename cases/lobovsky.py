"""The wall-impact dam break of Lobovsky et al. (2014): a column H = 0.3 m high
and 0.6 m long released in a tank 1.61 m long, whose far wall the water hits
at t sqrt(g/H) of about 2.4.

Pressure sensors on the far wall at 3, 15, 30 and 80 mm above the bottom
(``sensors.csv``: ``p_0`` ... ``p_3``, the mean normal traction of the wall
model over a patch :data:`PATCH` high, :mod:`gsph.sensors`), the force on
each wall in ``forces.csv``, and the front in ``front.csv`` as in
``dam_break``, whose set-up this is with these dimensions, and free-slip
ghost boundary nodes behind the walls (``-gsph_wall_nodes freeslip``) besides
the Lennard-Jones wall particles.  It runs to t sqrt(g/H) = 6.  Given
``-gsph_sensors`` replace the four.

The patch: the experiment's transducers are flush-mounted with a sensing
face a few millimetres across; the patch is 5 mm high, half the default
particle spacing, so that the reading is the traction field of the
resolution at hand averaged over a transducer's face (a patch smaller
than a spacing reads the spacing's load spread over it).
"""
from __future__ import annotations

import math

from gsph import options
from gsph.case import CaseSetup

from . import dam_break

P = "gsph_lobovsky_"
GRP = "case lobovsky"
options.declare(P + "height", float, 0.3, "column height H [m]", group=GRP, positive=True)
options.declare(P + "a", float, 0.6, "column length [m]", group=GRP, positive=True)
options.declare(P + "tank_length", float, 1.61, "tank length [m]", group=GRP, positive=True)
options.declare(P + "tank_height", float, 0.6, "tank wall height [m]", group=GRP,
                positive=True)
options.declare(P + "nx", int, 60, "particles along the column length (times "
                "-gsph_resolution)", group=GRP, positive=True)
options.declare(P + "end_time", float, -1.0, "final time [s] (not given: t sqrt(g/H) = 6)",
                group=GRP, positive=True)
options.declare(P + "output_every", float, 0.02, "output interval [s]", group=GRP,
                positive=True)

G = dam_break.G
#: the sensors' heights above the bottom [m], on the far wall
HEIGHTS = (0.003, 0.015, 0.030, 0.080)
#: the sensor patch [m]
PATCH = 0.005
SIZE = (P + "nx",)


def geometry() -> tuple[float, float, float, float]:
    return (options.get(P + "a"), options.get(P + "height"),
            options.get(P + "tank_length"), options.get(P + "tank_height"))


def particle_count(opts: dict) -> int:
    a, H, L, Ht = geometry()
    return dam_break.count(opts, a, H, L, Ht, options.get(P + "nx"))


def sensors(L: float) -> str:
    """The four far-wall sensors as a ``-gsph_sensors`` value."""
    return ";".join(f"{L:g},{y:g},{PATCH:g}" for y in HEIGHTS)


def setup(opts: dict) -> CaseSetup:
    a, H, L, Ht = geometry()
    end = options.get(P + "end_time")
    end = end if end > 0 else 6.0 * math.sqrt(H / G)
    options.case_default(opts, "sensors", sensors(L))
    case = dam_break.build(opts, "lobovsky", P, a, H, L, Ht, options.get(P + "nx"), end,
                           options.get(P + "output_every"), 1000.0, 1e-3)
    case.info.update({"tank_length": L})
    # free-slip ghost nodes: a wall model that carries the pressure to the
    # wall (docs/measurements.md, "Wall loads": with the Lennard-Jones walls
    # alone the sensors' run-up means do not converge)
    case.wall_nodes = "freeslip"
    return case
