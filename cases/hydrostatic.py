"""Hydrostatic tank: water at rest in an open tank (walls left, right and
bottom), initialised with the hydrostatic density (65).

Checks (summary.json): ``max_speed`` (should stay below 1 % of sqrt(g H)),
``bottom_pressure`` -- a least-squares line p(y) through the particles of the
middle half of the tank, without the rows within 1.5 dx of the bottom and
the surface, evaluated at the bottom of the water -- against
``bottom_pressure_exact = rho0 g H``; the bottom row's own mean pressure is
``bottom_row_pressure`` (vs ``bottom_row_pressure_exact``).
"""
from __future__ import annotations

import numpy as np

from gsph import fluid, options
from gsph.case import (CaseSetup, lattice, lattice_count, tank_count, tank_nodes_count,
                       wall_gap)
from gsph.walls import tank, tank_boundary_nodes, tank_facets

P = "gsph_hydrostatic_"
options.declare(P + "width", float, 1.0, "tank width [m]", group="case hydrostatic", positive=True)
options.declare(P + "depth", float, 0.5, "water depth H [m]", group="case hydrostatic", positive=True)
options.declare(P + "ny", int, 25, "particles across the depth (times -gsph_resolution)",
                group="case hydrostatic", positive=True)
options.declare(P + "end_time", float, 1.0, "final time [s]", group="case hydrostatic", positive=True)
options.declare(P + "output_every", float, 0.1, "output interval [s]", group="case hydrostatic", positive=True)
options.declare(P + "rho0", float, 1000.0, "water density [kg/m^3]", group="case hydrostatic", positive=True)
options.declare(P + "mu", float, 1e-3, "dynamic viscosity [kg/(m s)]", group="case hydrostatic", nonnegative=True)

G = 9.81
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "ny",)


def particle_count(opts: dict) -> int:
    """Fluid and wall particles and boundary nodes of :func:`setup`."""
    W, H = options.get(P + "width"), options.get(P + "depth")
    ny = int(round(options.get(P + "ny") * opts["resolution"]))
    if ny < 1:
        return 0
    dx = H / ny
    gap = wall_gap(opts, dx)
    W = max(1, int(round((W - 2.0 * gap + dx) / dx))) * dx + 2.0 * gap - dx
    return (lattice_count(0.0, W - 2.0 * gap + dx, 0.0, H, dx)
            + tank_count(W, 1.2 * H, dx * opts["wall_spacing_ratio"])
            + tank_nodes_count(W, 1.2 * H, dx, gap, opts["hdx"]))


def setup(opts: dict) -> CaseSetup:
    W = options.get(P + "width")
    H = options.get(P + "depth")
    ny = int(round(options.get(P + "ny") * opts["resolution"]))
    rho0 = options.get(P + "rho0")
    mu = options.get(P + "mu") if opts["viscosity"] < 0 else opts["viscosity"]
    if ny < 1:
        raise options.OptionError(f"-{P}ny x -gsph_resolution gives {ny} particles")
    dx = H / ny
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * np.sqrt(G * H)
    kappa = fluid.tait_kappa(rho0, c0, opts["gamma"])
    # first particle centres at r0 from the walls: the Lennard-Jones force
    # (113) vanishes at r0, so the initial state starts near equilibrium
    gap = wall_gap(opts, dx)
    # whole particle columns with the same gap at both walls: the tank width
    # is adjusted to nx dx + 2 gap - dx (within dx of -gsph_hydrostatic_width)
    nx = max(1, int(round((W - 2.0 * gap + dx) / dx)))
    W = nx * dx + 2.0 * gap - dx
    x = lattice(gap - 0.5 * dx, W - gap + 0.5 * dx, gap - 0.5 * dx, gap - 0.5 * dx + H, dx)
    y_bottom = gap - 0.5 * dx          # bottom of the water block
    rho = fluid.hydrostatic_density(x[:, 1], y_bottom + H, rho0, kappa, opts["gamma"], G)
    mass = rho * dx * dx
    wx, wn = tank(W, 1.2 * H, dx * opts["wall_spacing_ratio"])
    state = {"max_speed": 0.0}

    def on_step(sim):
        vm = sim.move_velocity
        state["max_speed"] = float(sim.allreduce(
            float(np.sqrt((vm ** 2).sum(1)).max(initial=0.0)), "max"))

    def summary(sim):
        g = sim.gather_fluid()              # every rank's, by id
        xf, r = g["x"], g["rho"]
        p = fluid.tait_pressure(r, rho0, sim.cfg.kappa, sim.cfg.gamma)
        # least-squares line p(y) through the particles of the middle half of
        # the tank, without the rows within 1.5 dx of the bottom and of the
        # free surface (their pressure carries the boundary error of nodal
        # integration; reported apart), evaluated at the bottom of the water
        mid = (xf[:, 0] > 0.25 * W) & (xf[:, 0] < 0.75 * W)
        inner = mid & (xf[:, 1] > y_bottom + 1.5 * dx) & (xf[:, 1] < xf[:, 1].max() - 1.5 * dx)
        slope, icpt = np.polyfit(xf[inner, 1], p[inner], 1)
        bottom_row = mid & (xf[:, 1] < y_bottom + dx)
        # interpolated velocity of the final state, computed by its output
        fl = sim.fields["kind"] == 0
        vel = sim.fields["velocity"][fl]
        pb = float(icpt + slope * y_bottom)
        return {"bottom_pressure": pb,
                "error": abs(pb - rho0 * G * H) / (rho0 * G * H),
                "error_measure": "relative error of the bottom pressure vs rho g H",
                "bottom_pressure_exact": rho0 * G * H,
                "pressure_gradient": float(slope),
                "bottom_row_pressure": float(p[bottom_row].mean()),
                "bottom_row_pressure_exact": float(rho0 * G * (y_bottom + H - xf[bottom_row, 1]).mean()),
                "pressure_gradient_exact": -rho0 * G,
                "max_speed": float(sim.allreduce(
                    float(np.sqrt((vel ** 2).sum(1)).max(initial=0.0)), "max")),
                "max_speed_last_step": state["max_speed"],
                "sqrt_gH": float(np.sqrt(G * H)), "depth": H, "width": W}

    return CaseSetup(name="hydrostatic", dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(0.0, -G), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=rho, fluid_mass=mass, wall_position=wx,
                     wall_normal=wn, wall_facets=tank_facets(W, 1.2 * H),
                     height_scale=H, on_step=on_step,
                     **tank_boundary_nodes(W, 1.2 * H, dx, gap, opts["hdx"]),
                     wall_nodes="freeslip",
                     summary=summary)


