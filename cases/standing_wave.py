"""Linear standing gravity wave, against omega^2 = g k tanh(k H).

A case where the mass treatment matters: the period and the damping come
from the free-surface particles, whose row-sum (lumped), consistent or
physical masses differ.

Design (each choice with its reason):

- **Tank**: one wavelength lambda of water over a flat bottom, H deep.  The
  wave is ``eta = A cos(k (x - x_c)) sin(omega t)``, k = 2 pi/lambda, with
  antinodes at x_c = lambda/2 and at x_c -+ lambda/2.  By default
  (``-gsph_standing_wave_tank periodic``) the channel is periodic in x: the
  walls of a closed tank at those two antinodes are symmetry lines of this
  wave, so the flow is the closed tank's second mode, without the walls'
  corners.  Those corners are where a tank at rest with linear MLS starts to
  move over fixed rows of boundary nodes (``-gsph_wall_nodes_layout rows``;
  docs/guide.md, "Boundaries"): there a closed tank of water at rest
  reaches a max speed of 0.016 m/s (a quarter of the wave's A omega) within
  1.2 s at 32 particles per wavelength, the periodic one at most 0.001 m/s
  at 2.4 s.  ``closed`` runs the closed tank: walls at both antinodes, the
  water filling exactly lambda between the fluid's integration boundaries
  (the edges of the particles' cells, ``gap - dx/2`` inside each wall, as
  in ``hydrostatic``).  The tank's odd modes have a node at x_c and do not
  show in eta there.  Free-slip boundary nodes mirror the fluid across the
  bottom (and the walls).
- **Defaults**: lambda = 1 m, H = 0.5 m (k H = pi: deep water,
  tanh(k H) = 0.9963, so the reference hardly depends on where between the
  bottom wall and the first row the effective bottom lies: dx/2 moves omega
  by 2e-4); A = 0.008 m (k A = 0.05: the amplitude correction to a deep-water
  standing wave's frequency is O((k A)^2/8) = 3e-4; A is 0.38 dx at the
  default resolution); 48 particles per wavelength (-gsph_standing_wave_nx),
  24 rows, 1152 fluid particles; c0 = 10 sqrt(g H) (the compressible
  correction to omega is about -(omega/(k c0))^2/4 = -1e-3); mu = 1e-3
  (viscous damping 2 nu k^2 T = 6e-5 per period: the damping measured is the
  method's); 5 periods (-gsph_standing_wave_periods): the end time is that
  many linear periods.
- **Initial condition**: a flat surface at the instant eta = 0 with the
  linear-theory velocity, so the lattice, the masses and the hydrostatic
  density (65) are those of the tank at rest.  With z = y - (y_bottom + H)
  from the still surface, the potential
  ``phi = (g A/omega) cos(k (x - x_c)) cosh(k (z + H))/cosh(k H) cos(omega t)``
  satisfies the kinematic ``eta_t = phi_z`` and dynamic ``phi_t + g eta = 0``
  conditions at z = 0 with the eta above and omega^2 = g k tanh(k H); its
  velocity at t = 0 (:func:`initial_velocity`) is
  ``u = -A omega sin(k (x - x_c)) cosh(k (z + H))/sinh(k H)``,
  ``w =  A omega cos(k (x - x_c)) sinh(k (z + H))/sinh(k H)``:
  div u = 0, w = 0 at the bottom, u = 0 at x_c -+ lambda/2, and the linear
  pressure ``-rho phi_t - rho g z`` is hydrostatic at t = 0.  The velocity
  parameters are v^0 at the particles (``-gsph_init_solve 0`` as the case's
  default): the solve (99) does not reach its rtol 1e-12 on the lattice in
  10,000 GMRES + Jacobi iterations (N near-singular: docs/known-problems.md
  1), and for this harmonic field the two differ by O((k h)^4) inside,
  where the lattice's isotropic second moments multiply the Laplacian,
  zero (with the solve at rtol 1e-6 the run at 32 per wavelength was the
  same to 4 digits).
- **Elevation at the antinode**: the highest fluid particle within dx of
  x_c plus dx/2 (the top of its cell) minus the still-surface height; 0 at
  t = 0.  The top row moves with the displacement dx/2 below the surface,
  so the amplitude seen is ``A sinh(k (H - dx/2))/sinh(k H)``
  (``amplitude_expected``, 0.94 A by default); the period is not affected.
  One value per step in ``elevation.csv`` (``t,eta``).
- **Period and damping**: a least-squares fit of a damped sinusoid
  ``eta = c + a exp(-gamma t) sin(omega t + phi)`` over the whole record
  (:func:`fit_damped_sine`): ``period = 2 pi/omega`` and ``damping_rate =
  gamma period``, the decay of log amplitude per period (0: undamped).  As
  cross-checks, ``period_crossings`` is the mean interval between the
  upward crossings of eta - c, and ``period_early``/``damping_rate_early``
  the same fit over the first two linear periods only.

Measured (docs/cases.md): with the free-slip ghost nodes (the default
layout) the five periods are a clean wave with every mass treatment.  Over
the fixed rows of nodes (``-gsph_wall_nodes_layout rows``) noise grew from
the bottom rows (a growing mode of the rows, docs/guide.md "Boundaries")
and swamped the wave after 1 to 2 periods.

summary.json: ``depth``, ``wavelength``, ``amplitude``, ``period``,
``period_exact``, ``error`` (|period/period_exact - 1|), ``damping_rate``,
``amplitude_fit``, ``amplitude_expected``, ``period_crossings``,
``period_early``, ``damping_rate_early``, ``kH``, ``kA``, ``tank``.
"""
from __future__ import annotations

