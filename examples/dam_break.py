"""A dam break written as a case file of your own: run it from anywhere with

    gsph -gsph_case path/to/dam_break.py

A water column a x 2a at the left wall of an open tank 4a long, released
at t = 0.  A case file defines ``setup(opts)`` returning a CaseSetup;
``opts`` holds the general options (``-gsph_resolution``, ``-gsph_hdx``, ...).
"""
import numpy as np

from gsph import case_api, fluid
from gsph.case import CaseSetup, lattice, wall_gap
from gsph.walls import tank, tank_boundary_nodes

G, RHO0 = 9.81, 1000.0
A = 0.05                                   # column width [m]


def setup(opts):
    case_api.dam_break_defaults(opts)       # the built-in dam break's scheme
    dx = A / round(10 * opts["resolution"])
    c0 = 10.0 * np.sqrt(2.0 * G * 2 * A)    # ten times the fastest free-fall speed
    kappa = fluid.tait_kappa(RHO0, c0, opts["gamma"])
    gap = wall_gap(opts, dx)                # first particles at the wall force's reach
    x = lattice(gap - dx / 2, gap - dx / 2 + A, gap - dx / 2, gap - dx / 2 + 2 * A, dx)
    rho = fluid.hydrostatic_density(x[:, 1], gap - dx / 2 + 2 * A, RHO0, kappa,
                                    opts["gamma"], G)
    walls, normals = tank(4 * A, 3 * A, dx * opts["wall_spacing_ratio"])
    return CaseSetup(name="my_dam_break", dx=dx, rho0=RHO0, c0=c0, mu=1e-3,
                     gravity=(0.0, -G), end_time=0.2, output_every=0.02,
                     fluid_position=x, fluid_velocity=np.zeros_like(x), fluid_density=rho,
                     fluid_mass=rho * dx * dx, wall_position=walls, wall_normal=normals,
                     height_scale=2 * A,
                     **tank_boundary_nodes(4 * A, 3 * A, dx, gap, opts["hdx"]))
