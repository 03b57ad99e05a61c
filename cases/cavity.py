"""Lid-driven cavity: fluid at rest in a closed square whose top wall (the
lid) slides along itself at ``U`` from t = 0, run to a steady state.

The square ``[0, L]^2`` is filled with a lattice of spacing ``dx = L/nx``
(particles half a spacing from the sides); no gravity; ``nu = U L / Re``.
The four sides are no-slip walls of *boundary nodes* (-gsph_wall_nodes,
docs/guide.md, "Boundaries"), with the reflections of the particles near a
side as extra quadrature points: the no-slip sides are the square's edges.
By default the nodes are ghosts, the particles' reflections, whose
parameters are ``2 v_w - v`` across each side (``v_w = (U, 0)`` for the
lid, given as its mirror plane's velocity by :func:`box_planes`; 0 for the
others) and ``v - 2 U`` behind the lid's corners (across the lid first,
then the side: gsph.boundary).  With ``-gsph_wall_nodes_layout rows`` they
are four rows of the lattice continued behind each side and at the corners,
whose parameters are the antisymmetric extension ``v_d = 2 v_w - v^(x_m)``
of the fluid's across the side (the lid's rows do not move), ``2 v_w +
v^(x_m)`` behind a corner (``v_w = (-U, 0)`` at the lid's corners:
:func:`box_nodes`).  The measured centre lines are in docs/validation.md
(the validation set's record) and docs/cases.md.

No Lennard-Jones boundary particles: their force (113) and the shift's rule
next to them (no shift into a wall within a support, gsph/shifting.py)
disturbed the particles along the walls, whose kernel sums the boundary
nodes already complete.  At 30 x 30 with them (first particles at r0) the
densities left [0.85, 1.11] rho0 by t = 1 and the run stopped at t = 2.4 at
the lid's downstream corner; without them they stayed within [0.99, 1.035]
to t = 3.  With the boundary nodes in its sums the particle shift's
free-surface test (``div r / 2``) sees no surface along the walls
(tests/test_cavity.py).  ``wall_crossings``: the most fluid particles
outside the square after any step.

Defaults: L = 1, U = 1, Re = 100, rho0 = 1, c0 = 10 U, 50 x 50 particles.
Steady state (:func:`steady_rate`): at every output, the relative change of
the kinetic energy ``E = sum m |v^|^2 / 2`` per unit time over the last
``-gsph_cavity_steady_window`` against ``-gsph_cavity_steady_tol``; the run
ends at the first output below it (CaseSetup.stop), or at
``-gsph_cavity_end_time``.

Centre lines against Ghia, Ghia & Shin (1982) (``cases/data/``): u(y) on
x = L/2 and v(x) on y = L/2 at Ghia's points, each value that of a
least-squares plane through the output's particle velocities (v^ of the
fluid particles) within a square window of half-width 2 dx about the point
(:func:`centerline`): exact for a linear field; at a wall the plane of the
two rows of particles next to it, extrapolated to it.  Files:
``kinetic_energy.csv`` (``t, E, rate``) at every output,
``centerline_u.csv`` (``y, u_ghia, u_gsph``) and ``centerline_v.csv``
(``x, v_ghia, v_gsph``) at the end, in units of L and U.  summary.json:
``u_max_deviation``, ``v_max_deviation`` (max |gsph - Ghia| / U over each
line's points), ``error`` (the larger), ``steady``, ``steady_time``,
``steady_rate``, ``wall_crossings``.
"""
from __future__ import annotations

import math
import os

import numpy as np

from gsph import options
from gsph.case import CaseSetup, lattice
from gsph.output import write_csv

P = "gsph_cavity_"
GRP = "case cavity"
options.declare(P + "L", float, 1.0, "side of the square [m]", group=GRP, positive=True)
options.declare(P + "U", float, 1.0, "lid speed [m/s]", group=GRP, positive=True)
options.declare(P + "Re", float, 100.0, "Reynolds number U L / nu", group=GRP, positive=True)
options.declare(P + "nx", int, 50, "particles per side (times -gsph_resolution)", group=GRP,
                positive=True)
