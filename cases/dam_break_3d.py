"""3D dam break: the 2D dam break's column (``cases/dam_break.py``) in a
box of width ``-gsph_dam_break_3d_width`` (default a: 20 particle layers,
10 at half resolution; with 5 the run sprays particles off the left wall),
released at t = 0; z is up.

With ``-gsph_dam_break_3d_column_width`` <= 0 (the default) the column
spans the whole width: a quasi-2D flow whose front must follow the 2D
case's at the same resolution (the check of 3D against 2D).  A narrower
column stands in the middle of the width, and the flow spreads in y too.

Outputs ``front.csv`` (``t, x_front, h_wall`` as in 2D: the largest x of
any fluid particle, and the water height at the left wall x = 0, the
largest z of the particles within 2 dx of it plus dx/2) and, in
summary.json, the geometry, the final front and ``wall_crossings``.
The defaults of the 2D case hold: ``-gsph_scheme leapfrog -gsph_cfl 0.5
-gsph_mls_cond_max 8``; and this case bounds the row-sum masses,
``-gsph_lumped_min 0.3`` (given options win; docs/three-dimensions.md,
"The row-sum masses in 3D").
"""
from __future__ import annotations

import os

import numpy as np

from gsph import fluid, options
from gsph.case_api import dam_break_defaults_3d
from gsph.case import CaseSetup, wall_gap
from gsph.output import write_csv
from gsph.walls3d import box_tank_wall_count, box_tank_walls, lattice3, lattice3_count

P = "gsph_dam_break_3d_"
GRP = "case dam_break_3d"
options.declare(P + "a", float, 0.05715, "column length a along x [m]", group=GRP,
                positive=True)
options.declare(P + "height", float, -1.0, "column height [m] (not given: 2a)", group=GRP,
                positive=True)
options.declare(P + "tank_length", float, -1.0, "tank length [m] (not given: 8a)", group=GRP,
                positive=True)
options.declare(P + "tank_height", float, -1.0, "tank wall height [m] (not given: 4a)", group=GRP,
                positive=True)
options.declare(P + "width", float, -1.0, "tank width along y [m] (not given: a)", group=GRP,
                positive=True)
options.declare(P + "column_width", float, -1.0, "column width along y [m] (not given: "
                "the tank's, a quasi-2D flow)", group=GRP, positive=True)
options.declare(P + "nx", int, 20, "particles along the column length a (times "
                "-gsph_resolution)", group=GRP, positive=True)
options.declare(P + "end_time", float, 0.3, "final time [s]", group=GRP, positive=True)
options.declare(P + "output_every", float, 0.02, "output interval [s]", group=GRP,
                positive=True)
options.declare(P + "rho0", float, 1000.0, "water density [kg/m^3]", group=GRP,
                positive=True)
options.declare(P + "mu", float, 1e-3, "dynamic viscosity [kg/(m s)]", group=GRP,
                nonnegative=True)

G = 9.81
#: the space dimension (the driver's memory estimate reads it before the set-up)
DIMENSION = 3
SIZE = (P + "nx",)
#: the case's wall model (-gsph_wall_model case)
WALLS = "planes"


def _geometry(opts: dict):
    """dx, the gap to the walls, the column (a, H, its y-range) and the tank
    (L, W, Ht), W adjusted to whole particle layers with the same gap at
    both side walls (as the 2D hydrostatic tank's width)."""
    a = options.get(P + "a")
    H, L, Ht, W, cw = (options.get(P + k) for k in
                       ("height", "tank_length", "tank_height", "width", "column_width"))
    H = 2.0 * a if H <= 0 else H
    L = 8.0 * a if L <= 0 else L
    Ht = 4.0 * a if Ht <= 0 else Ht
    W = a if W <= 0 else W
    nx = int(round(options.get(P + "nx") * opts["resolution"]))
    if nx < 1:
        raise options.OptionError(f"-{P}nx x -gsph_resolution gives {nx} particles")
    if L < a or Ht < H:
        raise options.OptionError(f"-{P}tank_length/-{P}tank_height: the tank "
                                  f"({L} x {Ht} m) must hold the {a} x {H} m column")
    dx = a / nx
    gap = wall_gap(opts, dx)
    ny = max(1, int(round((W - 2.0 * gap + dx) / dx)))
    W = ny * dx + 2.0 * gap - dx
    y0, y1 = gap - 0.5 * dx, W - gap + 0.5 * dx          # the full width's layers
    if cw > 0:
        if cw > y1 - y0 + 1e-12:
            raise options.OptionError(f"-{P}column_width {cw}: wider than the tank's "
                                      f"fluid width {y1 - y0:.6g} m (-{P}width {W:.6g})")
        k = max(1, int(round(cw / dx)))
        mid = 0.5 * (y0 + y1)
        y0, y1 = mid - 0.5 * k * dx, mid + 0.5 * k * dx
    z0 = gap - 0.5 * dx
    return dx, gap, a, H, (y0, y1), L, W, Ht, z0


