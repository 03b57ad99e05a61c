"""A dam break against a box on the floor, in 3D: the geometry of SPHERIC
Test 2 (Kleefsman et al. 2005), written with the geometry API (z up):

    gsph -gsph_case path/to/obstacle_3d.py

A tank 3.22 x 1 x 1 m; a water column 1.228 m long, the tank's width and
0.55 m high at its far end (x from 1.992 m), released at t = 0; the box
``obstacle_box.stl`` beside this file, 0.161 x 0.403 x 0.161 m, its near
face at x = 0.6635 m, centred across the width.  The tank's walls and the
box are Lennard-Jones wall particles; ``forces.csv`` has the force on each
wall of the tank (``xmin`` ... ``zmin``) and on the box (``other``).  The
default spacing is coarse (5 cm: about 5,400 fluid particles); the
experiment's pressures and water heights are not in the project's data.
"""
import os

from gsph import case_api

#: the space dimension (the memory check before the set-up reads it)
DIMENSION = 3

HERE = os.path.dirname(os.path.abspath(__file__))
SPEC = dict(
    name="obstacle_3d",
    spacing=0.05,                                   # dx at -gsph_resolution 1 [m]
    tank=(3.22, 1.0, 1.0),                          # length, width, wall height [m]
    column=((1.992, 0.0, 0.0), (3.22, 1.0, 0.55)),  # the water's box (lo, hi) [m]
    obstacles=[os.path.join(HERE, "obstacle_box.stl")],
    end_time=1.0, output_every=0.05)


def setup(opts):
    return case_api.dam_break_case_3d(opts, **SPEC)


def particle_count(opts):
    return case_api.dam_break_particle_count_3d(opts, **SPEC)