options.declare(P + "steady_tol", float, 2e-3, "steady state: relative change of the "
                "kinetic energy per unit time (1/s, over -gsph_cavity_steady_window) "
                "below which the run ends, tested at the outputs", group=GRP, positive=True)
options.declare(P + "steady_window", float, 5.0, "time over which the kinetic "
                "energy's change is taken for the steady-state test [s]", group=GRP,
                positive=True)
options.declare(P + "end_time", float, 40.0, "final time if no steady state before [s]",
                group=GRP, positive=True)
options.declare(P + "output_every", float, 0.5, "output interval [s] (the steady-state "
                "test runs at the outputs)", group=GRP, positive=True)
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "nx",)

RHO0 = 1.0
GHIA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data",
                    "ghia1982_re100_centerlines.csv")
#: the centre-line window: half-width in dx of the square about each point
#: (two rows of particles next to a wall, whose plane is extrapolated to it)
WINDOW = 2.0


def ghia():
    """Ghia et al.'s Re = 100 centre lines: (y, u) on x = 0.5 and (x, v) on
    y = 0.5, each an (n, 2) array, in units of L and U."""
    lines = {"u_vs_y": [], "v_vs_x": []}
    with open(GHIA) as f:
        for row in f:
            if row.startswith("#") or row.startswith("line"):
                continue
            name, coord, value = row.strip().split(",")
            lines[name].append((float(coord), float(value)))
    return np.array(lines["u_vs_y"]), np.array(lines["v_vs_x"])


def _rows(hdx: float) -> int:
    """Rows of boundary nodes behind each side: the support and one more."""
    return int(math.ceil(2.0 * hdx)) + 1


def particle_count(opts: dict) -> int:
    """Fluid particles and boundary nodes of :func:`setup`."""
    nx = int(round(options.get(P + "nx") * opts["resolution"]))
    if nx < 1:
        return 0
    rows = _rows(opts["hdx"])
    return nx * nx + 4 * rows * nx + 4 * rows * rows


def box_nodes(L: float, dx: float, rows: int, U: float):
    """Boundary nodes behind the four sides of ``[0, L]^2`` and its corners:
    ``rows`` rows of the fluid's lattice (spacing dx, half a spacing from the
    sides), with their mirror points (the reflection across the side, or
    through the corner), wall normals (n x 2 x 2: one and a zero, two at a
    corner) and wall velocities: ``(U, 0)`` behind the lid ``y = L``, and
    behind its two corners ``(-U, 0)``, the lid's reflected across the side
    wall, so that the corner nodes' ``2 v_w + v^(x_m)`` (gsph.boundary)
    continue the lid's nodes oddly across the side wall: the side walls stay
    impermeable up to the lid."""
    n = int(round(L / dx))
    c = (np.arange(n) + 0.5) * dx                 # along a side
    d = (np.arange(rows) + 0.5) * dx              # behind it
    A, D = (a.ravel() for a in np.meshgrid(c, d, indexing="ij"))
    D1, D2 = (a.ravel() for a in np.meshgrid(d, d, indexing="ij"))
    z = np.zeros(2)
    ex, ey = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    parts = [  # nodes, mirrors, (first, second normal), v_w along x
        (np.c_[A, -D], np.c_[A, D], (ey, z), 0.0),                      # bottom
        (np.c_[A, L + D], np.c_[A, L - D], (-ey, z), U),                # lid
        (np.c_[-D, A], np.c_[D, A], (ex, z), 0.0),                      # left
        (np.c_[L + D, A], np.c_[L - D, A], (-ex, z), 0.0),              # right
        (np.c_[-D1, -D2], np.c_[D1, D2], (ex, ey), 0.0),                # corners
        (np.c_[L + D1, -D2], np.c_[L - D1, D2], (-ex, ey), 0.0),
        (np.c_[-D1, L + D2], np.c_[D1, L - D2], (ex, -ey), -U),
        (np.c_[L + D1, L + D2], np.c_[L - D1, L - D2], (-ex, -ey), -U),
    ]
    nodes = np.concatenate([p[0] for p in parts])
    mirrors = np.concatenate([p[1] for p in parts])
    normals = np.concatenate([np.repeat(np.stack(p[2])[None], len(p[0]), axis=0)
                              for p in parts])
    vel = np.concatenate([np.tile((p[3], 0.0), (len(p[0]), 1)) for p in parts])
    return nodes, mirrors, normals, vel


