"""A drop of water falling at 2 m/s onto water at rest (the paper's
Figures 7-9: rho = 1000, mu = 0.5, about 5539 particles in a domain about
0.1 m wide; detail frame at t = 0.0396 s).

**Chosen** (documented in docs/cases.md): a tank 0.1 m wide with 0.1 m walls
holding a pool 0.05 m deep (hydrostatic (65)); a circular drop of radius
0.01 m whose lowest point is 0.005 m above the surface, falling at 2 m/s;
dx = 0.001 m (4950 + 316 = 5266 fluid particles; ``-gsph_resolution``
scales it); boundary nodes with free slip at the walls (the tank's default,
docs/guide.md, "Boundaries"); c0 = 40 U (80 m/s): the impact's water hammer
drho/rho ~ U/c0; frames at 0.005, 0.01, 0.02, 0.03, 0.0396 and 0.05 s.
summary.json: the depth of the crater (the lowest fluid particle of the
drop) and the highest splash at the end.
"""
from __future__ import annotations

import numpy as np

from gsph import fluid, options
from gsph.case import (CaseSetup, lattice, lattice_count, tank_count, tank_nodes_count,
                       wall_gap)
from gsph.walls import tank, tank_boundary_nodes

P = "gsph_drop_impact_"
GRP = "case drop_impact"
options.declare(P + "width", float, 0.1, "tank width [m]", group=GRP, positive=True)
options.declare(P + "depth", float, 0.05, "pool depth [m]", group=GRP, positive=True)
options.declare(P + "radius", float, 0.01, "drop radius [m]", group=GRP, positive=True)
options.declare(P + "speed", float, 2.0, "drop speed [m/s] (downwards)", group=GRP,
                nonnegative=True)
options.declare(P + "dx", float, 0.001, "particle spacing [m] (divided by -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "mu", float, 0.5, "viscosity [kg/(m s)]", group=GRP, nonnegative=True)
options.declare(P + "end_time", float, 0.05, "final time [s]", group=GRP, positive=True)

G = 9.81
RHO0 = 1000.0
FRAMES = (0.005, 0.01, 0.02, 0.03, 0.0396, 0.05)
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "dx",)


def particle_count(opts: dict) -> int:
    """Fluid and wall particles and boundary nodes of :func:`setup` (the
    drop: its area over dx^2)."""
    W, D = options.get(P + "width"), options.get(P + "depth")
    R = options.get(P + "radius")
    dx = options.get(P + "dx") / opts["resolution"]
    gap = wall_gap(opts, dx)
    W = max(1, int(round((W - 2.0 * gap + dx) / dx))) * dx + 2.0 * gap - dx
    return (lattice_count(0.0, W - 2.0 * gap + dx, 0.0, D, dx) + int(np.pi * R * R / (dx * dx))
            + tank_count(W, 2.0 * D, dx * opts["wall_spacing_ratio"])
            + tank_nodes_count(W, 2.0 * D, dx, gap, opts["hdx"]))


def setup(opts: dict) -> CaseSetup:
    options.paper_case_defaults(opts)
    W, D = options.get(P + "width"), options.get(P + "depth")
    R, U = options.get(P + "radius"), options.get(P + "speed")
    dx = options.get(P + "dx") / opts["resolution"]
    if dx > R:
        raise options.OptionError(f"-{P}dx {dx:g}: coarser than the drop radius {R:g}")
    if 2 * R > W:
        raise options.OptionError(f"-{P}radius {R:g}: the drop does not fit the tank")
    Ht = 2.0 * D
    mu = options.get(P + "mu") if opts["viscosity"] < 0 else opts["viscosity"]
    # the impact's water hammer is drho/rho ~ U/c0: c0 = 40 U keeps the
    # densities within the 3 % the checks allow (10 U gave 4.4 %)
    c0 = opts["c0"] if opts["c0"] > 0 else 40.0 * max(U, np.sqrt(2.0 * G * D))
    kappa = fluid.tait_kappa(RHO0, c0, opts["gamma"])
    gap = wall_gap(opts, dx)
    # whole columns with the same gap at both walls (the tank width follows)
    nx = max(1, int(round((W - 2.0 * gap + dx) / dx)))
    W = nx * dx + 2.0 * gap - dx
    y0 = gap - 0.5 * dx
    pool = lattice(gap - 0.5 * dx, W - gap + 0.5 * dx, y0, y0 + D, dx)
    cx, cy = 0.5 * W, y0 + D + 0.5 * R + R           # lowest point 0.5 R above
    drop = lattice(cx - R, cx + R, cy - R, cy + R, dx)
    drop = drop[((drop - (cx, cy)) ** 2).sum(1) <= R * R]
    x = np.concatenate([pool, drop])
    rho = np.concatenate([fluid.hydrostatic_density(pool[:, 1], y0 + D, RHO0, kappa,
                                                    opts["gamma"], G),
                          np.full(len(drop), RHO0)])
    vel = np.zeros_like(x)
    vel[len(pool):, 1] = -U
    mass = rho * dx * dx
    wx, wn = tank(W, Ht, dx * opts["wall_spacing_ratio"])
    in_drop = np.arange(len(x)) >= len(pool)

    def summary(sim):
        xf = sim.gather_fluid()["x"]        # every rank's, by id
        return {"crater_bottom": float(xf[in_drop, 1].min()),
                "pool_surface_initial": float(y0 + D),
                "splash_top": float(xf[:, 1].max()), "n_drop": int(in_drop.sum()),
                "frame_times": list(FRAMES), "width": W}

    return CaseSetup(name="drop_impact", dx=dx, rho0=RHO0, c0=c0, mu=mu, gravity=(0.0, -G),
                     end_time=options.get(P + "end_time"), output_every=FRAMES[0],
                     output_times=list(FRAMES), png_frames=True,
                     fluid_position=x, fluid_velocity=vel, fluid_density=rho,
                     fluid_mass=mass, wall_position=wx, wall_normal=wn,
                     wall_nodes="freeslip", **tank_boundary_nodes(W, Ht, dx, gap, opts["hdx"]),
                     height_scale=D, summary=summary, domain=(-W, 2 * W, -Ht, 6 * Ht))