import math
import os

import numpy as np

from gsph import fluid, options
from gsph.case import (CaseSetup, lattice, lattice_count, polyline_count, tank_count,
                       tank_nodes_count, wall_gap)
from gsph.output import write_csv
from gsph.walls import tank, tank_boundary_nodes, tank_facets, wall_polyline

P = "gsph_standing_wave_"
GRP = "case standing_wave"
options.declare(P + "tank", str, "periodic", "periodic: one wavelength, periodic in x; "
                "closed: walls at the two outer antinodes", choices=("periodic", "closed"),
                group=GRP)
options.declare(P + "wavelength", float, 1.0, "wavelength lambda = the water's length [m]",
                group=GRP, positive=True)
options.declare(P + "depth", float, 0.5, "still-water depth H [m] (to whole rows of "
                "particles)", group=GRP, positive=True)
options.declare(P + "amplitude", float, 0.008, "amplitude A of the surface elevation [m] "
                "(below H/10)", group=GRP, positive=True)
options.declare(P + "nx", int, 48, "particles per wavelength (times -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "periods", float, 5.0, "final time in linear periods 2 pi/omega",
                group=GRP, positive=True)
options.declare(P + "output_every", float, -1.0, "output interval [s] (not given: a "
                "quarter of the linear period)", group=GRP, positive=True)
options.declare(P + "rho0", float, 1000.0, "water density [kg/m^3]", group=GRP, positive=True)
options.declare(P + "mu", float, 1e-3, "dynamic viscosity [kg/(m s)]", group=GRP,
                nonnegative=True)

G = 9.81
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "nx",)
TANK_HEIGHT = 1.2          # closed tank: wall height over the still depth
EARLY = 2.0                # linear periods of the early fit


def omega_exact(k: float, H: float, g: float = G) -> float:
    """Linear dispersion relation of gravity waves, omega^2 = g k tanh(k H)."""
    return float(np.sqrt(g * k * np.tanh(k * H)))


def initial_velocity(x, xc: float, y_surface: float, k: float, H: float, A: float,
                     omega: float) -> np.ndarray:
    """The linear standing wave's velocity at the instant eta = 0 (module
    doc): u = -A omega sin(k x') cosh(k (z+H))/sinh(kH), w = A omega cos(k x')
    sinh(k (z+H))/sinh(kH), x' = x - xc, z = y - y_surface."""
    xp, zH = x[:, 0] - xc, x[:, 1] - y_surface + H
    s = A * omega / np.sinh(k * H)
    return np.column_stack([-s * np.sin(k * xp) * np.cosh(k * zH),
                            s * np.cos(k * xp) * np.sinh(k * zH)])


