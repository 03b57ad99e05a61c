"""Start-up plane Poiseuille flow (Morris, Fox & Zhu 1997): fluid at rest
between two no-slip walls ``y = 0`` and ``y = d``, periodic in x, driven from
t = 0 by a body force ``F`` along x.

Series solution:
``u(y, t) = F/(2 nu) y (d - y)
 - sum_n 4 F d^2 / (nu pi^3 (2n+1)^3) sin((2n+1) pi y/d) exp(-(2n+1)^2 pi^2 nu t/d^2)``,
steady ``u_max = F d^2/(8 nu)``.

Defaults (Morris et al.): d = 1e-3 m, nu = 1e-6 m^2/s, rho0 = 1000, F = 1e-4
m/s^2 (u_max = 1.25e-5 m/s), 20 particles across, a periodic length of half
the width, c0 = 10 u_max, to t = 1 s (about 10 viscous times d^2/(pi^2 nu)).

Walls: the paper's boundary particles (normal Lennard-Jones forces
(111)-(113)) at y = 0 and y = d, and, for the no-slip condition, rows of
*fixed boundary nodes* beyond each wall (spacing dx, as far as the kernel
support reaches): nodes of the approximation whose velocity parameters are
the antisymmetric extension of the fluid's across the wall, and the
reflections of the particles near a wall as extra quadrature points
(-gsph_wall_nodes, docs/guide.md, "Boundaries"): the essential condition through the
approximation instead of the penalty (90)-(98).

``profile.csv``: ``t, l2_error, u_max, u_max_exact`` at each output (x
velocity of v^ against the series at the particles, L2 over the particles
relative to the steady centre-line speed u_max); summary.json: ``error``
(that L2 error at the final time), ``u_max`` and ``u_max_exact``.
"""
from __future__ import annotations

import math
import os

import numpy as np

from gsph import options
from gsph.case import CaseSetup, lattice
from gsph.output import write_csv
from gsph.walls import wall_polyline

P = "gsph_poiseuille_"
GRP = "case poiseuille"
options.declare(P + "width", float, 1e-3, "channel width d [m]", group=GRP, positive=True)
options.declare(P + "length", float, -1.0, "periodic length [m] (not given: d/2; at "
                "least twice the kernel support)", group=GRP, positive=True)
options.declare(P + "ny", int, 20, "particles across the channel (times -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "force", float, 1e-4, "body force per unit mass F along x [m/s^2]",
                group=GRP, positive=True)
options.declare(P + "nu", float, 1e-6, "kinematic viscosity [m^2/s]", group=GRP, positive=True)
options.declare(P + "rho0", float, 1000.0, "density [kg/m^3]", group=GRP, positive=True)
options.declare(P + "end_time", float, 1.0, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.05, "output interval [s]", group=GRP, positive=True)
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "ny",)


def particle_count(opts: dict) -> int:
    """Fluid and wall particles and boundary nodes of :func:`setup`."""
    d = options.get(P + "width")
    ny = int(round(options.get(P + "ny") * opts["resolution"]))
    if ny < 1:
        return 0
    dx = d / ny
    given = options.get(P + "length")
    nx = max(int(round((0.5 * d if given <= 0 else given) / dx)),
             int(math.ceil(4.0 * opts["hdx"])) + 1)
    walls = 2 * max(1, int(round(nx * dx / (dx * opts["wall_spacing_ratio"]))))
    return nx * ny + walls + 2 * int(math.ceil(2.0 * opts["hdx"])) * nx


def exact_u(y, t, d, F, nu, terms: int = 200):
    """The series solution at heights ``y`` and time ``t``."""
    y = np.asarray(y, dtype=float)
    u = F / (2.0 * nu) * y * (d - y)
    for n in range(terms):
        k = 2 * n + 1
        u -= (4.0 * F * d * d / (nu * math.pi ** 3 * k ** 3)
              * np.sin(k * math.pi * y / d) * math.exp(-k * k * math.pi ** 2 * nu * t / (d * d)))
    return u


