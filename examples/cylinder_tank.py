"""Water at rest in a vertical cylinder tank read from an STL file, written
with the geometry API (3D, z up):

    gsph -gsph_case path/to/cylinder_tank.py

The tank is the closed mesh ``cylinder_tank.stl`` beside this file (radius
0.1 m, 0.3 m high, 32 sides, its floor at z = 0); the water stands 0.2 m
deep.  The framework fills the mesh with the cubic lattice, samples the
Lennard-Jones wall particles on its triangles, mirrors the fluid across its
facets for the ghost nodes and derives the rest
(gsph/case_api.py); summary.json reports the particle pressures' RMS
deviation from rho0 g (H - z) (``error``) and the largest speed.
"""
import os

from gsph import case_api

#: the space dimension (the memory check before the set-up reads it)
DIMENSION = 3

SPEC = dict(
    name="cylinder_tank",
    spacing=0.02,                               # dx at -gsph_resolution 1 [m]
    tank=os.path.join(os.path.dirname(os.path.abspath(__file__)), "cylinder_tank.stl"),
    level=0.2,                                  # the still water's height [m]
    end_time=1.0, output_every=0.1)


def setup(opts):
    return case_api.tank_case_3d(opts, **SPEC)


def particle_count(opts):
    return case_api.tank_particle_count_3d(opts, **SPEC)
