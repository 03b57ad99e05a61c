"""A steady free jet on a wall: the exact answer of the wall loads.

A jet of width b and speed U (no gravity) leaves an inlet (the velocity
inlet of :class:`gsph.walls.Inlet`) and hits a wall normally, a distance
``-gsph_jet_impact_gap`` downstream; the water turns, runs along the wall
and leaves through two outlets at its ends.  Once steady, the wall takes
the jet's whole momentum flux, ``F = rho U^2 b`` per unit depth, and the
stagnation point reads Bernoulli's ``p = rho U^2 / 2``.

The wall is the plane y = 0 facing -y, with free-slip ghost boundary nodes
behind it and Lennard-Jones wall particles on it.  Sensor 0 (b/4 wide) sits
at the stagnation point; sensor 1 covers the wall but the last 2b before
each outlet, where the particles next to the outlet, short of their
downstream neighbours, are in tension and pull on the wall.
``summary.json`` reports over the last half of the run (``forces.csv``
rows every ``-gsph_force_every``, 0.1 ms by default): ``wall_force``, the
mean of F_y on the whole wall, ``wall_force_error`` its relative error
against ``wall_force_exact``; ``wall_force_central`` (sensor 1's mean times
its length) and its error; ``stagnation_pressure`` (sensor 0's mean) and
its error.
"""
from __future__ import annotations

import os

import numpy as np

from gsph import options
from gsph.case import CaseSetup, wall_gap
from gsph.kernels import SUPPORT
from gsph.walls import Inlet, Outlet, wall_polyline

P = "gsph_jet_impact_"
GRP = "case jet_impact"
options.declare(P + "width", float, 0.02, "jet width b [m]", group=GRP, positive=True)
options.declare(P + "speed", float, 1.0, "jet speed U [m/s]", group=GRP, positive=True)
options.declare(P + "gap", float, 0.06, "distance from the inlet to the wall [m]",
                group=GRP, positive=True)
options.declare(P + "wall_half_length", float, 0.08, "half the wall's length [m] "
                "(the outlets at its ends)", group=GRP, positive=True)
options.declare(P + "nb", int, 16, "particles across the jet (times -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "end_time", float, 0.4, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.01, "output interval [s]", group=GRP,
                positive=True)
RHO0 = 1000.0
SIZE = (P + "nb",)


def _sizes(opts):
    b, U = options.get(P + "width"), options.get(P + "speed")
    gap, W = options.get(P + "gap"), options.get(P + "wall_half_length")
    nb = int(round(options.get(P + "nb") * opts["resolution"]))
    if nb < 2:
        raise options.OptionError(f"-{P}nb x -gsph_resolution gives {nb} particles "
                                  f"across the jet; at least 2")
    if W <= b:
        raise options.OptionError(f"-{P}wall_half_length {W:g}: must exceed the jet "
                                  f"width {b:g}")
    return b, U, gap, W, b / nb, nb


def particle_count(opts: dict) -> int:
    """The set-up's particles and nodes, and the two sheets along the wall
    at their steady thickness b/2 (:func:`sheets`)."""
    b, U, gap, W, dx, nb = _sizes(opts)
    x, inlet, g_w = _column(opts, b, U, gap, dx, nb)
    wall = int(round(2 * W / (dx * opts["wall_spacing_ratio"]))) + 1
    return len(x) + wall + len(_nodes(opts, W, dx, g_w)[0]) + sheets(opts)


def sheets(opts: dict) -> int:
    """The particles of the two sheets leaving along the wall to the
    outlets, b/2 thick each by continuity, once steady."""
    b, U, gap, W, dx, nb = _sizes(opts)
    return int((W + 2.0 * b) * b / dx ** 2)


def _column(opts, b, U, gap, dx, nb):
    """The jet's inlet and its column at t = 0: from the inlet to a jet
    width short of the wall, the front rounded (a half-disc): a flat front
    meeting the wall at once would start the run with a water hammer of
    rho c0 U, twenty times the stagnation pressure."""
    g_w = wall_gap(opts, dx)            # the first particles' distance to the wall
    if gap < 2.0 * b + g_w:
        raise options.OptionError(f"-{P}gap {gap:g}: at least twice the jet width "
                                  f"({2 * b:g} m) plus the wall gap")
    nrow = int(np.floor((gap - g_w) / dx)) + 1
    row = np.column_stack([(np.arange(nb) - 0.5 * (nb - 1)) * dx, np.full(nb, -gap)])
    inlet = Inlet(row, (0.0, U), dx, RHO0, RHO0 * dx * dx,
                  depth=SUPPORT * opts["hdx"] * dx + dx)
    x = inlet.initial(nrow)
    yc = -g_w - 1.5 * b
    x = x[(x[:, 1] <= yc) | (x[:, 0] ** 2 + (x[:, 1] - yc) ** 2 <= (0.5 * b) ** 2)]
    return x, inlet, g_w


