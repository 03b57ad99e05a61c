"""Start-up plane Poiseuille flow in 3D: fluid at rest between two no-slip
plates ``y = 0`` and ``y = d``, periodic in x and in z, driven from t = 0 by
a body force ``F`` along x.  The flow is the 2D case's
(:mod:`cases.poiseuille`, Morris, Fox & Zhu 1997), so its exact answer is
the same series, :func:`cases.poiseuille.exact_u` (and the same
:class:`cases.poiseuille.Profile`); the third direction is a
periodic one the solution does not depend on.

Defaults: those of the 2D case (d = 1e-3 m, nu = 1e-6 m^2/s, F = 1e-4
m/s^2, 20 particles across, to t = 1 s), with periodic lengths of half the
width along x and z (at least the 2 x support the periodic images need).

Walls: boundary particles (111)-(113) on both plates and the no-slip
boundary nodes behind them with the reflections of the particles near a
plate as extra quadrature points (-gsph_wall_nodes noslip), as in 2D.

``profile.csv`` and summary.json: as the 2D case (``error`` the L2 error of
u over the particles relative to the steady centre-line speed, ``u_max``
and ``u_max_exact``), and ``w_max``, the largest |u_z| (0 for the exact
flow).
"""
from __future__ import annotations

import math

import numpy as np

from cases.poiseuille import Profile
from gsph import options
from gsph.case import CaseSetup
from gsph.walls3d import lattice3

P = "gsph_poiseuille_3d_"
GRP = "case poiseuille_3d"
options.declare(P + "width", float, 1e-3, "channel width d [m] (the plates' distance)",
                group=GRP, positive=True)
options.declare(P + "length", float, -1.0, "periodic length along x and z [m] (not "
                "given: d/2; at least twice the kernel support)", group=GRP, positive=True)
options.declare(P + "ny", int, 20, "particles across the channel (times -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "force", float, 1e-4, "body force per unit mass F along x [m/s^2]",
                group=GRP, positive=True)
options.declare(P + "nu", float, 1e-6, "kinematic viscosity [m^2/s]", group=GRP, positive=True)
options.declare(P + "rho0", float, 1000.0, "density [kg/m^3]", group=GRP, positive=True)
options.declare(P + "end_time", float, 1.0, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.05, "output interval [s]", group=GRP, positive=True)
DIMENSION = 3
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "ny",)


def _geometry(opts: dict):
    """dx, the width, the columns along x and z and their length."""
    d = options.get(P + "width")
    ny = int(round(options.get(P + "ny") * opts["resolution"]))
    if ny < 1:
        raise options.OptionError(f"-{P}ny x -gsph_resolution gives {ny} particles")
    dx = d / ny
    given = options.get(P + "length")
    n, nmin = int(round((0.5 * d if given <= 0 else given) / dx)), \
        int(math.ceil(4.0 * opts["hdx"])) + 1
    if n < nmin:
        if given > 0:
            raise options.OptionError(
                f"-{P}length {given:g}: shorter than twice the kernel support "
                f"({nmin} columns of {dx:.4g} m)")
        n = nmin
    return dx, d, ny, n, n * dx          # whole columns: the lattice is periodic


def _plate(L: float, y: float, spacing: float, normal_y: float):
    """Boundary particles on the plate at height ``y`` over one period."""
    k = max(1, int(round(L / spacing)))
    s = (np.arange(k) + 0.5) * (L / k)
    X, Z = np.meshgrid(s, s, indexing="ij")
    x = np.column_stack([X.ravel(), np.full(X.size, y), Z.ravel()])
    nrm = np.zeros_like(x)
    nrm[:, 1] = normal_y
    return x, nrm


def _boundary_nodes(d: float, dx: float, n: int, hdx: float) -> dict:
    """No-slip boundary nodes behind both plates (rows at -dx/2, -3dx/2, ...
    as far as the kernel reaches), their mirror points and normals."""
    rows = int(math.ceil(2.0 * hdx))
    s = (np.arange(n) + 0.5) * dx
    X, Z = np.meshgrid(s, s, indexing="ij")
    nodes = []
    for r in range(rows):
        for y in (-(r + 0.5) * dx, d + (r + 0.5) * dx):
            nodes.append(np.column_stack([X.ravel(), np.full(X.size, y), Z.ravel()]))
    nodes = np.concatenate(nodes)
    low = nodes[:, 1] < 0
    mirror = nodes.copy()
    mirror[:, 1] = np.where(low, -nodes[:, 1], 2.0 * d - nodes[:, 1])
    normals = np.zeros((len(nodes), 3, 3))
    normals[:, 0, 1] = np.where(low, 1.0, -1.0)
    return {"fixed_position": nodes, "fixed_mirror": mirror, "fixed_normals": normals,
            "mirror_planes": [((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), None),
                              ((0.0, d, 0.0), (0.0, -1.0, 0.0), None)]}


def particle_count(opts: dict) -> int:
    """Fluid and wall particles and boundary nodes of :func:`setup`."""
    dx, d, ny, n, L = _geometry(opts)
    k = max(1, int(round(L / (dx * opts["wall_spacing_ratio"]))))
    return n * ny * n + 2 * k * k + 2 * int(math.ceil(2.0 * opts["hdx"])) * n * n


def setup(opts: dict) -> CaseSetup:
    dx, d, ny, n, L = _geometry(opts)
    F = options.get(P + "force")
    rho0 = options.get(P + "rho0")
    mu = rho0 * options.get(P + "nu") if opts["viscosity"] < 0 else opts["viscosity"]
    nu = mu / rho0
    umax = F * d * d / (8.0 * nu)
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * umax
    x = lattice3((0.0, 0.0, 0.0), (L, d, L), dx)
    ws = dx * opts["wall_spacing_ratio"]
    bottom, nb = _plate(L, 0.0, ws, 1.0)
    top, nt = _plate(L, d, ws, -1.0)
    profile = Profile(d, F, nu, umax, L, across=2)

    return CaseSetup(name="poiseuille_3d", dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(F, 0.0, 0.0), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=np.full(len(x), rho0), fluid_mass=np.full(len(x), rho0 * dx ** 3),
                     wall_position=np.concatenate([bottom, top]),
                     wall_normal=np.concatenate([nb, nt]),
                     **_boundary_nodes(d, dx, n, opts["hdx"]), wall_nodes="noslip",
                     height_scale=d, on_output=profile.record, summary=profile.summary,
                     periodic=((0.0, L), None, (0.0, L)),
                     domain=(-L, 2 * L, -d, 2 * d, -L, 2 * L), dimension=DIMENSION,
                     state=profile.get_state, load_state=profile.load_state)
