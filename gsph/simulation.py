"""A gsph run: the parts of the method composed, and the façade over them.

One time step, in the order the parts run (each module has one job):

- :mod:`gsph.config`: the resolved constants and the refusals, once;
- :mod:`gsph.layout`: this rank's rows, then its halo (none on one rank);
- :mod:`gsph.table`: the fluid particles' own arrays and materials;
- :mod:`gsph.approximation`, :mod:`gsph.boundary`, :mod:`gsph.wallset`:
  shape functions (with periodic images and boundary-node columns), the
  boundary nodes, the walls of boundary particles;
- :mod:`gsph.evaluation`: one evaluation of the discrete equations, the
  method's terms in order;
- :mod:`gsph.stepping`: the TS and what runs before and after each step;
- :mod:`gsph.checks`, :mod:`gsph.frames`, :mod:`gsph.checkpoint`,
  :mod:`gsph.diagnostics`, :mod:`gsph.relayout`: checks, output, restart
  data, summary, and a new particle set (inflow/outflow, migration).

Cases and quadratures see the run through :class:`gsph.view.RunView`.
"""
from __future__ import annotations

import atexit
import dataclasses
import os
import weakref

import numpy as np
from petsc4py import PETSc

from . import checkpoint, diagnostics, restart, state
from .boundary import make_boundary_nodes
from .case import CaseSetup
from .checks import SimulationDiverged, particles_problem, state_problem
from .config import Config, domain_box, refusal
from .diagnostics import Diagnostics
from .evaluation import Evaluation, Evaluator
from .approximation import Approximation
from .frames import Frames
from .initial import initial_velocity_parameters
from .layout import Layout
from .mass_iterated import consistent_mass
from .monitor import timed
from .options import case_default
from .particles import run_swarm
from .periodic import Periodic
from .quadrature_table import make_quadrature
from .relayout import Ledger, Relayout
from .stepping import RunInterrupted, Stepper
from .table import FluidTable, Materials, initial_fluid
from .view import RunView
from .wall_facets import FacetWalls
from .wall_planes import PlaneWalls
from .wallset import WallSet

__all__ = ["Simulation", "SimulationDiverged", "RunInterrupted", "Evaluation"]

# Simulations not destroyed by their owner: a TS still alive at PETSc's
# finalize (its callbacks hold the Simulation) crashed the interpreter at exit
# with SEGV and an MPI_ABORT.  Python's atexit handlers run before petsc4py's
# finalize (a C-level exit function), so they are destroyed here first.
_LIVE: "weakref.WeakSet[Simulation]" = weakref.WeakSet()


@atexit.register
def _destroy_live() -> None:
    for sim in list(_LIVE):
        sim.destroy()


