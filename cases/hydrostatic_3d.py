"""3D hydrostatic tank: water at rest in an open box (the bottom and four
side walls of boundary particles), initialised with the hydrostatic
density (65); z is up.  As the 2D tank (cases/hydrostatic.py) it has
free-slip boundary nodes behind the walls and the quadrature of the
extended domain (gsph/boundary.py), without which the nodal integration's
boundary error sets the water sloshing (``-gsph_wall_nodes none``).

Checks (summary.json): ``pressure_rms`` -- the RMS over every particle of
its raw Tait pressure minus ``rho0 g (H - z)`` (z from the bottom of the
water) -- against ``rho0 g H`` (``pressure_rms_relative``), the same over
the particles more than 1.5 dx from every wall and from the surface
(``pressure_rms_inner_relative``: what is left without the boundary rows),
and ``max_speed`` of the final interpolated velocity against ``sqrt(g H)``.
"""
from __future__ import annotations

import numpy as np

from gsph import fluid, options
from gsph.case import CaseSetup, wall_gap
from gsph.walls3d import (box_tank_boundary_nodes, box_tank_nodes_count, box_tank_wall_count,
                          box_tank_walls, lattice3, lattice3_count)

P = "gsph_hydrostatic_3d_"
GRP = "case hydrostatic_3d"
options.declare(P + "length", float, 0.2, "tank length along x [m]", group=GRP, positive=True)
options.declare(P + "width", float, 0.2, "tank width along y [m]", group=GRP, positive=True)
options.declare(P + "depth", float, 0.2, "water depth H [m]", group=GRP, positive=True)
options.declare(P + "nz", int, 16, "particles across the depth (times -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "end_time", float, 1.0, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.1, "output interval [s]", group=GRP,
                positive=True)
options.declare(P + "rho0", float, 1000.0, "water density [kg/m^3]", group=GRP,
                positive=True)
options.declare(P + "mu", float, 1e-3, "dynamic viscosity [kg/(m s)]", group=GRP,
                nonnegative=True)

G = 9.81
#: the space dimension (the driver's memory estimate reads it before the set-up)
DIMENSION = 3
SIZE = (P + "nz",)
#: the case's wall model (-gsph_wall_model case)
WALLS = "particles"


def _geometry(opts: dict):
    """dx, the gap, the depth, the tank (sides adjusted to whole particle
    layers with the same gap at both walls, within dx of the options) and
    the fluid block's corners."""
    H = options.get(P + "depth")
    nz = int(round(options.get(P + "nz") * opts["resolution"]))
    if nz < 1:
        raise options.OptionError(f"-{P}nz x -gsph_resolution gives {nz} particles")
    dx = H / nz
    gap = wall_gap(opts, dx)
    sides = []
    for name in ("length", "width"):
        k = max(1, int(round((options.get(P + name) - 2.0 * gap + dx) / dx)))
        sides.append(k * dx + 2.0 * gap - dx)
    L, W = sides
    z0 = gap - 0.5 * dx
    lo = (gap - 0.5 * dx, gap - 0.5 * dx, z0)
    hi = (L - gap + 0.5 * dx, W - gap + 0.5 * dx, z0 + H)
    return dx, gap, H, L, W, lo, hi


def particle_count(opts: dict) -> int:
    """Fluid and wall particles and boundary nodes of :func:`setup`."""
    dx, gap, H, L, W, lo, hi = _geometry(opts)
    return (lattice3_count(lo, hi, dx)
            + box_tank_wall_count(opts, L, W, 1.2 * H, dx * opts["wall_spacing_ratio"], WALLS)
            + box_tank_nodes_count(L, W, 1.2 * H, dx, gap, opts["hdx"]))


def setup(opts: dict) -> CaseSetup:
    dx, gap, H, L, W, lo, hi = _geometry(opts)
    rho0 = options.get(P + "rho0")
    mu = options.get(P + "mu") if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * np.sqrt(G * H)
    kappa = fluid.tait_kappa(rho0, c0, opts["gamma"])
    x = lattice3(lo, hi, dx)
    z0 = lo[2]
    rho = fluid.hydrostatic_density(x[:, 2], z0 + H, rho0, kappa, opts["gamma"], G)
    walls = box_tank_walls(opts, L, W, 1.2 * H, dx * opts["wall_spacing_ratio"], WALLS)

    def summary(sim):
        g = sim.gather_fluid()              # every rank's, by id
        xf, r = g["x"], g["rho"]
        p = fluid.tait_pressure(r, rho0, sim.cfg.kappa, sim.cfg.gamma)
        dev = p - rho0 * G * (z0 + H - xf[:, 2])
        m = 1.5 * dx
        inner = ((xf[:, 0] > lo[0] + m) & (xf[:, 0] < hi[0] - m) & (xf[:, 1] > lo[1] + m)
                 & (xf[:, 1] < hi[1] - m) & (xf[:, 2] > z0 + m)
                 & (xf[:, 2] < xf[:, 2].max() - m))
        fl = sim.fields["kind"] == 0
        vel = sim.fields["velocity"][fl]
        scale = rho0 * G * H
        rms = float(np.sqrt(np.mean(dev ** 2)))
        return {"pressure_rms": rms, "pressure_rms_relative": rms / scale,
                "pressure_rms_inner_relative":
                    float(np.sqrt(np.mean(dev[inner] ** 2))) / scale,
                "error": rms / scale,
                "error_measure": "RMS of the particle pressure minus rho0 g (H - z), "
                                 "over rho0 g H",
                "bottom_pressure_exact": scale,
                "max_speed": float(sim.allreduce(
                    float(np.sqrt((vel ** 2).sum(1)).max(initial=0.0)), "max")),
                "sqrt_gH": float(np.sqrt(G * H)), "depth": H, "length": L, "width": W}

    return CaseSetup(name="hydrostatic_3d", dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(0.0, 0.0, -G), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=rho, fluid_mass=rho * dx ** 3, **walls, height_scale=H,
                     summary=summary, dimension=DIMENSION,
                     **box_tank_boundary_nodes(L, W, 1.2 * H, dx, gap, opts["hdx"]),
                     wall_nodes="freeslip")
