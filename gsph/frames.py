"""Output: the frames of a run (HDF5 + XDMF + PNG) and the checkpoint.

The swarm's fields are written from the state at the output times alone
(:meth:`Frames.sync_swarm`); every file holds the fields and a ``restart``
group (:mod:`gsph.checkpoint`), so each frame is a restart file.  On
several ranks one file is written collectively, rows by global id
(gsph/output.py).  Output times land exactly: the stepper shortens the step
before an output time (:attr:`Frames.next_output`).
"""
from __future__ import annotations

import os
import time

import numpy as np

from . import checkpoint, fluid, output
from .interpolation import interpolate
from .monitor import timed


class Frames:
    """The output of one run (``run``: the :class:`gsph.simulation.Simulation`
    whose parts it reads: state, table, evaluator, layout, swarm, walls)."""

    def __init__(self, run):
        self.run = run
        self.list: list[tuple[float, str, int]] = []
        self.index = 0               # number of the next particles_NNNN.h5
        self.next_output = 0.0
        self.fields_current = False  # the swarm holds the state's fields
        self.last_checkpoint = time.perf_counter()

    # ------------------------------------------------------------- times
    def advance(self, t: float) -> None:
        """The next output time after ``t``."""
        case = self.run.case
        every = case.output_every
        if case.output_times:      # the case's own frame times
            later = [s for s in case.output_times if s > t + 1e-9 * every]
            self.next_output = later[0] if later else float("inf")
            return
        while self.next_output <= t + 1e-9 * every:
            self.next_output += every

    def due(self, t: float, t_end: float) -> bool:
        tol = 1e-9 * min(self.run.case.output_every, t_end)
        return t >= self.next_output - tol or t >= t_end - tol

    # ------------------------------------------------------------ fields
    def _output_shape(self, nodes):
        """The particle shape functions at the current state, without a
        second full set alive next to the last evaluation's (its N and
        grad N, about 570 B per particle): the last evaluation's set itself
        where it was built at this very state (the leapfrog), else that set
        is let go first (no other scheme uses it after the step) and a new
        one of the values alone built (the output interpolates v^ (75) only)."""
        ev = self.run.evaluator
        last, key = ev.last, ev.shape_state
        if last is not None and last.shape_particles is not None:
            if (key is not None and np.array_equal(key[0], nodes.x)
                    and np.array_equal(key[1], nodes.rho)):
                return last.shape_particles
            if not ev.keep_shape_state:
                last.shape_particles = None
        return ev.particle_shape(nodes.x, nodes, gradients=False)

    def sync_swarm(self) -> dict[str, np.ndarray]:
        """Write the current state into the swarm fields; return all fields."""
        r = self.run
        x, v, rho = r.unpack(r.Y)
        nf, ev, b = r.n_fluid, r.evaluator, r.boundary
        # interpolated velocity (75) of the *current* state (the one stored
        # in the last evaluation belongs to a stage, not to this state)
        nodes = r.layout.extend(np.array(x), np.array(v), np.array(rho), r.table,
                                r.n_fluid_global)
        sf = self._output_shape(nodes)
        b.update_mirror(ev.approx, nodes.x, nodes.mass / nodes.rho, nodes.rho,
                        nodes.rho0, nodes.kappa)
        vhat = interpolate(sf.indptr, sf.indices, sf.N, b.nodal_velocity(nodes.v))
        fallback = np.array(sf.fallback[:nf])
        del sf
        vhat = vhat[:nf]
        r.layout.invalidate()   # the leapfrog's shape functions are not these
        t = r.time
        p = fluid.tait_pressure(rho, r.table.rho0_p, r.table.kappa_p, r.cfg.gamma)
        if r.opts["scheme"] == "projection":     # the last solve's p(x_i); 0 before it
            projected = getattr(r.stepper.ctx, "values", None)
            ok = projected is not None and len(projected) == nf
            p = np.array(projected) if ok else np.zeros(nf)
        fl = slice(0, nf)
        nws = r.n_wall_swarm
        with r.particles.fields("position", "nodal_velocity", "velocity", "density",
                                "volume", "pressure", "mls_fallback") as (X, V, VH, R, VOL,
                                                                          P, FB):
            X[fl] = x
            V[fl] = v
            VH[fl] = vhat
            R[fl, 0] = rho
            VOL[fl, 0] = r.table.mass / rho
            P[fl, 0] = p
            FB[fl, 0] = fallback
            nfs = r.n_fixed_swarm
            if nfs:            # the boundary nodes' current parameters (rank 0)
                fx = slice(nf + nws, nf + nws + nfs)
                V[fx] = b.v[:nfs]
                VH[fx] = b.v[:nfs]
                R[fx, 0] = b.rho[:nfs]
            if r.walls.moving:       # the walls where they are now
                r.walls.at(t)
                wl = slice(nf, nf + nws)
                X[wl] = r.walls.x[:nws]
                VH[wl] = r.walls.v[:nws]
        self.fields_current = True
        return self.current_fields

    @property
    def current_fields(self) -> dict[str, np.ndarray] | None:
        """The output fields of the last frame, this rank's: read from the
        swarm, which is written at the outputs alone, rather than kept as a
        copy (about 110 B per particle) between them; None before the first
        output or after the swarm was refilled (inflow, outflow, migration)."""
        if not self.fields_current:
            return None
        return {name: self.run.particles.get(name) for name in output.OUTPUT_FIELDS}

    # ------------------------------------------------------------- files
    def write_state(self, path: str, **extra) -> dict:
        """One HDF5 file of the current state (fields + restart group)."""
        r = self.run
        fields = self.sync_swarm()
        ts = r.stepper.ts
        attrs = {"time": r.time, "step": r.step_count,
                 "dt": ts.getTimeStep() if ts else 0.0, "case": r.case.name,
                 "dim": r.dim, **extra}
        output.write_particles(path, fields, attrs,
                               groups={"restart": checkpoint.restart_data(r)},
                               comm=r.layout.mpi)
        return fields

    def write_checkpoint(self, name: str = "checkpoint.h5") -> str | None:
        """The current state to ``<output_dir>/checkpoint.h5`` (atomic; not a
        frame of the series, but restartable like one)."""
        r = self.run
        if r.output_dir is None:
            return None
        path = os.path.join(r.output_dir, name)
        self.write_state(path)
        self.last_checkpoint = time.perf_counter()
        return path

    def write_output(self, t: float) -> None:
        r = self.run
        with timed("gsph.output"):
            if r.output_dir is None:
                self.sync_swarm()
                self.advance(t)
                return
            name = f"particles_{self.index:04d}.h5"
            # the file's restart data lists itself among the frames
            self.index += 1
            self.list.append((t, name, r.n_fluid_global + r.n_wall + r.n_fixed))
            self.write_state(os.path.join(r.output_dir, name))
            if r.case.png_frames and r.opts["png"]:
                self.write_png(os.path.join(r.output_dir, name.replace(".h5", ".png")),
                               t, color_by="fluid")
            if r.layout.rank == 0:
                output.write_xdmf(os.path.join(r.output_dir, "particles.xdmf"),
                                  self.list, r.dim)
                walls = os.path.join(r.output_dir, "walls.vtk")
                if not os.path.exists(walls):     # walls at rest: once per run
                    if r.walls.model != "particles":
                        r.walls.vtk(walls)
                    elif r.case.wall_facets is not None and not r.walls.moving:
                        output.write_facets_vtk(walls, r.case.wall_facets[0])   # the geometry
            if r.case.on_output is not None:
                r.case.on_output(r.view)
            self.advance(t)

    def write_png(self, path: str, t: float, color_by: str | None = None) -> None:
        """A PNG of the current fields (every rank's, drawn by rank 0)."""
        fields = self.run.layout.gather_to_root(self.current_fields)
        if fields is None:
            return
        kw = {} if color_by is None else {"color_by": color_by}
        output.write_png(path, fields, t, self.run.case.name,
                         facets=getattr(self.run.walls, "vertices", None), **kw)
