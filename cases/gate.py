"""Water released by a rising gate (the paper's Figure 10, whose labels
read 0.06 m and 0.08 m).

**Chosen** (documented in docs/cases.md): a water block 0.06 m wide and
0.08 m high at the left wall of a tank 0.3 m long with 0.12 m walls, held
by a vertical gate (a plate 0.12 m tall and one wall spacing thick, standing
on the bottom, boundary particles with outward normals on its faces and its
lower end) that rises at 0.7 m/s from t = 0; the water runs out under it. The boundary forces use the relative velocity
v_j - v_k^B (111)-(112). dx = 0.06/30 m (30 x 40 = 1200 fluid particles;
``-gsph_resolution`` scales it); frames every 0.02 s to 0.2 s.
summary.json: the gate's lift at the end, the front position (the largest
fluid x) and ``wall_crossings`` (fluid particles inside the gate or beyond
the tank, must stay 0).
"""
from __future__ import annotations

import numpy as np

from gsph import fluid, options
from gsph.case import CaseSetup, lattice, lattice_count, polyline_count, tank_count, wall_gap
from gsph.walls import tank, wall_polyline

P = "gsph_gate_"
GRP = "case gate"
options.declare(P + "width", float, 0.06, "water block width [m]", group=GRP, positive=True)
options.declare(P + "height", float, 0.08, "water block height [m]", group=GRP, positive=True)
options.declare(P + "tank_length", float, 0.3, "tank length [m]", group=GRP, positive=True)
options.declare(P + "speed", float, 0.7, "gate speed (upwards) [m/s]", group=GRP,
                nonnegative=True)
options.declare(P + "nx", int, 30, "particles across the block (times -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "end_time", float, 0.2, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.02, "output interval [s]", group=GRP,
                positive=True)

G = 9.81
RHO0 = 1000.0
MU = 1e-3
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "nx",)


def particle_count(opts: dict) -> int:
    """Fluid and wall particles of :func:`setup` (tank and gate)."""
    w, H = options.get(P + "width"), options.get(P + "height")
    nx = int(round(options.get(P + "nx") * opts["resolution"]))
    if nx < 1:
        return 0
    dx = w / nx
    ws = dx * opts["wall_spacing_ratio"]
    return (lattice_count(0.0, w, 0.0, H, dx)
            + tank_count(options.get(P + "tank_length"), 1.5 * H, ws)
            + polyline_count((1.5 * H, ws, 1.5 * H), ws))


def setup(opts: dict) -> CaseSetup:
    options.paper_case_defaults(opts)
    w, H = options.get(P + "width"), options.get(P + "height")
    L = options.get(P + "tank_length")
    U = options.get(P + "speed")
    nx = int(round(options.get(P + "nx") * opts["resolution"]))
    if nx < 1:
        raise options.OptionError(f"-{P}nx x -gsph_resolution gives {nx} particles")
    if L <= 2 * w:
        raise options.OptionError(f"-{P}tank_length {L:g}: must exceed twice the block width")
    dx = w / nx
    Ht = 1.5 * H
    mu = MU if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * np.sqrt(2.0 * G * H)
    kappa = fluid.tait_kappa(RHO0, c0, opts["gamma"])
    gap = wall_gap(opts, dx)
    y0 = gap - 0.5 * dx
    x = lattice(gap - 0.5 * dx, gap - 0.5 * dx + w, y0, y0 + H, dx)
    rho = fluid.hydrostatic_density(x[:, 1], y0 + H, RHO0, kappa, opts["gamma"], G)
    mass = rho * dx * dx
    ws = dx * opts["wall_spacing_ratio"]
    tx, tn = tank(L, Ht, ws)
    # the gate: r0 from the block's last column, a thin closed plate (its
    # left face normal -x, its lower end -y, its right face +x) standing on
    # the bottom at t = 0
    xg = x[:, 0].max() + gap
    gx, gn = wall_polyline([(xg, Ht), (xg, 0.0), (xg + ws, 0.0), (xg + ws, Ht)], ws,
                           normals_side=-1.0)
    wx = np.concatenate([tx, gx])
    wn = np.concatenate([tn, gn])
    wv = np.zeros_like(wx)
    wv[len(tx):, 1] = U
    state = {"crossings": 0, "front": float(x[:, 0].max())}

    def on_step(sim):
        xf, _, _ = sim.state()
        t = sim.time
        bottom = U * t                         # the gate's lower end
        inside = ((xf[:, 0] > xg) & (xf[:, 0] < xg + ws) & (xf[:, 1] > bottom))
        out = (xf[:, 0] < 0.0) | (xf[:, 0] > L) | (xf[:, 1] < 0.0) | inside
        state["crossings"] = max(state["crossings"], int(sim.allreduce(int(out.sum()))))
        state["front"] = float(sim.allreduce(float(xf[:, 0].max(initial=-np.inf)), "max"))

    def summary(sim):
        t = sim.time
        return {"gate_lift": U * t, "gate_x": xg, "x_front_final": state["front"],
                "wall_crossings": state["crossings"], "tank_length": L}

    def get_state():
        return {"crossings": np.array(state["crossings"]), "front": np.array(state["front"])}

    def load_state(d):
        if "crossings" in d:
            state["crossings"] = int(d["crossings"])
            state["front"] = float(d["front"])

    return CaseSetup(name="gate", dx=dx, rho0=RHO0, c0=c0, mu=mu, gravity=(0.0, -G),
                     end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=np.zeros_like(x), fluid_density=rho,
                     fluid_mass=mass, wall_position=wx, wall_normal=wn, wall_velocity=wv,
                     height_scale=H, on_step=on_step, summary=summary, png_frames=True,
                     domain=(-L, 2 * L, -Ht, 6 * Ht), state=get_state, load_state=load_state)
