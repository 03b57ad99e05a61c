"""2D Taylor-Green vortex in a periodic square (no walls, no gravity).

Box ``[0, L]^2`` periodic in both directions, ``u = -U cos(2 pi x/L) sin(2 pi y/L)``,
``v = U sin(2 pi x/L) cos(2 pi y/L)``, ``p = -rho0 U^2/4 (cos(4 pi x/L) + cos(4 pi y/L))``
(the density from the Tait law (64) inverted), ``nu = U L / Re``.  The exact
solution keeps this shape with the amplitude ``U exp(-8 pi^2 nu t / L^2)``
(``exp(-8 pi^2 t/Re)`` for U = L = 1).

Defaults: L = 1 m, U = 1 m/s, Re = 100, rho0 = 1, c0 = 10 U, 50 x 50
particles, to t = 1 s.  ``decay.csv`` holds ``t, max_speed, max_speed_exact,
l2_error`` at every output (speed of the interpolated velocity v^ (75));
summary.json: ``max_speed``, ``max_speed_exact``, ``error`` (relative error of
the maximum speed at the final time), ``decay_rate`` (least-squares slope of
log max speed) vs ``decay_rate_exact = -8 pi^2 nu / L^2``, ``l2_velocity_error``
(the L2 error of v^ over the particles relative to the exact amplitude).
"""
from __future__ import annotations

import os

import numpy as np

from gsph import fluid, options
from gsph.case import CaseSetup, lattice
from gsph.output import write_csv

P = "gsph_taylor_green_"
GRP = "case taylor_green"
options.declare(P + "L", float, 1.0, "side of the periodic square [m]", group=GRP, positive=True)
options.declare(P + "U", float, 1.0, "velocity amplitude [m/s]", group=GRP, positive=True)
options.declare(P + "Re", float, 100.0, "Reynolds number U L / nu", group=GRP, positive=True)
options.declare(P + "nx", int, 50, "particles per side (times -gsph_resolution)", group=GRP,
                positive=True)
options.declare(P + "end_time", float, 1.0, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.05, "output interval [s]", group=GRP, positive=True)
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "nx",)


def particle_count(opts: dict) -> int:
    """The particles of :func:`setup` (no walls)."""
    return max(0, int(round(options.get(P + "nx") * opts["resolution"]))) ** 2


def exact_velocity(x, t, L, U, nu):
    k = 2.0 * np.pi / L
    amp = U * np.exp(-2.0 * k * k * nu * t)
    return amp * np.column_stack([-np.cos(k * x[:, 0]) * np.sin(k * x[:, 1]),
                                  np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])])


def setup(opts: dict) -> CaseSetup:
    L = options.get(P + "L")
    U = options.get(P + "U")
    Re = options.get(P + "Re")
    nx = int(round(options.get(P + "nx") * opts["resolution"]))
    if nx < 1:
        raise options.OptionError(f"-{P}nx x -gsph_resolution gives {nx} particles")
    dx = L / nx
    rho0 = 1.0
    nu = U * L / Re
    mu = rho0 * nu if opts["viscosity"] < 0 else opts["viscosity"]
    nu = mu / rho0
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * U
    kappa = fluid.tait_kappa(rho0, c0, opts["gamma"])
    x = lattice(0.0, L, 0.0, L, dx)
    k = 2.0 * np.pi / L
    p = -0.25 * rho0 * U * U * (np.cos(2 * k * x[:, 0]) + np.cos(2 * k * x[:, 1]))
    rho = rho0 * (1.0 + p / kappa) ** (1.0 / opts["gamma"])      # (64) inverted
    mass = rho * dx * dx
    vel = exact_velocity(x, 0.0, L, U, nu)
    rows: list[tuple[float, float, float, float]] = []

    def record(sim):
        fl = sim.fields["kind"] == 0
        xf = sim.fields["position"][fl]
        vh = sim.fields["velocity"][fl]
        t = sim.time
        ex = exact_velocity(xf, t, L, U, nu)
        amp = U * np.exp(-2.0 * k * k * nu * t)
        l2 = float(np.sqrt(((vh - ex) ** 2).sum(1).mean()) / amp)
        row = (t, float(np.sqrt((vh ** 2).sum(1)).max()), amp, l2)
        if rows and abs(rows[-1][0] - t) < 1e-12:
            rows[-1] = row
        else:
            rows.append(row)
        write_csv(os.path.join(sim.output_dir, "decay.csv"),
                  ["t", "max_speed", "max_speed_exact", "l2_error"], rows)

    def summary(sim):
        t = np.array([r[0] for r in rows])
        vmax = np.array([r[1] for r in rows])
        rate = float(np.polyfit(t, np.log(vmax), 1)[0]) if len(rows) > 1 else 0.0
        last = rows[-1] if rows else (0.0, 0.0, U, 0.0)
        return {"max_speed": last[1], "max_speed_exact": last[2],
                "error": abs(last[1] - last[2]) / last[2],
                "error_measure": "relative error of the maximum speed at the final time",
                "decay_rate": rate, "decay_rate_exact": -2.0 * k * k * nu,
                "l2_velocity_error": last[3], "Re": U * L / nu, "L": L, "U": U}

    def get_state():
        return {"decay": np.array(rows, dtype=float).reshape(-1, 4)}

    def load_state(d):
        if "decay" in d:
            rows[:] = [tuple(r) for r in np.asarray(d["decay"]).reshape(-1, 4)]

    return CaseSetup(name="taylor_green", dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(0.0, 0.0), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=vel, fluid_density=rho,
                     fluid_mass=mass, height_scale=L, on_output=record,
                     summary=summary, periodic=((0.0, L), (0.0, L)),
                     domain=(-L, 2 * L, -L, 2 * L),
                     state=get_state, load_state=load_state)
