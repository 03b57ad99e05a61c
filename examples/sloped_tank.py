"""Water at rest in a trapezoidal tank, written with the geometry API:

    gsph -gsph_case path/to/sloped_tank.py

The tank's floor is 1 m long; its left side is vertical, its right side
slopes at 30 degrees from the vertical (the water meets the floor there at
120 degrees, the least angle the ghost nodes' single reflections fill:
docs/cases.md); a block 0.2 m wide and 0.15 m high stands on the floor
under water 0.5 m deep.  The framework derives the
spacing, the wall gap, c0, kappa, the hydrostatic densities, the masses,
the wall particles and the ghost nodes behind every wall
(gsph/case_api.py); summary.json reports the particle pressures' RMS
deviation from rho0 g (H - y) (``error``) and the largest speed.
"""
import math

from gsph import case_api

H = 0.5                                       # water depth [m]
TOP = 0.6                                     # the walls' height [m]
RUN = TOP * math.tan(math.radians(30.0))      # the slope's horizontal run to the top

SPEC = dict(
    name="sloped_tank",
    spacing=0.02,                              # dx at -gsph_resolution 1 [m]
    # the water: the tank's inside up to the still surface (the level is
    # rounded to whole rows of particles)
    fluid=[[(0.0, 0.0), (1.0, 0.0), (1.0 + H * RUN / TOP, H), (0.0, H)]],
    # the tank: one polyline, walked from the left wall's top to the slope's
    walls=[[(0.0, TOP), (0.0, 0.0), (1.0, 0.0), (1.0 + RUN, TOP)]],
    # a block standing on the floor, under water
    obstacles=[[(0.3, 0.0), (0.5, 0.0), (0.5, 0.15), (0.3, 0.15)]],
    end_time=1.0, output_every=0.1)


def setup(opts):
    return case_api.tank_case(opts, **SPEC)


def particle_count(opts):
    return case_api.particle_count(opts, **SPEC)
