"""Elliptical drop (Monaghan 1994; no walls, no gravity, inviscid): a
circular drop of radius 1, rho0 = 1, initial velocity u = -100 x,
v = 100 y.  The exact semi-axes follow ``dA/dt = A^2 (a^4 - 1)/(a^4 + 1)``,
``da/dt = -a A``, ``A(0) = 100``, ``a(0) = 1``; the semi-major axis (along
y) is ``1/a``.

summary.json: ``semi_major_axis`` (the largest |y| of the particles over its
initial value, times the radius) and ``semi_major_axis_exact``.
The drop is unbounded; its domain box for the blow-up check is 10 radii.
This case's defaults are ``-gsph_scheme leapfrog -gsph_cfl 0.5`` (given
options win).
"""
from __future__ import annotations

import numpy as np

from gsph import options
from gsph.case import CaseSetup, lattice

P = "gsph_elliptical_drop_"
options.declare(P + "dx", float, 0.025, "particle spacing [m] (divided by -gsph_resolution)",
                group="case elliptical_drop", positive=True)
options.declare(P + "end_time", float, 0.0076, "final time [s]", group="case elliptical_drop", positive=True)
options.declare(P + "output_every", float, 0.0019, "output interval [s]",
                group="case elliptical_drop", positive=True)
options.declare(P + "c0", float, 1400.0, "sound speed [m/s] (as PySPH's example)",
                group="case elliptical_drop", positive=True)
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "dx",)


def particle_count(opts: dict) -> int:
    """The particles of :func:`setup`: the lattice points in the unit disc
    (its area over dx^2, to a perimeter's worth)."""
    dx = options.get(P + "dx") / opts["resolution"]
    return int(np.pi / (dx * dx))


def exact_semi_major_axis(t: float, A0: float = 100.0, n: int = 20000) -> float:
    """RK4 integration of the Monaghan ODE for (A, a); returns 1/a(t)."""
    def f(A, a):        # (dA/dt, da/dt); scalars, not arrays: 20000 steps
        a4 = a ** 4
        return A * A * (a4 - 1.0) / (a4 + 1.0), -a * A
    A, a = float(A0), 1.0
    dt = t / n
    for _ in range(n):
        k1 = f(A, a)
        k2 = f(A + 0.5 * dt * k1[0], a + 0.5 * dt * k1[1])
        k3 = f(A + 0.5 * dt * k2[0], a + 0.5 * dt * k2[1])
        k4 = f(A + dt * k3[0], a + dt * k3[1])
        A = A + dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        a = a + dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return 1.0 / a


def setup(opts: dict) -> CaseSetup:
    # The leapfrog at CFL 0.5 (given options win): a quarter of the
    # predictor-corrector's steps at its 0.125, with a semi-axis error no
    # larger at -gsph_resolution 1 and 2 and less energy drift; it runs to
    # 0.8 (docs/benchmarks.md, "Choosing gsph's options").
    options.case_default(opts, "scheme", "leapfrog")
    if opts["scheme"] == "leapfrog":
        options.case_default(opts, "cfl", 0.5)
    dx = options.get(P + "dx") / opts["resolution"]
    R = 1.0
    x = lattice(-R, R, -R, R, dx)
    x = x[(x ** 2).sum(1) <= R * R]
    if len(x) < 1:
        raise options.OptionError(f"-{P}dx {dx}: no particle inside the drop")
    rho0 = 1.0
    mass = np.full(len(x), rho0 * dx * dx)
    vel = np.column_stack([-100.0 * x[:, 0], 100.0 * x[:, 1]])
    c0 = opts["c0"] if opts["c0"] > 0 else options.get(P + "c0")
    y0 = float(np.abs(x[:, 1]).max())

    def summary(sim):
        xf, _, _ = sim.state()      # this rank's particles
        t = sim.time
        b = float(sim.allreduce(float(np.abs(xf[:, 1]).max(initial=0.0)), "max")) / y0 * R
        ex = exact_semi_major_axis(t)
        return {"semi_major_axis": b, "semi_major_axis_exact": ex,
                "semi_major_axis_error": abs(b - ex) / ex,
                "error": abs(b - ex) / ex,
                "error_measure": "relative error of the semi-major axis"}

    return CaseSetup(name="elliptical_drop", dx=dx, rho0=rho0, c0=c0,
                     mu=0.0 if opts["viscosity"] < 0 else opts["viscosity"],
                     gravity=(0.0, 0.0), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=vel,
                     fluid_density=np.full(len(x), rho0), fluid_mass=mass,
                     height_scale=R, summary=summary,
                     domain=(-10 * R, 10 * R, -10 * R, 10 * R))
