"""A 3D drop in a linear velocity field: the elliptical drop of Monaghan
(1994) in three dimensions (no walls, no gravity, inviscid).  A sphere of
radius R = 1, rho0 = 1, starts with u = -w x, v = w y, w_z = 0
(``-gsph_drop_3d_omega`` w, default 100 1/s) and stretches into an
ellipsoid.

The exact solution (derived here; docs/three-dimensions.md): an
incompressible, inviscid fluid whose velocity stays linear,
``u_i = A_i(t) x_i``, bounded by the ellipsoid of semi-axes ``a_i(t)`` with
``p = P(t) (1 - sum_i x_i^2 / a_i^2)`` (zero on the surface).  The momentum
equation, component by component, gives ``dA_i/dt + A_i^2 = 2 P / (rho a_i^2)``;
incompressibility, ``sum_i A_i = 0`` at every time, fixes
``2 P / rho = sum_i A_i^2 / sum_i a_i^-2``; and the surface moves with the
fluid, ``da_i/dt = A_i a_i``.  In 2D (two axes) this is Monaghan's
``dA/dt = A^2 (a^4 - 1)/(a^4 + 1)``.  Here A(0) = (-w, w, 0): the drop
flattens along x, stretches along y, and, as the pressure decelerates
both, ``dA_z/dt = 2 w^2 / 3`` at t = 0 also stretches it along z.

summary.json: ``semi_axes``, those of the ellipsoid with the particles'
second moments (a uniform ellipsoid has ``<x_i^2> = a_i^2 / 5``; the
moments over their initial values, times R, so the lattice's own sphere
counts as R), against ``semi_axes_exact`` (RK4 of the ODE), their
``semi_axis_errors`` and ``error`` (the largest); ``semi_axes_extreme``,
the largest |x|, |y|, |z| over their initial values as the 2D drop
measures, and ``semi_axis_errors_extreme`` (one surface particle's
position: noisier, and it grows with the resolution where the moments'
error falls).
"""
from __future__ import annotations

import numpy as np

from gsph import options
from gsph.case import CaseSetup
from gsph.walls3d import lattice3

P = "gsph_drop_3d_"
GRP = "case drop_3d"
options.declare(P + "dx", float, 0.08, "particle spacing [m] (divided by "
                "-gsph_resolution)", group=GRP, positive=True)
options.declare(P + "omega", float, 100.0, "the initial strain rate w [1/s]", group=GRP,
                positive=True)
options.declare(P + "end_time", float, 0.0076, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.0019, "output interval [s]", group=GRP,
                positive=True)
options.declare(P + "c0", float, 1400.0, "sound speed [m/s] (as the 2D drop's)",
                group=GRP, positive=True)
#: the space dimension (the driver's memory estimate reads it before the set-up)
DIMENSION = 3
SIZE = (P + "dx",)
R = 1.0


def particle_count(opts: dict) -> int:
    """The lattice points in the sphere (its volume over dx^3)."""
    dx = options.get(P + "dx") / opts["resolution"]
    return int(4.0 / 3.0 * np.pi * R ** 3 / dx ** 3)


def ellipsoid_rates(A, a):
    """``(dA/dt, da/dt)`` of the module doc's ODE for strain rates ``A``
    and semi-axes ``a`` (any number of axes)."""
    two_p = (A * A).sum() / (1.0 / (a * a)).sum()       # 2 P / rho
    return -A * A + two_p / (a * a), A * a


def integrate_ellipsoid(A, a, t: float, n: int = 20000):
    """RK4 of :func:`ellipsoid_rates` from strain rates ``A`` and semi-axes
    ``a`` (any number of axes) to ``t``; returns ``(A, a)`` there."""
    A, a = np.asarray(A, dtype=float), np.asarray(a, dtype=float)
    dt = t / n
    for _ in range(n):
        k1 = ellipsoid_rates(A, a)
        k2 = ellipsoid_rates(A + 0.5 * dt * k1[0], a + 0.5 * dt * k1[1])
        k3 = ellipsoid_rates(A + 0.5 * dt * k2[0], a + 0.5 * dt * k2[1])
        k4 = ellipsoid_rates(A + dt * k3[0], a + dt * k3[1])
        A = A + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        a = a + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    return A, a


def exact_semi_axes(t: float, omega: float, n: int = 20000) -> np.ndarray:
    """The semi-axes at ``t`` of a sphere of radius R started with
    A = (-omega, omega, 0)."""
    return integrate_ellipsoid([-omega, omega, 0.0], np.full(3, R), t, n)[1]


def setup(opts: dict) -> CaseSetup:
    dx = options.get(P + "dx") / opts["resolution"]
    omega = options.get(P + "omega")
    x = lattice3((-R, -R, -R), (R, R, R), dx)
    x = x[(x ** 2).sum(1) <= R * R]
    if len(x) < 1:
        raise options.OptionError(f"-{P}dx {dx}: no particle inside the drop")
    rho0 = 1.0
    vel = np.column_stack([-omega * x[:, 0], omega * x[:, 1], np.zeros(len(x))])
    c0 = opts["c0"] if opts["c0"] > 0 else options.get(P + "c0")
    extent0 = np.abs(x).max(0)
    moments0 = (x * x).mean(0)          # equal masses: the mass-weighted mean

    def summary(sim):
        g = sim.gather_fluid()              # every rank's particles
        xf, m = g["x"], g["mass"]
        got = np.sqrt((m[:, None] * xf * xf).sum(0) / m.sum() / moments0) * R
        ext = np.abs(xf).max(0) / extent0 * R
        ex = exact_semi_axes(sim.time, omega)
        err, err_ext = np.abs(got - ex) / ex, np.abs(ext - ex) / ex
        return {"semi_axes": got.tolist(), "semi_axes_exact": ex.tolist(),
                "semi_axis_errors": err.tolist(), "error": float(err.max()),
                "error_measure": "largest relative error of the three semi-axes "
                                 "(second moments)",
                "semi_axes_extreme": ext.tolist(),
                "semi_axis_errors_extreme": err_ext.tolist()}

    return CaseSetup(name="drop_3d", dx=dx, rho0=rho0, c0=c0,
                     mu=0.0 if opts["viscosity"] < 0 else opts["viscosity"],
                     gravity=(0.0, 0.0, 0.0), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=vel,
                     fluid_density=np.full(len(x), rho0),
                     fluid_mass=np.full(len(x), rho0 * dx ** 3), height_scale=R,
                     summary=summary, domain=(-10 * R, 10 * R) * 3,
                     dimension=DIMENSION)