def fit_damped_sine(t, eta, omega0: float, a0: float):
    """Least-squares fit of eta = c + a exp(-gamma t) sin(omega t + phi),
    started from the linear theory (omega0, a0, no damping); returns
    (a, gamma, omega, phi, c), NaNs where the fit does not converge."""
    from scipy.optimize import curve_fit

    def model(t, a, gamma, omega, phi, c):
        return c + a * np.exp(-gamma * t) * np.sin(omega * t + phi)

    try:
        p, _ = curve_fit(model, t, eta, p0=(a0, 0.0, omega0, 0.0, 0.0), maxfev=20000)
    except RuntimeError:          # no convergence: no sinusoid in the record
        return (float("nan"),) * 5
    a, gamma, omega, phi, c = (float(v) for v in p)
    if a < 0:                     # the same curve with a > 0
        a, phi = -a, phi + np.pi
    return a, gamma, omega, phi, c


def upward_crossings(t, y) -> np.ndarray:
    """Times where y crosses 0 upwards (linear interpolation between samples)."""
    i = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def wave_figures(t, eta, omega: float, a0: float) -> dict:
    """period, damping_rate, amplitude_fit, period_crossings from the
    record (module doc), and the early fit's over t <= EARLY periods."""
    T = 2.0 * np.pi / omega
    out = {}
    for tag, m in (("", t >= 0.0), ("_early", t <= EARLY * T * (1.0 + 1e-9))):
        if t[m][-1] < 0.5 * T:           # too short a record for a period
            a = gamma = om = c = float("nan")
        else:
            a, gamma, om, _, c = fit_damped_sine(t[m], eta[m], omega, a0)
        out["period" + tag] = 2.0 * np.pi / om
        out["damping_rate" + tag] = gamma * 2.0 * np.pi / om
        if not tag:
            up = upward_crossings(t, eta - c)
            out["amplitude_fit"] = a
            out["period_crossings"] = float(np.diff(up).mean()) if len(up) > 1 else float("nan")
    return out


def geometry(opts: dict):
    """lambda, H (whole rows), A, dx, the gap of the first particles to the
    walls, the inset of the integration boundary; raises OptionError on bad
    values."""
    lam, A = options.get(P + "wavelength"), options.get(P + "amplitude")
    nx = int(round(options.get(P + "nx") * opts["resolution"]))
    if nx < 2:
        raise options.OptionError(f"-{P}nx x -gsph_resolution gives {nx} particles "
                                  f"per wavelength")
    dx = lam / nx
    H = max(1, int(round(options.get(P + "depth") / dx))) * dx
    if A >= 0.1 * H:
        raise options.OptionError(f"-{P}amplitude {A!r}: must be below a tenth of the "
                                  f"depth ({0.1 * H:g} m)")
    gap = wall_gap(opts, dx)
    return lam, H, A, dx, gap, gap - 0.5 * dx


def bottom_nodes(lam: float, dx: float, inset: float, hdx: float) -> dict:
    """The periodic channel's free-slip boundary nodes: rows of spacing dx
    below the integration boundary y = inset, as deep as the kernel support
    plus one row, mirrored across it."""
    rows = int(math.ceil(2.0 * hdx)) + 1
    n = int(round(lam / dx))
    X, R = np.meshgrid((np.arange(n) + 0.5) * dx, np.arange(rows), indexing="ij")
    nodes = np.column_stack([X.ravel(), inset - (R.ravel() + 0.5) * dx])
    normals = np.zeros((len(nodes), 2, 2))
    normals[:, 0, 1] = 1.0
    return {"fixed_position": nodes,
            "fixed_mirror": np.column_stack([nodes[:, 0], 2.0 * inset - nodes[:, 1]]),
            "fixed_normals": normals, "mirror_planes": [((0.0, inset), (0.0, 1.0), None)]}


def particle_count(opts: dict) -> int:
    """Fluid and wall particles and boundary nodes of :func:`setup`."""
    try:
        lam, H, _, dx, gap, inset = geometry(opts)
    except options.OptionError:
        return 0
    fluid_n = lattice_count(0.0, lam, 0.0, H, dx)
    ws = dx * opts["wall_spacing_ratio"]
    if options.get(P + "tank") == "periodic":
        return (fluid_n + polyline_count((lam,), ws) - 1
                + (int(math.ceil(2.0 * opts["hdx"])) + 1) * int(round(lam / dx)))
    L = lam + 2.0 * inset
    return (fluid_n + tank_count(L, TANK_HEIGHT * H, ws)
            + tank_nodes_count(L, TANK_HEIGHT * H, dx, gap, opts["hdx"]))


