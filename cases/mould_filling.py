"""Mould filling (the paper's Figures 12-15, after the water-analogue
experiment of Schmid & Klein): a circular mould with a central core,
filled by a jet entering at 18 m/s; mu = 0.01 kg/(m s), c0 = 1000 m/s,
about 14314 particles at the end; frames 5.76, 8.64, 12.24 and 15.60 ms
after the jet hits the core; the plot axes span about +-0.08 m.

The paper gives no dimensions. **Chosen**:

- the mould: a circle of radius 0.07 m about the origin (the axes' +-0.08 m
  of Figures 12-15 less a margin), its core a circle of radius 0.025 m
  about the same centre, standing vertically (gravity -y);
- the inlet: a channel 0.01 m wide through the bottom of the mould, from
  y = -0.08 m (the axes' lower edge; the inlet line) to the mould wall,
  pointing at the core; fluid enters across the inlet line at 18 m/s
  (gsph.walls.Inlet: one row of particles every dx/U, the last rows a
  buffer with prescribed velocity); at t = 0 the channel is full of fluid
  moving at 18 m/s up to the mould wall;
- the vent: a channel 0.005 m wide through the top of the mould up to
  y = 0.08 m, the outlet line, past which particles leave the run
  (gsph.walls.Outlet; removed and counted in summary.json);
- dx = 0.00047 m: 20 columns across the inlet, 21 rows at t = 0 and one
  row every 26 us, so about 14280 particles at the end (the paper's 14314;
  ``-gsph_resolution`` scales dx);
- the jet hits the core when its front (half a spacing beyond its front
  row) reaches the core, after ``t_hit`` = (distance)/(18 m/s) = 2.51 ms;
  frames (HDF5 + PNG) at t_hit + 5.76, 8.64, 12.24 and 15.60 ms, the run
  ending at the last;
- the paper's walls: boundary particles at dx/3 with the Lennard-Jones
  force (111)-(113) (``-gsph_wall_nodes none``).

This case's defaults are ``-gsph_scheme leapfrog -gsph_cfl 0.25`` (given
options win); it runs the paper's linear MLS with the stabilisers (without
them linear MLS stopped at t = 1.3 ms, before the jet reached the core).

summary.json: ``t_hit`` (computed) and ``core_contact_time`` (the first
step with fluid within r0 of the core), the frame times, ``wall_crossings``
(fluid inside the core or outside the mould and its channels, must stay 0),
``density_ratio`` (the lowest and highest rho/rho0 over every step), and
from the solver ``n_injected``, ``n_removed``, ``mass_injected``,
``mass_removed``.
"""
from __future__ import annotations

import numpy as np

from gsph import options
from gsph.case import CaseSetup, wall_gap
from gsph.kernels import SUPPORT
from gsph.walls import Inlet, Outlet, arc

P = "gsph_mould_filling_"
GRP = "case mould_filling"
options.declare(P + "radius", float, 0.07, "mould radius [m]", group=GRP, positive=True)
options.declare(P + "core_radius", float, 0.025, "core radius [m]", group=GRP,
                positive=True)
options.declare(P + "inlet_width", float, 0.01, "width of the inlet channel [m]",
                group=GRP, positive=True)
options.declare(P + "inlet_y", float, -0.08, "height of the inlet line (the channel's "
                "lower end) [m]", group=GRP)
options.declare(P + "vent_width", float, 0.005, "width of the vent channel [m]",
                group=GRP, positive=True)
options.declare(P + "outlet_y", float, 0.08, "height of the outlet line (the vent's "
                "upper end; fluid beyond leaves the run) [m]", group=GRP)
options.declare(P + "speed", float, 18.0, "jet speed [m/s]", group=GRP, positive=True)
options.declare(P + "dx", float, 0.00047, "particle spacing [m] (divided by "
                "-gsph_resolution)", group=GRP, positive=True)
options.declare(P + "mu", float, 0.01, "viscosity [kg/(m s)]", group=GRP,
                nonnegative=True)
options.declare(P + "c0", float, 1000.0, "sound speed [m/s] (-gsph_c0 overrides)",
                group=GRP, positive=True)
options.declare(P + "end_time", float, -1.0, "final time [s] (not given: the last "
                "frame, t_hit + 15.6 ms)", group=GRP, positive=True)