def box_planes(L: float, U: float = 0.0) -> tuple[list, list]:
    """The mirror lines of :func:`box_nodes` (left, bottom, right, lid: point,
    normal into the fluid, extent along the tangent, velocity along itself)
    and their corners."""
    rest, lid = (0.0, 0.0), (U, 0.0)
    planes = [((0.0, 0.0), (1.0, 0.0), (0.0, L), rest),
              ((0.0, 0.0), (0.0, 1.0), (-L, 0.0), rest),
              ((L, 0.0), (-1.0, 0.0), (-L, 0.0), rest),
              ((0.0, L), (0.0, -1.0), (0.0, L), lid)]
    return planes, [(0, 1), (2, 1), (0, 3), (2, 3)]


def centerline_sums(x, u, across: int, at: float, points, half: float) -> np.ndarray:
    """The normal equations (k x 3 x 4: ``[A^T A | A^T u]``) of the plane
    ``u = a + b (x_across - at) + c (x_along - s)`` fitted to the values
    ``u`` at ``x`` within the square of half-width ``half`` about each point
    ``(at, s)`` of ``points`` (s along the line); additive over ranks."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    out = np.zeros((len(points), 3, 4))
    ra = x[:, across] - at
    inband = np.abs(ra) < half
    for k, s in enumerate(points):
        rs = x[:, 1 - across] - s
        m = inband & (np.abs(rs) < half)
        B = np.column_stack([np.ones(m.sum()), ra[m], rs[m]])
        out[k, :, :3] = B.T @ B
        out[k, :, 3] = B.T @ u[m]
    return out


def centerline_solve(sums: np.ndarray) -> np.ndarray:
    """The intercepts ``a`` of :func:`centerline_sums` (nan where the
    window's points do not fix a plane)."""
    out = np.full(len(sums), np.nan)
    for k, S in enumerate(sums):
        M = S[:, :3]
        if M[0, 0] >= 3 and np.linalg.cond(M) < 1e10:      # three points at least
            out[k] = np.linalg.solve(M, S[:, 3])[0]
    return out


def centerline(x, u, across: int, at: float, points, half: float) -> np.ndarray:
    """One rank's :func:`centerline_sums` solved: the value of a
    least-squares plane through ``u`` within the window at each point."""
    return centerline_solve(centerline_sums(x, u, across, at, points, half))


def steady_rate(energy, t: float, E: float, window: float) -> float:
    """The relative change of the kinetic energy per unit time over the
    last ``window`` (s): ``|E(t) - E(t')| / (E(t) (t - t'))`` with ``t'`` the
    latest of the earlier outputs ``energy`` (rows ``(t, E, ...)``) at
    least ``window`` before ``t``; nan before a whole window has passed."""
    earlier = [r for r in energy if r[0] <= t - window * (1.0 - 1e-9)]
    if not earlier or E <= 0.0:
        return math.nan
    t1, E1 = earlier[-1][0], earlier[-1][1]
    return abs(E - E1) / (E * (t - t1))


def setup(opts: dict) -> CaseSetup:
    L, U, Re = options.get(P + "L"), options.get(P + "U"), options.get(P + "Re")
    nx = int(round(options.get(P + "nx") * opts["resolution"]))
    if nx < 1:
        raise options.OptionError(f"-{P}nx x -gsph_resolution gives {nx} particles")
    dx = L / nx
    nu = U * L / Re
    mu = RHO0 * nu if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * U
    tol, window = options.get(P + "steady_tol"), options.get(P + "steady_window")
    x = lattice(0.0, L, 0.0, L, dx)
    nodes, mirrors, normals, vel = box_nodes(L, dx, _rows(opts["hdx"]), U)
    planes, corners = box_planes(L, U)
    u_ref, v_ref = ghia()
    energy: list[tuple[float, float, float]] = []
    done = {"steady": False, "crossings": 0}

    def on_step(sim):
        xf, _, _ = sim.state()
        out = (xf < 0.0) | (xf > L)
        done["crossings"] = max(done["crossings"],
                                int(sim.allreduce(int(out.any(axis=1).sum()))))

    def local_fields(sim):
        """This rank's fluid particles in the last output: positions,
        interpolated velocities v^ (75), masses."""
        f = sim.fields
        fl = np.asarray(f["kind"]).ravel() == 0
        return (np.asarray(f["position"])[fl], np.asarray(f["velocity"])[fl],
                np.asarray(f["mass"]).ravel()[fl])

    def lines(sim):
        """u on x = L/2 and v on y = L/2 at Ghia's points (units of U)."""
        xs, vs, _ = local_fields(sim)
        half = WINDOW * dx
        su = centerline_sums(xs, vs[:, 0], 0, 0.5 * L, u_ref[:, 0] * L, half)
        sv = centerline_sums(xs, vs[:, 1], 1, 0.5 * L, v_ref[:, 0] * L, half)
        both = sim.allreduce(np.concatenate([su, sv]))
        return (centerline_solve(both[:len(su)]) / U, centerline_solve(both[len(su):]) / U)

    def record(sim):
        _, vf, m = local_fields(sim)
        E = float(sim.allreduce(float(0.5 * (m * (vf ** 2).sum(1)).sum())))
        t = sim.time
        if energy and abs(energy[-1][0] - t) < 1e-9 * max(1.0, t):
            energy.pop()                          # the same output again (a restart)
        energy.append((t, E, steady_rate(energy, t, E, window)))
        write_csv(os.path.join(sim.output_dir, "kinetic_energy.csv"), ["t", "E", "rate"],
                  energy)

    def stop(sim):
        done["steady"] = bool(energy and energy[-1][2] < tol)
        return done["steady"]

    def summary(sim):
        u, v = lines(sim)
        du, dv = np.abs(u - u_ref[:, 1]), np.abs(v - v_ref[:, 1])
        if sim.output_dir is not None:
            write_csv(os.path.join(sim.output_dir, "centerline_u.csv"),
                      ["y", "u_ghia", "u_gsph"], np.column_stack([u_ref, u]))
            write_csv(os.path.join(sim.output_dir, "centerline_v.csv"),
                      ["x", "v_ghia", "v_gsph"], np.column_stack([v_ref, v]))
        last = energy[-1] if energy else (sim.time, 0.0, math.nan)
        return {"u_max_deviation": float(du.max()), "v_max_deviation": float(dv.max()),
                "error": float(max(du.max(), dv.max())),
                "error_measure": "max |centre-line velocity - Ghia et al. (1982)| / U "
                                 "over both lines' points",
                "centerline_method": f"value at each point of the least-squares plane "
                                     f"through the output velocities of the fluid "
                                     f"particles within {WINDOW:g} dx of it (square "
                                     f"window; extrapolated at the walls)",
                "steady": done["steady"], "steady_time": last[0] if done["steady"] else None,
                "steady_rate": None if math.isnan(last[2]) else last[2],
                "steady_tol": tol, "steady_window": window, "kinetic_energy": last[1],
                "wall_crossings": done["crossings"],
                "Re": U * L / (mu / RHO0), "L": L, "U": U}

    def get_state():
        return {"energy": np.array(energy, dtype=float).reshape(-1, 3),
                "crossings": np.array(done["crossings"])}

    def load_state(st):
        if "energy" in st:
            energy[:] = [tuple(r) for r in np.asarray(st["energy"]).reshape(-1, 3)]
            done["crossings"] = int(st["crossings"])

    return CaseSetup(name="cavity", dx=dx, rho0=RHO0, c0=c0, mu=mu, gravity=(0.0, 0.0),
                     end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=np.full(len(x), RHO0), fluid_mass=np.full(len(x),
                                                                             RHO0 * dx * dx),
                     fixed_position=nodes,
                     fixed_mirror=mirrors, fixed_normals=normals, fixed_velocity=vel,
                     wall_nodes="noslip", mirror_planes=planes, mirror_corners=corners,
                     height_scale=L, on_step=on_step, on_output=record, stop=stop, summary=summary,
                     domain=(-L, 2 * L, -L, 2 * L), state=get_state, load_state=load_state)