def particle_count(opts: dict) -> int:
    dx, gap, a, H, (y0, y1), L, W, Ht, z0 = _geometry(opts)
    lo = (gap - 0.5 * dx, y0, z0)
    hi = (gap - 0.5 * dx + a, y1, z0 + H)
    return (lattice3_count(lo, hi, dx)
            + box_tank_wall_count(opts, L, W, Ht, dx * opts["wall_spacing_ratio"], WALLS))


def setup(opts: dict) -> CaseSetup:
    dam_break_defaults_3d(opts)
    dx, gap, a, H, (y0, y1), L, W, Ht, z0 = _geometry(opts)
    rho0 = options.get(P + "rho0")
    mu = options.get(P + "mu") if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * np.sqrt(2.0 * G * H)
    kappa = fluid.tait_kappa(rho0, c0, opts["gamma"])
    x = lattice3((gap - 0.5 * dx, y0, z0), (gap - 0.5 * dx + a, y1, z0 + H), dx)
    rho = fluid.hydrostatic_density(x[:, 2], z0 + H, rho0, kappa, opts["gamma"], G)
    mass = rho * dx ** 3
    # the walls as planes (gsph.wall_planes): the paper's wall particles at
    # dx/3 are 9 per dx^2 of wall, 19 times the fluid's count at nx 20
    walls = box_tank_walls(opts, L, W, Ht, dx * opts["wall_spacing_ratio"], WALLS)

    def h_wall(xf, reduce=float) -> float:
        top = reduce(float(xf[xf[:, 0] < 2.0 * dx, 2].max(initial=-np.inf)))
        return top + 0.5 * dx if np.isfinite(top) else 0.0

    front: list[tuple[float, float, float]] = [(0.0, float(x[:, 0].max()), h_wall(x))]
    state = {"crossings": 0}

    def on_step(sim):
        xf, _, _ = sim.state()
        front.append((sim.time,
                      float(sim.allreduce(float(xf[:, 0].max(initial=-np.inf)), "max")),
                      h_wall(xf, lambda v: float(sim.allreduce(v, "max")))))
        out = ((xf[:, 0] < 0.0) | (xf[:, 0] > L) | (xf[:, 1] < 0.0) | (xf[:, 1] > W)
               | (xf[:, 2] < 0.0))
        state["crossings"] = max(state["crossings"], int(sim.allreduce(int(out.sum()))))

    def on_output(sim):
        write_csv(os.path.join(sim.output_dir, "front.csv"), ["t", "x_front", "h_wall"],
                  front)

    def get_state():
        return {"front": np.array(front, dtype=float).reshape(-1, 3),
                "crossings": np.array(state["crossings"])}

    def load_state(d):
        if "front" in d:
            front[:] = [tuple(r) for r in np.asarray(d["front"], dtype=float).reshape(-1, 3)]
            state["crossings"] = int(d["crossings"])

    def summary(sim):
        return {"a": a, "height": H, "tank_length": L, "tank_height": Ht,
                "width": W, "column_width": y1 - y0,
                "x_front_final": front[-1][1], "wall_crossings": state["crossings"]}

    return CaseSetup(name="dam_break_3d", dx=dx, rho0=rho0, c0=c0, mu=mu,
                     gravity=(0.0, 0.0, -G), end_time=options.get(P + "end_time"),
                     output_every=options.get(P + "output_every"),
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=rho, fluid_mass=mass, **walls,
                     height_scale=H, on_step=on_step,
                     on_output=on_output, summary=summary,
                     info={"a": a, "height": H}, state=get_state,
                     load_state=load_state, dimension=DIMENSION)