class Profile:
    """``profile.csv`` and the summary of a channel of width ``d``: at each
    output the L2 error of the x velocity over the particles against
    :func:`exact_u`, relative to the steady ``umax``, and the largest and
    the exact centre-line speeds; ``across`` (3D: the z column) adds the
    largest |velocity| along it, ``w_max`` (0 for the exact flow).  The
    rows travel with a restart."""

    def __init__(self, d, F, nu, umax, length, across=None):
        self.d, self.F, self.nu, self.umax, self.length = d, F, nu, umax, length
        self.across = across
        self.columns = ["t", "l2_error", "u_max", "u_max_exact"] + (
            ["w_max"] if across is not None else [])
        self.rows: list[tuple] = []

    def record(self, sim):
        fl = sim.fields["kind"] == 0
        xf = sim.fields["position"][fl]
        u = sim.fields["velocity"][fl]
        t = sim.time
        ue = exact_u(xf[:, 1], t, self.d, self.F, self.nu)
        centre = float(exact_u(np.array([0.5 * self.d]), t, self.d, self.F, self.nu)[0])
        l2 = float(np.sqrt(((u[:, 0] - ue) ** 2).mean()) / self.umax)
        row = (t, l2, float(u[:, 0].max()), centre)
        if self.across is not None:
            row += (float(np.abs(u[:, self.across]).max()),)
        if self.rows and abs(self.rows[-1][0] - t) < 1e-15:
            self.rows[-1] = row
        else:
            self.rows.append(row)
        write_csv(os.path.join(sim.output_dir, "profile.csv"), self.columns, self.rows)

    def summary(self, sim):
        last = self.rows[-1] if self.rows else (0.0,) * len(self.columns)
        out = {"error": last[1],
               "error_measure": "L2 error of u over the particles / steady u_max",
               "u_max": last[2], "u_max_exact": last[3]}
        if self.across is not None:
            out["w_max"] = last[4]
        out.update(u_max_steady=self.umax, width=self.d, length=self.length)
        return out

    def get_state(self):
        return {"profile": np.array(self.rows, dtype=float).reshape(-1, len(self.columns))}

    def load_state(self, st):
        if "profile" in st:
            self.rows[:] = [tuple(r) for r in
                            np.asarray(st["profile"]).reshape(-1, len(self.columns))]


def setup(opts: dict) -> CaseSetup:
    d = options.get(P + "width")
    ny = int(round(options.get(P + "ny") * opts["resolution"]))
    if ny < 1:
        raise options.OptionError(f"-{P}ny x -gsph_resolution gives {ny} particles")
    dx = d / ny
    given = options.get(P + "length")
    Lx = 0.5 * d if given <= 0 else given
    # whole columns, longer than twice the kernel support (periodic images)
    nx, nmin = int(round(Lx / dx)), int(math.ceil(4.0 * opts["hdx"])) + 1
    if nx < nmin:
        if given > 0:
            raise options.OptionError(
                f"-{P}length {given:g}: shorter than twice the kernel support "
                f"({nmin} columns of {dx:.4g} m)")
        nx = nmin
    Lx = nx * dx                         # whole columns: the lattice is periodic
    F = options.get(P + "force")
    rho0 = options.get(P + "rho0")
    nu = options.get(P + "nu")
    mu = rho0 * nu if opts["viscosity"] < 0 else opts["viscosity"]
    nu = mu / rho0
    umax = F * d * d / (8.0 * nu)
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * umax
    x = lattice(0.0, Lx, 0.0, d, dx)
    mass = np.full(len(x), rho0 * dx * dx)
    # boundary particles (113) along both walls, one period long
    ws = dx * opts["wall_spacing_ratio"]
    bottom, nb = wall_polyline([(0.0, 0.0), (Lx, 0.0)], ws)    # normal +y
    top, nt = wall_polyline([(Lx, d), (0.0, d)], ws)            # normal -y
    keep_b = bottom[:, 0] < Lx - 1e-9 * dx      # one copy of the periodic end point
    keep_t = top[:, 0] > 1e-9 * dx
    wx = np.concatenate([bottom[keep_b], top[keep_t]])
    wn = np.concatenate([nb[keep_b], nt[keep_t]])
    # fixed boundary nodes (no slip): rows at -dx/2, -3dx/2, ... beyond each wall
    reach = 2.0 * opts["hdx"] * dx
    rows = int(math.ceil(reach / dx))
    xs = (np.arange(nx) + 0.5) * dx
    fixed = []
    for r in range(rows):
        for yy in (-(r + 0.5) * dx, d + (r + 0.5) * dx):
            fixed.append(np.column_stack([xs, np.full(nx, yy)]))
    fixed = np.concatenate(fixed)
    mirror = fixed.copy()
    low = fixed[:, 1] < 0
    mirror[low, 1] = -fixed[low, 1]
    mirror[~low, 1] = 2 * d - fixed[~low, 1]
    profile = Profile(d, F, nu, umax, Lx)

    return CaseSetup(name="poiseuille", dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(F, 0.0), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=np.full(len(x), rho0), fluid_mass=mass,
                     wall_position=wx, wall_normal=wn, fixed_position=fixed, fixed_mirror=mirror,
                     fixed_normals=np.stack([np.where(low[:, None], (0.0, 1.0), (0.0, -1.0)),
                                             np.zeros((len(fixed), 2))], axis=1),
                     wall_nodes="noslip",
                     mirror_planes=[((0.0, 0.0), (0.0, 1.0), None),
                                    ((0.0, d), (0.0, -1.0), None)],
                     height_scale=d, on_output=profile.record, summary=profile.summary,
                     periodic=((0.0, Lx), None),
                     domain=(-Lx, 2 * Lx, -d, 2 * d),
                     state=profile.get_state, load_state=profile.load_state)
