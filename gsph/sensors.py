"""Wall sensors (``sensors.csv``) and the force on each wall (``forces.csv``).

``-gsph_sensors "x,y,size;..."`` (3D ``x,y,z,size``) puts a sensor on the
wall through each point: its column ``p_k`` is the mean normal traction
[Pa] that the wall model applies over a patch ``size`` long (a square of
that side in 3D) centred there (:mod:`gsph.wall_loads`), sampled every
step or every ``-gsph_sensor_every`` simulated seconds.  ``forces.csv``
has ``t, Fx_<wall>, Fy_<wall>[, Fz_<wall>]`` per wall of the case: the
force on the wall [N; N/m in 2D], minus what the wall applies to the
fluid, with each output frame or every ``-gsph_force_every`` seconds.
Both continue across a restart (:mod:`gsph.series`) and sum every rank's
particles.
"""
from __future__ import annotations

import math
import os

import numpy as np

from . import wall_loads
from .monitor import timed
from .case import wall_gap
from .options import OptionError
from .series import Series, parse_rows


def parse_sensors(raw: str, dim: int) -> list[tuple[np.ndarray, float]]:
    """``"x,y,size;..."`` -> [(point, size)]; an :class:`OptionError`
    naming ``-gsph_sensors`` otherwise."""
    what = ",".join("xyz"[:dim]) + ",size"
    out = []
    for vals in parse_rows(raw, "gsph_sensors", dim + 1, what):
        if vals[-1] <= 0:
            raise OptionError(f"-gsph_sensors {raw!r}: the size of {what} must be > 0, "
                              f"got {vals[-1]:g}")
        out.append((np.array(vals[:dim]), vals[-1]))
    return out


