"""2D dam break (Martin & Moyce 1952 geometry): a water column of width a
(``-gsph_dam_break_a``) and height ``-gsph_dam_break_height`` (default 2a)
at the left wall of an open tank, released at t = 0.

Tank: length ``-gsph_dam_break_tank_length`` (default 8a) and wall height
``-gsph_dam_break_tank_height`` (default 4a; it must hold the column).
Outputs ``front.csv`` (``t, x_front, h_wall``: the largest x of any fluid
particle measured from the left wall, and the water height at the left
wall: the largest y of the fluid particles within 2 dx of it plus dx/2, the
top of the particle's cell, measured from the tank bottom; 0 where none is
left there) and, in summary.json, ``a``, ``height``, the final front and
``wall_crossings`` (fluid particles found beyond a wall at any step; must
stay 0).

``-gsph_dam_break_gate_speed U`` > 0 holds the column by a gate lifted at U
from t = 0 instead (:func:`gate`; summary.json adds ``gate_speed``,
``gate_x`` and ``gate_lift``, and a fluid particle inside the plate above
its lower end counts as a wall crossing); 0, the default, releases the
column at once.

This case's defaults are ``-gsph_scheme leapfrog -gsph_cfl 0.5
-gsph_mls_cond_max 8`` (:func:`gsph.case_api.dam_break_defaults`; given
options win; ``-gsph_scheme pc`` alone keeps the general CFL 0.125 and
switch 20).
"""
from __future__ import annotations

import os

import numpy as np

from gsph import fluid, options
from gsph.case_api import dam_break_defaults
from gsph.case import (CaseSetup, lattice, lattice_count, polyline_count, tank_count,
                       tank_nodes_count, wall_gap)
from gsph.output import write_csv
from gsph.walls import tank, tank_boundary_nodes, tank_facets, wall_polyline

P = "gsph_dam_break_"
GRP = "case dam_break"
options.declare(P + "a", float, 0.05715, "column width a [m]", group=GRP, positive=True)
options.declare(P + "height", float, -1.0, "column height [m] (not given: 2a)", group=GRP,
                positive=True)
options.declare(P + "tank_length", float, -1.0, "tank length [m] (not given: 8a)", group=GRP,
                positive=True)
options.declare(P + "tank_height", float, -1.0, "tank wall height [m] (not given: 4a)", group=GRP,
                positive=True)
options.declare(P + "nx", int, 20, "particles across the column width (times -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "end_time", float, 0.3, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.02, "output interval [s]", group=GRP, positive=True)
options.declare(P + "rho0", float, 1000.0, "water density [kg/m^3]", group=GRP, positive=True)
options.declare(P + "mu", float, 1e-3, "dynamic viscosity [kg/(m s)]", group=GRP, nonnegative=True)
options.declare(P + "gate_speed", float, 0.0, "the column held by a gate lifted at this "
                "speed [m/s] from t = 0 (a plate of wall particles at its right face, "
                "as -gsph_case gate); 0: released at once", group=GRP, nonnegative=True)

G = 9.81
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "nx",)


def geometry() -> tuple[float, float, float, float]:
    """Column width a and height H, tank length L and wall height Ht [m]."""
    a = options.get(P + "a")
    H = options.get(P + "height")
    L = options.get(P + "tank_length")
    Ht = options.get(P + "tank_height")
    return (a, 2.0 * a if H <= 0 else H, 8.0 * a if L <= 0 else L,
            4.0 * a if Ht <= 0 else Ht)


def particle_count(opts: dict) -> int:
    """Fluid and wall particles and boundary nodes of :func:`setup`."""
    return count(opts, *geometry(), options.get(P + "nx"),
                 gate=options.get(P + "gate_speed") > 0)


def count(opts: dict, a: float, H: float, L: float, Ht: float, nx0: int,
          gate: bool = False) -> int:
    """The particles and nodes of :func:`build` (``gate``: with its gate)."""
    nx = int(round(nx0 * opts["resolution"]))
    if nx < 1:
        return 0
    dx = a / nx
    ws = dx * opts["wall_spacing_ratio"]
    return (lattice_count(0.0, a, 0.0, H, dx) + tank_count(L, Ht, ws)
            + (polyline_count((Ht, ws, Ht), ws) if gate else 0)
            + tank_nodes_count(L, Ht, dx, wall_gap(opts, dx), opts["hdx"]))


def setup(opts: dict) -> CaseSetup:
    a, H, L, Ht = geometry()
    return build(opts, "dam_break", P, a, H, L, Ht, options.get(P + "nx"),
                 options.get(P + "end_time"), options.get(P + "output_every"),
                 options.get(P + "rho0"), options.get(P + "mu"),
                 gate_speed=options.get(P + "gate_speed"))