def setup(opts: dict) -> CaseSetup:
    # the initial parameters are v^0 at the particles (module doc)
    options.case_default(opts, "init_solve", False)
    lam, H, A, dx, gap, inset = geometry(opts)
    periodic = options.get(P + "tank") == "periodic"
    rho0 = options.get(P + "rho0")
    mu = options.get(P + "mu") if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * np.sqrt(G * H)
    kappa = fluid.tait_kappa(rho0, c0, opts["gamma"])
    k = 2.0 * np.pi / lam
    omega = omega_exact(k, H)
    period = 2.0 * np.pi / omega
    x0 = 0.0 if periodic else inset          # the water spans [x0, x0 + lambda]
    x = lattice(x0, x0 + lam, inset, inset + H, dx)
    y_surface, xc = inset + H, x0 + 0.5 * lam
    rho = fluid.hydrostatic_density(x[:, 1], y_surface, rho0, kappa, opts["gamma"], G)
    vel = initial_velocity(x, xc, y_surface, k, H, A, omega)
    ws = dx * opts["wall_spacing_ratio"]
    if periodic:
        wx, wn = wall_polyline([(0.0, 0.0), (lam, 0.0)], ws)
        keep = wx[:, 0] < lam - 1e-9 * dx           # one copy of the periodic end
        wx, wn = wx[keep], wn[keep]
        walls = dict(bottom_nodes(lam, dx, inset, opts["hdx"]), periodic=((0.0, lam), None),
                     domain=(-lam, 2.0 * lam, -H, 3.0 * H))
        tank_length = lam
    else:
        tank_length = lam + 2.0 * inset
        wx, wn = tank(tank_length, TANK_HEIGHT * H, ws)
        walls = tank_boundary_nodes(tank_length, TANK_HEIGHT * H, dx, gap, opts["hdx"])
        walls["wall_facets"] = tank_facets(tank_length, TANK_HEIGHT * H)
    every = options.get(P + "output_every")
    a_seen = A * np.sinh(k * (H - 0.5 * dx)) / np.sinh(k * H)

    def elevation(xf, reduce=float) -> float:
        """eta at the antinode (module doc); ``reduce``: the maximum over the ranks."""
        top = reduce(float(xf[np.abs(xf[:, 0] - xc) < dx, 1].max(initial=-np.inf)))
        return top + 0.5 * dx - y_surface

    rows: list[tuple[float, float]] = [(0.0, elevation(x))]

    def on_step(sim):
        xf, _, _ = sim.state()
        rows.append((sim.time, elevation(xf, lambda v: float(sim.allreduce(v, "max")))))

    def on_output(sim):
        write_csv(os.path.join(sim.output_dir, "elevation.csv"), ["t", "eta"], rows)

    def get_state():
        return {"elevation": np.array(rows, dtype=float).reshape(-1, 2)}

    def load_state(d):
        if "elevation" in d:
            rows[:] = [tuple(r) for r in np.asarray(d["elevation"], dtype=float).reshape(-1, 2)]

    def summary(sim):
        t, eta = np.array(rows).T
        fig = wave_figures(t, eta, omega, a_seen)
        return dict(fig, depth=H, wavelength=lam, amplitude=A, kH=k * H, kA=k * A,
                    period_exact=period, tank=options.get(P + "tank"),
                    tank_length=tank_length, amplitude_expected=a_seen,
                    error=abs(fig["period"] / period - 1.0),
                    error_measure="relative error of the fitted period vs 2 pi/omega, "
                                  "omega^2 = g k tanh(k H)")

    return CaseSetup(name="standing_wave", dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(0.0, -G), end_time=options.get(P + "periods") * period,
                     output_every=every if every > 0 else 0.25 * period,
                     fluid_position=x, fluid_velocity=vel, fluid_density=rho,
                     fluid_mass=rho * dx * dx, wall_position=wx, wall_normal=wn,
                     height_scale=H, on_step=on_step, on_output=on_output,
                     wall_nodes="freeslip", summary=summary, **walls,
                     info={"wavelength": lam, "depth": H, "amplitude": A},
                     state=get_state, load_state=load_state)