G = 9.81
RHO0 = 1000.0
#: the paper's frames, after the jet hits the core [s]
FRAMES = (0.00576, 0.00864, 0.01224, 0.01560)
#: the options that set the particle count (with -gsph_resolution)
SIZE = (P + "dx",)


def particle_count(opts: dict) -> int:
    """Fluid and wall particles of :func:`setup` at the end of the run (the
    most it holds: the inlet channel's and what the jet brings by the end
    time, at most a full mould and channels)."""
    R, rc = options.get(P + "radius"), options.get(P + "core_radius")
    W, Wv = options.get(P + "inlet_width"), options.get(P + "vent_width")
    y_in, y_out = options.get(P + "inlet_y"), options.get(P + "outlet_y")
    U = options.get(P + "speed")
    dx = options.get(P + "dx") / opts["resolution"]
    y_mouth = -np.sqrt(max(0.0, R * R - 0.25 * W * W))
    inlet = max(0.0, y_mouth - y_in)
    vent = max(0.0, y_out - np.sqrt(max(0.0, R * R - 0.25 * Wv * Wv)))
    end = options.get(P + "end_time")
    end = (max(0.0, -rc - y_mouth) / U + FRAMES[-1]) if end <= 0 else end   # t_hit + frames
    ncol = max(0, int(round((W - 2.0 * wall_gap(opts, dx) + dx) / dx)))
    full = (np.pi * max(0.0, R * R - rc * rc) + W * inlet + Wv * vent) / (dx * dx)
    walls = (2.0 * np.pi * (R + rc) + 2.0 * (inlet + vent)) / (dx * opts["wall_spacing_ratio"])
    return int(min(full, ncol * (inlet + U * end) / dx) + walls)