class WallSensors:
    """The sensors and wall forces of one run (``run``: the Simulation)."""

    def __init__(self, run):
        self.run = run
        case, cfg, opts = run.case, run.cfg, run.opts
        # the walls: the boundary nodes' mirror planes, else the walls' own,
        # else the planes the case names its wall particles by
        self.planes = (list(case.mirror_planes) or list(run.walls.planes)
                       or list(case.wall_planes))
        self.names = wall_names = wall_loads.wall_names(self.planes, cfg.dim)
        walls = run.walls
        spacing = case.dx * opts["wall_spacing_ratio"]
        self.spacing = spacing
        # the wall particles lie the wall gap less half a spacing from their
        # walls' mirror planes (the fluid's integration boundary)
        self.tol = wall_gap(opts, case.dx) + spacing
        self.wall_chains = wall_loads.planes_through(self.planes, walls.x, self.tol,
                                                     walls.normal)
        # facets: each one's wall, by its centroid (its contacts' loads go there)
        self.facet_chains = (wall_loads.planes_through(self.planes, walls.centroids,
                                                       self.tol, walls.nrm)
                             if walls.model == "facets" else [])
        with_other = any(len(c) == 0 for c in self.wall_chains + self.facet_chains)
        self.n_walls = len(wall_names) if with_other else len(wall_names) - 1
        b = run.boundary
        # the boundary nodes' loads are the shares of the particles as
        # quadrature points (nodal quadrature) on ghost nodes
        self.nodes_ok = b.n == 0 or (b.follow and opts["quadrature"] == "nodal")
        raw = opts.get("sensors", "")
        self.sensors = [self._locate(p, size, raw) for p, size in parse_sensors(raw, cfg.dim)]
        if self.sensors and not self.nodes_ok:
            raise OptionError(f"-gsph_sensors {raw!r}: wall loads with boundary nodes need "
                              f"ghost nodes (-gsph_wall_nodes_layout ghosts) and nodal "
                              f"quadrature (-gsph_quadrature nodal)")
        if opts["force_every"] < 0 and opts["force_every"] != -1:
            raise OptionError(f"-gsph_force_every {opts['force_every']!r}: must be >= 0, "
                              f"or -1 (with each output)")
        # the projection's pressure acts on the mirror planes (its natural
        # boundary term)
        self.projection = opts["scheme"] == "projection" and bool(case.mirror_planes)
        self.on = bool(walls.present or b.n or self.projection) and self.nodes_ok
        out, rank, again = run.output_dir, run.layout.rank, run.restarted is not None
        axes = wall_loads.AXES[:cfg.dim]
        cols = ["t"] + [f"F{a}_{w}" for w in wall_names[:self.n_walls] for a in axes]
        self.forces = Series(None if out is None or not self.on else
                             os.path.join(out, "forces.csv"), cols,
                             max(opts["force_every"], 0.0), again, rank, "gsph_output_dir")
        self.with_output = opts["force_every"] < 0
        self.series = Series(None if out is None or not self.sensors else
                             os.path.join(out, "sensors.csv"),
                             ["t"] + [f"p_{k}" for k in range(len(self.sensors))],
                             opts["sensor_every"], again, rank, f"gsph_sensors {raw!r}")
        self.last_forces: np.ndarray | None = None     # (n_walls, dim), on the walls
        self.last_pressures: np.ndarray | None = None

    def _locate(self, point, size, raw):
        """The sensor's wall: the one plane within the walls' own distance
        of ``point`` (a point on the wall particles or on the plane) whose
        extent holds it (a point near a corner: the wall it is on)."""
        on = wall_loads.planes_through(self.planes, point[None, :], self.tol,
                                       margin=0.0)[0]
        if len(on) != 1:
            walls = ", ".join(f"{n} through {tuple(float(c) for c in p[0])}"
                              for n, p in zip(self.names, self.planes)) or "none"
            raise OptionError(f"-gsph_sensors {raw!r}: the point {tuple(point)} lies on "
                              f"{len(on)} walls of the case, not one (walls: {walls})")
        return on[0], point, size

    @property
    def next_sample(self) -> float:
        t = self.series.next_sample if self.sensors else math.inf
        return min(t, self.forces.next_sample if self.on and not self.with_output
                   else math.inf)

    def start(self, t0: float) -> None:
        agree = self.run.layout.first_message      # rank 0's reading of the files
        if self.sensors and not self.series.start(t0, agree):
            self.sample(t0, sensors=True, forces=False)
        if self.on and not self.forces.start(t0, agree):
            self.sample(t0, sensors=False, forces=True)
        self.series.advance(t0)
        self.forces.advance(t0)

    def after_step(self, t: float, output_written: bool) -> None:
        s = bool(self.sensors) and self.series.due(t)
        f = self.on and (output_written if self.with_output else self.forces.due(t))
        if s or f:
            self.sample(t, sensors=s, forces=f)
        if s:
            self.series.advance(t)
        if f and not self.with_output:
            self.forces.advance(t)

    def final_output(self, t: float) -> None:
        """The row of the run's last frame, written after the steps."""
        if self.on and self.with_output:
            self.sample(t, sensors=False, forces=True)

    def loads(self) -> wall_loads.PointLoads:
        """The point loads (on the fluid) of this rank's particles at the
        current state."""
        r = self.run
        x, v, rho = (np.array(a) for a in r.unpack(r.Y))
        loads = wall_loads.PointLoads(r.dim)
        ev = r.evaluator
        nr = r.n_fluid
        if r.walls.present and ev.last is not None:
            r.walls.at(r.time)
            # the velocity the last evaluation's wall forces saw; after a new
            # particle set and before its first evaluation, the motion velocity
            wv = ev.last.wall_velocity
            if wv is None or len(wv) != nr:
                wv = ev.last.move_velocity
            if r.walls.n:
                wall_loads.lennard_jones_loads(r.walls, self.wall_chains, self.spacing,
                                               ev.approx.wrap(x), wv, r.table.mass, loads)
            else:
                self._plane_loads(x, wv, loads)
        if self.projection:
            r.stepper.ctx.wall_loads(loads)
        if r.boundary.follow:     # on every rank: the halo exchange is collective,
            # while a rank far from the walls has no ghost nodes of its own
            nodes = r.layout.extend(x, v, rho, r.table, r.n_fluid_global)
            # this exchange must not stand for the next drift's (as the
            # output's does not: gsph.frames.Frames.sync_swarm)
            r.layout.invalidate()
            wall_loads.boundary_node_loads(ev.approx, r.boundary, r.cfg, nodes, nr,
                                           r.case.gravity, loads)
        return loads

    def _plane_loads(self, x, wv, loads) -> None:
        """The wall planes' or facets' contacts as point loads at their feet,
        a spacing of the fluid wide (gsph.wall_planes, gsph.wall_facets)."""
        r = self.run
        foot, force, k = r.walls.contact_loads(x, wv, r.table.mass)
        if len(foot):
            chains = ([self.facet_chains[i] for i in k] if self.facet_chains else
                      wall_loads.planes_through(self.planes, foot, self.tol, r.walls.nrm[k]))
            loads.add(foot, force, chains, r.case.dx)

    def sample(self, t: float, sensors: bool, forces: bool) -> None:
        with timed("gsph.sensors"):
            loads = self.loads()
            on_fluid = wall_loads.by_wall(loads, self.planes, len(self.names))
            patch = (wall_loads.patch_forces(loads, self.planes, self.sensors)
                     if self.sensors else np.zeros(0))
            both = self.run.layout.allreduce(np.concatenate([on_fluid.ravel(), patch]))
        d = self.run.dim
        # + 0.0: a wall without load reads 0, not -0
        self.last_forces = 0.0 - both[:on_fluid.size].reshape(on_fluid.shape)[:self.n_walls]
        area = np.array([size ** (d - 1) for _, _, size in self.sensors])
        self.last_pressures = both[on_fluid.size:] / area if self.sensors else np.zeros(0)
        if sensors:
            self.series.append(t, self.last_pressures)
        if forces:
            self.forces.append(t, self.last_forces.ravel())

    def summary(self) -> dict:
        if self.last_forces is None:
            return {}
        return {"wall_forces_final": {
            w: [float(c) for c in self.last_forces[k]]
            for k, w in enumerate(self.names[:self.n_walls])}}