def build(opts: dict, name: str, prefix: str, a: float, H: float, L: float, Ht: float,
          nx0: int, end_time: float, output_every: float, rho0: float,
          mu0: float, gate_speed: float = 0.0) -> CaseSetup:
    """A column ``a`` x ``H`` at the left wall of a tank ``L`` long with
    walls ``Ht`` high, ``nx0`` particles across ``a`` (times
    ``-gsph_resolution``); ``prefix``: the case's options, for messages;
    ``gate_speed`` > 0: held by a gate lifted at that speed (:func:`gate`)."""
    P = prefix
    # The leapfrog (given options win): it runs nx 30 and 2 ranks to the
    # end, where the predictor-corrector stops (docs/benchmarks.md, "The dam
    # break's scheme"); at CFL 0.5 with the tighter Shepard switch.
    dam_break_defaults(opts)
    if L < a or Ht < H:
        raise options.OptionError(f"-{P}tank_length/-{P}tank_height: the tank "
                                  f"({L} x {Ht} m) must hold the {a} x {H} m column "
                                  f"(-{P}a x -{P}height)")
    nx = int(round(nx0 * opts["resolution"]))
    if nx < 1:
        raise options.OptionError(f"-{P}nx x -gsph_resolution gives {nx} particles")
    dx = a / nx
    mu = mu0 if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * np.sqrt(2.0 * G * H)
    kappa = fluid.tait_kappa(rho0, c0, opts["gamma"])
    gap = wall_gap(opts, dx)     # first particle centres at r0 from the walls
    x = lattice(gap - 0.5 * dx, gap - 0.5 * dx + a, gap - 0.5 * dx, gap - 0.5 * dx + H, dx)
    rho = fluid.hydrostatic_density(x[:, 1], gap - 0.5 * dx + H, rho0, kappa,
                                    opts["gamma"], G)
    mass = rho * dx * dx
    ws = dx * opts["wall_spacing_ratio"]
    wx, wn = tank(L, Ht, ws)
    wv = None
    xg = float(x[:, 0].max()) + gap        # the gate's left face
    if gate_speed > 0:
        gx, gn, gv = gate(xg, Ht, ws, gate_speed)
        wv = np.concatenate([np.zeros_like(wx), gv])
        wx, wn = np.concatenate([wx, gx]), np.concatenate([wn, gn])

    def h_wall(xf, reduce=float) -> float:
        """The water height at the left wall (module doc); ``reduce``: the
        maximum over the ranks."""
        top = reduce(float(xf[xf[:, 0] < 2.0 * dx, 1].max(initial=-np.inf)))
        return top + 0.5 * dx if np.isfinite(top) else 0.0

    front: list[tuple[float, float, float]] = [(0.0, float(x[:, 0].max()), h_wall(x))]
    state = {"crossings": 0}

    def on_step(sim):
        xf, _, _ = sim.state()      # this rank's particles
        front.append((sim.time,
                      float(sim.allreduce(float(xf[:, 0].max(initial=-np.inf)), "max")),
                      h_wall(xf, lambda v: float(sim.allreduce(v, "max")))))
        out = (xf[:, 0] < 0.0) | (xf[:, 0] > L) | (xf[:, 1] < 0.0)
        if gate_speed > 0:         # inside the plate, above its lower end
            out |= ((xf[:, 0] > xg) & (xf[:, 0] < xg + ws)
                    & (xf[:, 1] > gate_speed * sim.time))
        state["crossings"] = max(state["crossings"], int(sim.allreduce(int(out.sum()))))

    def on_output(sim):
        write_csv(os.path.join(sim.output_dir, "front.csv"), ["t", "x_front", "h_wall"],
                  front)

    def get_state():
        return {"front": np.array(front, dtype=float).reshape(-1, 3),
                "crossings": np.array(state["crossings"])}

    def load_state(d):
        if "front" in d:
            f = np.asarray(d["front"], dtype=float)
            if f.shape[-1] == 2:      # a file of a run without h_wall: NaN
                f = np.column_stack([f, np.full(len(f), np.nan)])
            front[:] = [tuple(r) for r in f.reshape(-1, 3)]
            state["crossings"] = int(d["crossings"])

    def summary(sim):
        out = {"a": a, "height": H, "tank_length": L, "tank_height": Ht,
               "x_front_final": front[-1][1],
               "wall_crossings": state["crossings"]}
        if gate_speed > 0:
            out.update(gate_speed=gate_speed, gate_x=xg, gate_lift=gate_speed * sim.time)
        return out

    return CaseSetup(name=name, dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(0.0, -G), end_time=end_time, output_every=output_every,
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=rho, fluid_mass=mass, wall_position=wx,
                     wall_normal=wn, wall_velocity=wv, wall_facets=tank_facets(L, Ht),
                     height_scale=H, on_step=on_step,
                     # boundary nodes and mirror lines for -gsph_wall_nodes
                     **tank_boundary_nodes(L, Ht, dx, gap, opts["hdx"]),
                     on_output=on_output, summary=summary, info={"a": a, "height": H},
                     state=get_state, load_state=load_state)


def gate(xg: float, height: float, ws: float, speed: float):
    """The gate of :func:`build`: a closed plate ``height`` tall and one wall
    spacing ``ws`` thick standing on the bottom, its left face at ``xg``
    (r0 from the column's last particles, as the left wall is from its
    first), normals out of its faces and lower end, rising at ``speed``
    (the boundary forces take the relative velocity, (111)-(112)).
    Returns (positions, normals, velocities)."""
    gx, gn = wall_polyline([(xg, height), (xg, 0.0), (xg + ws, 0.0), (xg + ws, height)], ws,
                           normals_side=-1.0)
    gv = np.zeros_like(gx)
    gv[:, 1] = speed
    return gx, gn, gv