class Simulation:
    """A gsph run of one case, on the ranks of ``comm`` (one or several)."""

    def __init__(self, case: CaseSetup, opts: dict, output_dir: str | None = None,
                 comm=PETSc.COMM_WORLD, restart_from: restart.RestartData | None = None,
                 options_used: dict[str, str] | None = None):
        try:
            self._build(case, opts, output_dir, comm, restart_from, options_used)
        except BaseException:
            # a set-up that fails half-way (a bad -gsph_probes found late)
            # frees the PETSc objects it made: left to the garbage collector
            # after PETSc's finalize, a KSP with a python PC crashes the exit
            self._discard_partial()
            raise

    def _discard_partial(self) -> None:
        _LIVE.discard(self)
        stepper = getattr(self, "stepper", None)
        parts = [getattr(stepper, "ts", None), getattr(self, "consistent", None),
                 getattr(self, "Y", None), getattr(self, "particles", None)]
        for part in parts:
            if part is not None:
                part.destroy()

    def _build(self, case, opts, output_dir, comm, restart_from, options_used) -> None:
        if opts["scheme"] == "projection":
            projection_defaults(opts)
        why = refusal(case, opts, comm.getSize())
        if why is not None:
            raise ValueError(why)
        self.case, self.opts, self.output_dir = case, opts, output_dir
        self.cfg = cfg = Config.resolve(case, opts)
        self.dim = cfg.dim
        self.restarted = restart_from
        self.options_used = dict(options_used or {})
        self.layout = Layout(comm, halo=2.0 * cfg.cutoff * (1.0 + 1e-9),
                             imbalance=opts["mpi_imbalance"])
        init = initial_fluid(case, restart_from, self.layout, cfg.dim)
        self.file_rows, self.n_fluid_global = init.rows, init.n_global
        ids, rows, nf0 = init.ids, init.rows, len(case.fluid_position)
        materials = Materials(case.materials or [{"name": "fluid", "rho0": case.rho0,
                                                  "mu": case.mu}], cfg.c0, cfg.gamma)
        self.table = FluidTable(materials, ids, init.mass, init.fluid, cfg.dim)
        if restart_from is not None:
            restart.check_against(restart_from, case, nf0)
        periodic = (Periodic(case.periodic, cfg.cutoff)
                    if any(b is not None for b in case.periodic) else None)
        self.layout.set_periodic(periodic)
        self.boundary = make_boundary_nodes(case, cfg, case.gravity, periodic, self.layout)
        self.walls = (PlaneWalls(case, cfg, opts) if opts["wall_model"] == "planes"
                      else FacetWalls(case, cfg, opts) if opts["wall_model"] == "facets"
                      else WallSet(case, cfg, opts, periodic))
        # every rank keeps all walls and boundary nodes for the forces; rank 0
        # has them in the swarm (ghost nodes, rebuilt at each evaluation from
        # the particles, are not in it)
        self.n_wall = self.walls.n
        self.n_fixed = 0 if self.boundary.follow else self.boundary.n
        self.n_wall_swarm = self.n_wall if self.layout.rank == 0 else 0
        self.n_fixed_swarm = self.n_fixed if self.layout.rank == 0 else 0
        fpos, fden = init.position, init.density
        self.particles = run_swarm(comm, case, cfg.dim, fpos, fden, init.source_mass,
                                   self.table, self.n_wall_swarm, self.boundary,
                                   self.n_fixed_swarm)
        if restart_from is not None:
            self.particles.set("mass", self.table.mass, where=slice(0, len(rows)))
        self.domain = domain_box(case)
        self.ledger = Ledger(total_mass_initial=0.0, next_id=nf0 + self.n_wall + self.n_fixed,
                             id_sums=self.layout.id_sums(ids, self.n_fluid_global))
        self.diagnostics = Diagnostics(case, self.layout, cfg.gamma, cfg.kappa)
        self.consistent = consistent_mass(self.layout.solver_comm, cfg.mass_solver,
                                          opts["mass_iterations"])
        self.quadrature = make_quadrature(opts["quadrature"])
        self.view = RunView(self)
        self.evaluator = Evaluator(cfg, opts, Approximation(cfg, opts, periodic),
                                   self.boundary, self.walls, self.quadrature,
                                   self.consistent, np.asarray(case.gravity, dtype=float),
                                   self.view, self.table, self.layout.allreduce)
        self.relayout = Relayout(self)
        self.frames = Frames(self)
        self.stepper = Stepper(self)
        self.step_count = 0
        self.init_iterations: list[int] = []
        self._initial_state(case, init, restart_from)
        # a quadrature with its own moving points builds them here and is
        # told of every step (see gsph/quadrature.py, "hooks")
        if hasattr(self.quadrature, "setup"):
            self.quadrature.setup(self.view)
        if restart_from is not None:
            checkpoint.restore_bookkeeping(self, restart_from)

    def _initial_state(self, case, init, restart_from) -> None:
        """The state Vec Y = [x, v, rho] (gsph.state) at the start: the
        case's positions and densities with the velocity parameters of (99),
        or a restart file's state exactly; the boundary nodes' values from it."""
        cfg = self.cfg
        self.Y = self.layout.state_vec(len(init.rows), state.width(cfg.dim))
        y_x, y_v, y_rho = state.split(self.Y.getArray(), cfg.dim)
        y_x[:] = init.position
        y_rho[:] = init.density
        if restart_from is None:
            with timed("gsph.init"):
                y_v[:] = self.initial_velocity_parameters(np.asarray(
                    case.fluid_velocity, dtype=float).reshape(-1, cfg.dim)[init.ids])
        else:    # the state of the file, exactly
            f = restart_from.fluid
            y_x[:] = np.asarray(f["position"], dtype=float)[init.rows]
            y_v[:] = np.asarray(f["nodal_velocity"], dtype=float)[init.rows]
            y_rho[:] = np.asarray(f["density"], dtype=float).ravel()[init.rows]
        self.ledger.total_mass_initial = self.layout.allreduce(float(self.table.mass.sum()))
        _LIVE.add(self)      # destroyed at exit unless its owner does it
        if self.boundary.n:      # the boundary nodes' initial values
            x0, v0, rho0 = (np.array(a) for a in self.unpack(self.Y))
            nodes = self.layout.extend(x0, v0, rho0, self.table, self.n_fluid_global)
            self.boundary.update_mirror(self.evaluator.approx,
                                        self.evaluator.approx.wrap(nodes.x),
                                        nodes.mass / nodes.rho, nodes.rho, nodes.rho0,
                                        nodes.kappa)

    # --------------------------------------------------------------- state
    @property
    def n_fluid(self) -> int:
        return len(self.table)

    @property
    def time(self) -> float:
        ts = self.stepper.ts
        return ts.getTime() if ts is not None else 0.0

    def unpack(self, Y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # writeable views, as the TS hands its stages to the right-hand side:
        # numba compiles a kernel once per writeable flag of its arguments, and
        # two variants of one kernel may round differently
        a = Y.getArray() if isinstance(Y, PETSc.Vec) else Y
        return state.split(a, self.dim, self.n_fluid)

    @property
    def mass(self) -> np.ndarray:
        return self.table.mass

    @property
    def last(self) -> Evaluation | None:
        return self.evaluator.last

    @property
    def ts(self):
        return self.stepper.ts

    @property
    def current_fields(self) -> dict | None:
        return self.frames.current_fields

    def gather_fluid(self) -> dict[str, np.ndarray]:
        """Every fluid particle's position, velocity parameters, density,
        mass and fluid id, ordered by global id, on every rank."""
        x, v, rho = self.unpack(self.Y)
        t = self.table
        d = {"x": x, "v": v, "rho": rho, "mass": t.mass, "fluid": t.fluid_id}
        return {k: self.layout.by_id(t.ids, np.asarray(a)) for k, a in d.items()}

    # ------------------------------------------------------------ the method
    def initial_velocity_parameters(self, vhat0, zero_guess: bool = False) -> np.ndarray:
        """(99) for this rank's particles (:mod:`gsph.initial`)."""
        x, _, rho = self.unpack(self.Y)
        nodes = self.layout.extend(np.array(x), np.zeros_like(x), np.array(rho),
                                   self.table, self.n_fluid_global)
        out, self.init_iterations = initial_velocity_parameters(
            vhat0, nodes, self.evaluator, self.layout, self.opts["init_solve"], zero_guess)
        return out

    def shape_at(self, xq, x, rho, boundary_nodes: bool = True, gradients: bool = True):
        """Shape functions of this rank's particles (and the boundary nodes)
        at the points ``xq`` (:meth:`gsph.approximation.Approximation.shape_at`)."""
        return self.evaluator.approx.shape_at(xq, x, self.table.mass / rho,
                                              self.boundary if boundary_nodes else None,
                                              gradients=gradients)

    def particle_shape_functions(self, x, rho, gradients: bool = True):
        return self.shape_at(x, x, rho, gradients=gradients)

    def evaluate(self, x, v, rho, t: float | None = None) -> Evaluation:
        """One evaluation at state (x, v, rho) and time ``t`` (moving walls;
        default: the TS time), of this rank's particles with their halo."""
        nodes = self.layout.extend(x, v, rho, self.table, self.n_fluid_global)
        if self.opts["scheme"] == "projection":      # a* without the Tait pressure
            nodes = dataclasses.replace(nodes, kappa=np.zeros_like(nodes.kappa))
        return self.evaluator.evaluate(nodes, self.time if t is None else t)

    def drift_rates(self, last, x, v, rho):
        """The leapfrog's drift: motion velocity and density rate with the
        shape functions of the evaluation ``last``."""
        nodes, fresh = self.layout.with_velocity(x, v, rho, self.table, self.n_fluid_global)
        return self.evaluator.drift(last, nodes, fresh)

    def rhs(self, ts, t, Y, F) -> None:
        x, v, rho = self.unpack(Y)
        ev = self.evaluate(x, v, rho, t)
        with timed("gsph.integrate"):
            dx_dt, dv_dt, drho_dt = state.split(F.getArray(), self.dim, self.n_fluid)
            dx_dt[:] = ev.move_velocity
            dv_dt[:] = ev.acceleration
            drho_dt[:] = ev.density_rate

    # --------------------------------------------------------------- checks
    def check_state(self, t: float) -> None:
        """Stop on a non-finite state, a particle outside the domain box or
        a density outside [0.5, 2] rho0 (every rank, the first rank's finding)."""
        x, v, rho = self.unpack(self.Y)
        msg = state_problem(self.Y.getArray(), x, v, rho, self.domain,
                            self.table.rho0_p, self.table.ids)
        msg = self.layout.first_message(msg)
        if msg:
            raise SimulationDiverged(msg, self.step_count, t)

    def check_particles(self) -> None:
        """No fluid particle lost or duplicated (:func:`gsph.checks.particles_problem`)."""
        t, led = self.table, self.ledger
        msg = particles_problem(self.layout, self.n_fluid, t.ids, t.mass,
                                self.n_fluid_global, led.id_sums, led.expected_mass)
        if msg:
            raise SimulationDiverged(msg, self.step_count, self.time)

    # ------------------------------------------------------------------ run
    def setup_ts(self):
        """The first evaluation (the rates of the first dt) and the TS."""
        x, v, rho = self.unpack(self.Y)
        ev = self.evaluate(x, v, rho)
        d, t = self.diagnostics, self.table
        if d.initial is None:
            d.initial = d.conserved(x, ev.interpolated_velocity, rho, t.mass, t.rho0_p,
                                    t.kappa_p)
        self.stepper.setup(self.restarted)
        self.relayout.constrain_inlets()
        return self.stepper.ts

    def run(self) -> dict:
        """Run to the final time; returns the summary."""
        if self.stepper.ts is None:
            self.setup_ts()
        if self.restarted is None or not self.frames.list:
            # a fresh run, or a restart into another directory: the first frame
            self.frames.write_output(self.time)
        self.stepper.run_loop()
        if self.opts["scheme"] == "projection" and self.output_dir and self.layout.rank == 0:
            self.stepper.ctx.write_log(os.path.join(self.output_dir, "pressure.csv"))
        self.check_particles()
        ts = self.stepper.ts
        t = ts.getTime()
        self.stepper.progress(t, self.step_count, ts.getTimeStep(), force=True)
        fr = self.frames.list
        if not fr or abs(fr[-1][0] - t) > 1e-12 * max(1, t):
            self.frames.write_output(t)
            self.stepper.sensors.final_output(t)
        return self.summary()

    def summary(self) -> dict:
        return diagnostics.summary(self)

    def destroy(self):
        """Free the PETSc objects (TS, state vector, swarm, mass KSP); a
        second call does nothing.  Called at interpreter exit for the
        simulations still alive."""
        _LIVE.discard(self)
        if self.stepper.failed:
            # after a TS solve that raised from a callback, destroying the
            # TS by hand crashes PETSc at exit (gsph.stepping._FAILED_CALLBACKS)
            return
        if self.consistent is not None:
            self.consistent.destroy()
            self.consistent = None
        if hasattr(self.stepper.ctx, "free"):     # the projection's KSP
            self.stepper.ctx.free()
        if self.stepper.ts is not None:
            self.stepper.ts.destroy()
            self.stepper.ts = None
        self.Y.destroy()
        self.particles.destroy()


def projection_defaults(opts: dict) -> None:
    """What ``-gsph_scheme projection`` takes unless given: the particles
    carry and move with their velocity values (no solve (99)), and no
    density diffusion (the density is no pressure's source there)."""
    case_default(opts, "move", "nodal")
    case_default(opts, "init_solve", False)
    case_default(opts, "delta", 0.0)