def setup(opts: dict) -> CaseSetup:
    options.paper_case_defaults(opts)
    options.case_default(opts, "cfl", 0.25)
    R, rc = options.get(P + "radius"), options.get(P + "core_radius")
    W, Wv = options.get(P + "inlet_width"), options.get(P + "vent_width")
    y_in, y_out = options.get(P + "inlet_y"), options.get(P + "outlet_y")
    U = options.get(P + "speed")
    dx = options.get(P + "dx") / opts["resolution"]
    if rc >= R:
        raise options.OptionError(f"-{P}core_radius {rc:g}: must be below -{P}radius {R:g}")
    if W >= 2 * rc or Wv >= 2 * rc:
        raise options.OptionError(f"-{P}inlet_width/-{P}vent_width: must be narrower than "
                                  f"the core ({2 * rc:g} m)")
    y_mouth = -np.sqrt(R * R - 0.25 * W * W)      # where the inlet meets the mould
    y_vent = np.sqrt(R * R - 0.25 * Wv * Wv)
    if y_in >= y_mouth or y_out <= y_vent:
        raise options.OptionError(f"-{P}inlet_y {y_in:g} / -{P}outlet_y {y_out:g}: must "
                                  f"lie below and above the mould ({y_mouth:.4g}, "
                                  f"{y_vent:.4g})")
    gap = wall_gap(opts, dx)
    ncol = int(round((W - 2.0 * gap + dx) / dx))
    nrow = int(np.floor((y_mouth - y_in) / dx + 1e-9))
    if ncol < 1 or nrow < 1:
        raise options.OptionError(f"-{P}dx {dx:g}: coarser than the inlet channel "
                                  f"({W:g} x {y_mouth - y_in:.4g} m)")
    mu = options.get(P + "mu") if opts["viscosity"] < 0 else opts["viscosity"]
    c0 = opts["c0"] if opts["c0"] > 0 else options.get(P + "c0")
    # the inlet: rows of ncol particles across the channel, dx apart, half a
    # spacing above the inlet line; a buffer of a kernel support and a row
    row = np.column_stack([(np.arange(ncol) - 0.5 * (ncol - 1)) * dx,
                           np.full(ncol, y_in + 0.5 * dx)])
    inlet = Inlet(row, (0.0, U), dx, RHO0, RHO0 * dx * dx,
                  depth=SUPPORT * opts["hdx"] * dx + dx)
    x = inlet.initial(nrow)
    vel = np.tile([0.0, U], (len(x), 1))
    rho = np.full(len(x), RHO0)
    mass = np.full(len(x), RHO0 * dx * dx)
    # the jet's front (half a spacing beyond its front row) reaches the core
    t_hit = (-rc - (y_in + nrow * dx)) / U
    frames = [t_hit + f for f in FRAMES]
    end = options.get(P + "end_time")
    end = frames[-1] if end <= 0 else end
    # walls: the left half (inlet wall, mould arc through the left, vent
    # wall), the right half its mirror image, the core
    ws = dx * opts["wall_spacing_ratio"]

    def straight(x0, ya, yb, normal_x, include_end):
        m = max(1, int(round(abs(yb - ya) / ws)))
        s = np.arange(m + 1 if include_end else m) / m
        pts = np.column_stack([np.full(len(s), x0), ya + (yb - ya) * s])
        return pts, np.tile([normal_x, 0.0], (len(s), 1))

    a_in, a_v = np.arcsin(0.5 * W / R), np.arcsin(0.5 * Wv / R)
    parts = [straight(-0.5 * W, y_in, y_mouth, 1.0, False),
             arc((0.0, 0.0), R, -0.5 * np.pi - a_in, -1.5 * np.pi + a_v, ws),
             straight(-0.5 * Wv, y_out, y_vent, 1.0, False)]
    lx = np.concatenate([p[0] for p in parts])
    ln = np.concatenate([p[1] for p in parts])
    mirror = np.array([-1.0, 1.0])
    cx, cn = arc((0.0, 0.0), rc, 0.0, 2.0 * np.pi, ws, inward=False)
    wx = np.concatenate([lx, lx * mirror, cx])
    wn = np.concatenate([ln, ln * mirror, cn])

    def in_wall(xf):
        """Fluid inside the core, or outside the mould and its channels."""
        r = np.hypot(xf[:, 0], xf[:, 1])
        inlet_ch = (np.abs(xf[:, 0]) < 0.5 * W) & (xf[:, 1] < 0) & (xf[:, 1] > y_in - dx)
        vent_ch = (np.abs(xf[:, 0]) < 0.5 * Wv) & (xf[:, 1] > 0)
        return (r < rc) | ((r > R) & ~inlet_ch & ~vent_ch)

    rec = {"crossings": 0, "rho_min": 1.0, "rho_max": 1.0, "contact": -1.0}

    def on_step(sim):
        xf, _, r = sim.state()
        rec["crossings"] = max(rec["crossings"], int(in_wall(xf).sum()))
        if len(r):
            rec["rho_min"] = min(rec["rho_min"], float(r.min()) / RHO0)
            rec["rho_max"] = max(rec["rho_max"], float(r.max()) / RHO0)
        if rec["contact"] < 0 and len(xf) and \
                (np.hypot(xf[:, 0], xf[:, 1]) - rc).min() < sim.cfg.r0:
            rec["contact"] = sim.time

    def summary(sim):
        _, _, r = sim.state()
        return {"t_hit": t_hit, "core_contact_time": rec["contact"],
                "frame_times": frames, "frame_times_after_hit": list(FRAMES),
                "wall_crossings": rec["crossings"],
                "density_ratio": [rec["rho_min"], rec["rho_max"]],
                "density_ratio_final": [float(r.min(initial=RHO0)) / RHO0,
                                        float(r.max(initial=RHO0)) / RHO0],
                "radius": R, "core_radius": rc, "inlet_width": W, "vent_width": Wv,
                "inlet_y": y_in, "outlet_y": y_out, "inlet_columns": ncol}

    def get_state():
        return {"rec": np.array([rec["crossings"], rec["rho_min"], rec["rho_max"],
                                 rec["contact"]], dtype=float)}

    def load_state(d):
        if "rec" in d:
            c, lo, hi, tc = np.asarray(d["rec"], dtype=float)
            rec.update(crossings=int(c), rho_min=float(lo), rho_max=float(hi),
                       contact=float(tc))

    margin = 0.25 * R
    return CaseSetup(name="mould_filling", dx=dx, rho0=RHO0, c0=c0, mu=mu,
                     gravity=(0.0, -G), end_time=end, output_every=FRAMES[0],
                     output_times=frames, png_frames=True,
                     fluid_position=x, fluid_velocity=vel, fluid_density=rho,
                     fluid_mass=mass, wall_position=wx, wall_normal=wn,
                     height_scale=2.0 * R, on_step=on_step, summary=summary,
                     state=get_state, load_state=load_state,
                     inlets=[inlet], outlets=[Outlet((0.0, y_out), (0.0, 1.0))],
                     domain=(-R - margin, R + margin, y_in - margin, y_out + margin),
                     info={"t_hit": t_hit})