def _nodes(opts, W, dx, g_w):
    """The ghost nodes' rows behind the wall's mirror plane (the fluid's
    integration boundary, ``g_w - dx/2`` inside the wall): positions,
    mirror points, normals, and the plane."""
    y_plane = -(g_w - 0.5 * dx)
    rows = int(np.ceil(2.0 * opts["hdx"])) + 1
    xs = np.arange(-W + 0.5 * dx, W, dx)
    X, D = np.meshgrid(xs, y_plane + dx * (np.arange(rows) + 0.5), indexing="ij")
    nodes = np.column_stack([X.ravel(), D.ravel()])
    mirrors = np.column_stack([nodes[:, 0], 2.0 * y_plane - nodes[:, 1]])
    normals = np.repeat(np.array([[[0.0, -1.0], [0.0, 0.0]]]), len(nodes), axis=0)
    return nodes, mirrors, normals, ((0.0, y_plane), (0.0, -1.0), (-W, W))


def setup(opts: dict) -> CaseSetup:
    b, U, gap, W, dx, nb = _sizes(opts)
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * U
    x, inlet, g_w = _column(opts, b, U, gap, dx, nb)
    y_in = -gap
    vel = np.tile([0.0, U], (len(x), 1))
    # the wall y = 0, normal -y into the fluid; the ghost nodes behind it
    wx, wn = wall_polyline([(W, 0.0), (-W, 0.0)], dx * opts["wall_spacing_ratio"])
    nodes, mirrors, normals, plane = _nodes(opts, W, dx, g_w)
    y_plane = plane[0][1]
    central = 2.0 * W - 4.0 * b
    options.case_default(opts, "sensors", f"0,{y_plane:.12g},{0.25 * b:.12g};"
                                          f"0,{y_plane:.12g},{central:.12g}")
    options.case_default(opts, "force_every", 1e-4)     # a mean over the rows
    end = options.get(P + "end_time")
    F_exact, p_exact = RHO0 * U * U * b, 0.5 * RHO0 * U * U

    def last_half(sim, name, col):
        """Column ``col`` of the rows of the run's ``name`` over the last
        half of the run."""
        path = os.path.join(sim.output_dir or "", name)
        if sim.output_dir is None or not os.path.exists(path):
            return np.zeros(0)
        a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return a[a[:, 0] >= 0.5 * a[-1, 0], col]

    def summary(sim):
        Fy = last_half(sim, "forces.csv", 2)         # t, Fx_ymax, Fy_ymax
        ps, pc = last_half(sim, "sensors.csv", 1), last_half(sim, "sensors.csv", 2)
        F = float(Fy.mean()) if len(Fy) else float("nan")
        p = float(ps.mean()) if len(ps) else float("nan")
        Fc = float(pc.mean()) * central if len(pc) else float("nan")
        return {"jet_width": b, "jet_speed": U, "wall_force": F,
                "wall_force_exact": F_exact, "wall_force_error": F / F_exact - 1.0,
                "wall_force_central": Fc, "wall_force_central_error": Fc / F_exact - 1.0,
                "stagnation_pressure": p, "stagnation_pressure_exact": p_exact,
                "stagnation_pressure_error": p / p_exact - 1.0}

    margin = 4.0 * b
    # the outlets at the wall's ends (past them the sheets' thin tips come
    # off the wall and fail in tension)
    x_out = W
    return CaseSetup(name="jet_impact", dx=dx, rho0=RHO0, c0=c0, mu=1e-3,
                     gravity=(0.0, 0.0), end_time=end,
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=vel,
                     fluid_density=np.full(len(x), RHO0),
                     fluid_mass=np.full(len(x), RHO0 * dx * dx),
                     wall_position=wx, wall_normal=wn, fixed_position=nodes,
                     fixed_mirror=mirrors, fixed_normals=normals, mirror_planes=[plane],
                     wall_nodes="freeslip", height_scale=b, summary=summary,
                     inlets=[inlet],
                     outlets=[Outlet((x_out, 0.0), (1.0, 0.0)),
                              Outlet((-x_out, 0.0), (-1.0, 0.0))],
                     domain=(-x_out - margin, x_out + margin, y_in - margin, margin),
                     info={"jet_width": b})
