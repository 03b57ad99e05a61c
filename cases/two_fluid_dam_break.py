"""Two-fluid dam break (the paper's Figures 5-6): two columns side by side,
rho = 1000 and 2000 kg/m^3, both mu = 0.5 kg/(m s), initially confined by
walls that vanish at t = 0, collapsing in an open tank.

The paper gives no dimensions; its axes suggest a box about 1 m wide.
**Chosen** (documented in docs/cases.md): a tank 1.0 m long with walls 0.8 m
high, filled to 0.5 m: the light column at x in [0, 0.5] m, the heavy one at
x in [0.5, 1.0] m (a lock exchange; a first choice of two 0.2 m columns in
the corner splashed over the far wall); particle spacing 0.0125 m (3200
fluid particles; ``-gsph_resolution`` scales it). Each column starts
hydrostatic in its own fluid (65); the walls that confined the columns
simply are not there at t = 0. Frames (HDF5 and PNG coloured by fluid id)
at the paper's times 0.07, 0.13, 0.27, 0.35, 0.67 and 0.95 s.

Densities come from continuity (70) with each particle's own Tait law, so
the interface does not smear by construction. summary.json: the
centre-of-mass heights of both fluids at every output (``com_time``,
``com_height_light``, ``com_height_heavy``), each fluid's mass and its
density range relative to its reference.
"""
from __future__ import annotations

import numpy as np

from gsph import fluid, options
from gsph.case import CaseSetup, lattice, lattice_count, tank_count, wall_gap
from gsph.walls import tank

P = "gsph_two_fluid_dam_break_"
GRP = "case two_fluid_dam_break"
options.declare(P + "width", float, 0.5, "width of each column [m]", group=GRP, positive=True)
options.declare(P + "height", float, 0.5, "height of the columns [m]", group=GRP, positive=True)
options.declare(P + "tank_length", float, 1.0, "tank length [m]", group=GRP, positive=True)
options.declare(P + "tank_height", float, 0.8, "tank wall height [m]", group=GRP, positive=True)
options.declare(P + "dx", float, 0.0125, "particle spacing [m] (divided by -gsph_resolution)",
                group=GRP, positive=True)
options.declare(P + "rho_light", float, 1000.0, "density of the left column [kg/m^3]",
                group=GRP, positive=True)
options.declare(P + "rho_heavy", float, 2000.0, "density of the right column [kg/m^3]",
                group=GRP, positive=True)
options.declare(P + "mu", float, 0.5, "viscosity of both fluids [kg/(m s)]", group=GRP,
                nonnegative=True)
options.declare(P + "end_time", float, 0.95, "final time [s]", group=GRP, positive=True)

G = 9.81
FRAMES = (0.07, 0.13, 0.27, 0.35, 0.67, 0.95)
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "dx",)


def particle_count(opts: dict) -> int:
    """Fluid and wall particles of :func:`setup` (both columns)."""
    w, H = options.get(P + "width"), options.get(P + "height")
    L, Ht = options.get(P + "tank_length"), options.get(P + "tank_height")
    dx = options.get(P + "dx") / opts["resolution"]
    return (2 * lattice_count(0.0, min(w, 0.5 * L), 0.0, H, dx)
            + tank_count(L, Ht, dx * opts["wall_spacing_ratio"]))


def setup(opts: dict) -> CaseSetup:
    options.paper_case_defaults(opts)
    w = options.get(P + "width")
    H = options.get(P + "height")
    L = options.get(P + "tank_length")
    Ht = options.get(P + "tank_height")
    dx = options.get(P + "dx") / opts["resolution"]
    if 2 * w > L + 1e-12 or H > Ht:
        raise options.OptionError(f"-{P}tank_length/-{P}tank_height: the tank ({L} x {Ht} m) "
                                  f"must hold the two {w} x {H} m columns")
    if dx > w or dx > H:
        raise options.OptionError(f"-{P}dx {dx:g}: coarser than a column ({w} x {H} m)")
    rho_l, rho_h = options.get(P + "rho_light"), options.get(P + "rho_heavy")
    mu = options.get(P + "mu") if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else 10.0 * np.sqrt(2.0 * G * H)
    gap = wall_gap(opts, dx)
    # whole columns of particles, clear of the far wall by the same gap
    w = min(int(round(w / dx)), int((L - 2.0 * gap + dx) / (2.0 * dx) + 1e-9)) * dx
    y0 = gap - 0.5 * dx
    left = lattice(gap - 0.5 * dx, gap - 0.5 * dx + w, y0, y0 + H, dx)
    right = lattice(gap - 0.5 * dx + w, gap - 0.5 * dx + 2 * w, y0, y0 + H, dx)
    x = np.concatenate([left, right])
    fid = np.concatenate([np.zeros(len(left), int), np.ones(len(right), int)])
    rho = np.empty(len(x))
    for f, r0 in ((0, rho_l), (1, rho_h)):
        m = fid == f
        kappa = fluid.tait_kappa(r0, c0, opts["gamma"])
        rho[m] = fluid.hydrostatic_density(x[m, 1], y0 + H, r0, kappa, opts["gamma"], G)
    mass = rho * dx * dx
    wx, wn = tank(L, Ht, dx * opts["wall_spacing_ratio"])
    rec: dict[str, list] = {"t": [], "light": [], "heavy": []}

    def record(sim):
        g = sim.gather_fluid()              # every rank's, by id
        xf, mass = g["x"], g["mass"]
        t = sim.time
        if rec["t"] and abs(rec["t"][-1] - t) < 1e-12:
            return
        rec["t"].append(t)
        for name, f in (("light", 0), ("heavy", 1)):
            m = fid == f
            rec[name].append(float((mass[m] * xf[m, 1]).sum() / mass[m].sum()))

    def summary(sim):
        g = sim.gather_fluid()
        r, mass = g["rho"], g["mass"]
        out = {"com_time": rec["t"], "com_height_light": rec["light"],
               "com_height_heavy": rec["heavy"], "frame_times": list(FRAMES),
               "tank_length": L, "tank_height": Ht}
        for name, f, r0 in (("light", 0, rho_l), ("heavy", 1, rho_h)):
            m = fid == f
            out[f"mass_{name}"] = float(mass[m].sum())
            out[f"density_ratio_{name}"] = [float(r[m].min() / r0), float(r[m].max() / r0)]
        return out

    def get_state():
        return {"com": np.array([rec["t"], rec["light"], rec["heavy"]], dtype=float)}

    def load_state(d):
        if "com" in d:
            t, a, b = np.asarray(d["com"]).reshape(3, -1)
            rec["t"], rec["light"], rec["heavy"] = t.tolist(), a.tolist(), b.tolist()

    return CaseSetup(name="two_fluid_dam_break", dx=dx, rho0=rho_l, c0=c0, mu=mu,
                     gravity=(0.0, -G), end_time=options.get(P + "end_time"),
                     output_every=FRAMES[0], output_times=list(FRAMES), png_frames=True,
                     fluid_position=x, fluid_velocity=np.zeros_like(x),
                     fluid_density=rho, fluid_mass=mass, wall_position=wx,
                     wall_normal=wn, height_scale=H, on_output=record, summary=summary,
                     fluid_id=fid, materials=[{"name": "light", "rho0": rho_l, "mu": mu},
                                              {"name": "heavy", "rho0": rho_h, "mu": mu}],
                     state=get_state, load_state=load_state,
                     # open tank: let splashes fly well above the walls
                     domain=(-L, 2 * L, -Ht, 5 * Ht))
