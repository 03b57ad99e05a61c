"""Stepping: one PETSc TS for the whole run, and what happens around a step.

Before a step: the explicit limit of section 8 (:meth:`Stepper.stable_dt`),
shortened to land on output times and the end.  After a step, in order
(:attr:`Stepper.after_step`): the quadrature's moving points, periodic
wrapping, the inlets' buffers, the state check, the particle check
(``-gsph_debug``), the case's observer, the probes (:mod:`gsph.probes`),
the output (and the case's stop test, which may end the run there), progress,
signals and
checkpoints, and whether the particle set changes (inflow/outflow,
migration), which stops the TS; :meth:`Stepper.run` then relayouts and goes
on with the same TS.
"""
from __future__ import annotations

import os
import signal
import sys
import time

import numpy as np
from petsc4py import PETSc

from . import checkpoint, integrator, state
from .probes import Probes
from .projection_scheme import ProjectionScheme, stable_dt as projection_dt
from .sensors import WallSensors
from .checks import SimulationDiverged, worst
from .monitor import Progress, stage, timed

# petsc4py (3.18) wrappers of a TS whose solve raised from a callback
# over-release it when freed early, and PETSc then crashes at exit: the
# failed callbacks' frames are kept alive until PETSc's finalize
_FAILED_CALLBACKS: list[BaseException] = []


class RunInterrupted(RuntimeError):
    """SIGINT/SIGTERM arrived; a checkpoint was written at ``path``."""

    def __init__(self, signum: int, step: int, time: float, path: str | None):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum
        self.step = step
        self.time = time
        self.path = path


class Stepper:
    """The TS of one run (``run``: the Simulation) and its step actions."""

    def __init__(self, run):
        self.run = run
        self.ts = None
        self.ctx = None           # the python TS context (PC or leapfrog)
        self.error: BaseException | None = None
        self.signal: int | None = None
        self.wall_seconds = 0.0
        self.failed = False
        self.stopped = False      # the case's stop test ended the run
        self.probes = Probes(run)
        self.sensors = WallSensors(run)
        self.output_written = False
        self.after_step = [self._advance_points, self._wrap_periodic,
                           self._inlets, self._check, self._observe,
                           self._probe, self._output, self._sense, self._progress,
                           self._signals,
                           self._checkpoint, self._particle_set]

    # ------------------------------------------------------------------ TS
    def create(self, dt0: float, t0: float, step0: int) -> None:
        r = self.run
        self.error = None
        leapfrog = (r.evaluate, r.drift_rates, lambda: r.evaluator.last, r.dim)
        context = (ProjectionScheme(r, self._guarded) if r.opts["scheme"] == "projection"
                   else None)
        self.ts, self.ctx = integrator.create_ts(
            r.layout.solver_comm, self._guarded(r.rhs), r.Y, r.case.end_time, dt0,
            self._guarded(self._before_step), self._guarded(self._after_step),
            scheme=r.opts["scheme"], leapfrog=leapfrog, t0=t0, step0=step0,
            context=context, dim=r.dim)
        # a context whose drift takes the last evaluation's shape functions
        # says so (the leapfrog); the frames may then reuse them too
        r.evaluator.keep_shape_state = (self.ts.getType() == PETSc.TS.Type.PYTHON
                                        and getattr(self.ctx, "reuses_shape_functions",
                                                    False))

    def setup(self, r) -> None:
        """The TS after the first evaluation; on restart (``r``, the file)
        the evaluation's history and the integrator's from the file."""
        run = self.run
        ev = run.evaluator.last
        if r is not None and "acceleration" in r.arrays:
            rows = run.file_rows
            ev.acceleration = np.array(r.arrays["acceleration"], dtype=float)[rows]
            ev.move_velocity = np.array(r.arrays["move_velocity"], dtype=float)[rows]
            run.table.ksp_guess = np.array(r.arrays.get("ksp_guess", r.arrays["acceleration"]),
                                     dtype=float)[rows]
        dt0 = r.dt if (r is not None and r.dt > 0) else self.stable_dt()
        self.create(dt0, r.time if r is not None else 0.0, r.step if r is not None else 0)
        if r is not None:
            history = (r.arrays.get("rates") if r.attrs.get("scheme") == run.opts["scheme"]
                       else None)
            if history is not None:       # the file's rows by id -> this rank's
                history = checkpoint.local_packed(history, run.n_fluid_global,
                                                  run.file_rows, run.dim)
            integrator.restore_history(self.ctx, run.Y, history)

    def rates(self, writable: bool = False) -> np.ndarray | None:
        """The predictor-corrector's F^(k-1/2) (the integrator history)."""
        v = getattr(self.ctx, "rates", None)
        return None if v is None else v.getArray(readonly=not writable)

    def relayout(self, Y: PETSc.Vec, packed) -> None:
        """The same TS on the new state Vec ``Y`` of another particle set,
        at the same time, step and dt, with the history ``packed``."""
        ts = self.ts
        t, dt, steps = ts.getTime(), ts.getTimeStep(), self.run.step_count
        if hasattr(self.ctx, "reset"):     # the old layout's history Vecs
            self.ctx.reset()
        ts.reset()
        ts.setDM(state.field_dm(Y, self.run.dim))     # before the RHS, which the DM keeps
        ts.setRHSFunction(self._guarded(self.run.rhs), Y.duplicate())
        ts.setSolution(Y)
        ts.setTime(t)
        ts.setTimeStep(dt)
        ts.setStepNumber(steps)
        integrator.restore_history(self.ctx, Y, packed)

    def _guarded(self, fn):
        """petsc4py turns a Python exception in a callback into a PETSc error;
        keep the original so the driver can report it cleanly."""
        def call(*args):
            try:
                return fn(*args)
            except Exception as exc:   # noqa: BLE001 - re-raised after solve
                if self.error is None:
                    self.error = exc
                raise
        return call

    # ----------------------------------------------------------- the step
    def stable_dt(self) -> float:
        """The explicit limits of section 8 over all ranks (or -gsph_dt)."""
        r = self.run
        o, cfg, ev = r.opts, r.cfg, r.evaluator.last
        if o["dt"] > 0:
            return o["dt"]
        _, _, rho = r.unpack(r.Y)
        n = r.n_fluid
        vmax = float(integrator.max_norm(ev.move_velocity)) if n else 0.0
        amax = float(integrator.max_norm(ev.acceleration)) if n else 0.0
        rho_min = float(rho.min()) if n else cfg.rho0
        vmax, amax = r.layout.allreduce(np.array([vmax, amax]), "max")
        rho_min = r.layout.allreduce(rho_min, "min")
        # the bulk viscosity zeta = alpha rho c0 h adds to the viscous limit
        mu_eff = float(r.table.mu_p.max(initial=cfg.mu)) + cfg.zeta_per_rho * rho_min
        if o["scheme"] == "projection":      # the projected velocities and accelerations
            vmax, amax = r.layout.allreduce(np.array(self.ctx.flow_maxima(vmax, amax)
                                                     if self.ctx is not None else
                                                     [vmax, amax]), "max")
            return projection_dt(cfg.h, float(vmax), float(amax), mu_eff, float(rho_min),
                                 o["cfl"], o["cfl_viscous"], o["cfl_force"])
        # an iterated consistent mass raises the highest frequency (by up to
        # sqrt(k) in theory; gsph.mass_iterated): the acoustic and viscous
        # limits scale by its measured factor 1/k
        s = getattr(r.consistent, "dt_factor", 1.0)
        return integrator.stable_dt(cfg.h, cfg.c0, float(vmax), float(amax), mu_eff,
                                    float(rho_min), s * o["cfl"], s * o["cfl_viscous"],
                                    o["cfl_force"])

    def _before_step(self, ts) -> None:
        r = self.run
        t = ts.getTime()
        dt = self.stable_dt()
        if dt < r.opts["dt_min"]:
            x, _, _ = r.unpack(r.Y)
            a = np.sqrt((r.evaluator.last.acceleration ** 2).sum(1))
            raise SimulationDiverged(
                f"time step {dt:.3e} s fell below -gsph_dt_min "
                f"{r.opts['dt_min']:.3e} s; largest accelerations at "
                + worst(a, x, "|a|", ids=r.table.ids), r.step_count, t)
        # land exactly on output times, probe times and on the final time
        t_end = ts.getMaxTime()
        for target in (r.frames.next_output, self.probes.next_sample,
                       self.sensors.next_sample, t_end):
            if t < target - 1e-12 * max(1.0, abs(target)) and t + dt > target:
                dt = target - t
        if t + dt > t_end - 1e-12 * max(1.0, abs(t_end)):
            dt = t_end - t      # an output time a round-off short of the end
        ts.setTimeStep(dt)
        if hasattr(r.quadrature, "pre_step"):
            r.quadrature.pre_step(r.view, t, dt)

    def _after_step(self, ts) -> None:
        self.run.step_count += 1
        t, dt = ts.getTime(), ts.getTimeStep()
        for action in self.after_step:
            action(ts, t, dt)

    def _advance_points(self, ts, t, dt):
        if hasattr(self.run.quadrature, "post_step"):
            self.run.quadrature.post_step(self.run.view, t, dt)

    def _wrap_periodic(self, ts, t, dt):
        """Positions back in the box (after the quadrature took the step's
        displacements)."""
        r = self.run
        per = r.evaluator.approx.periodic
        if per is not None:
            x = state.split(r.Y.getArray(), r.dim, r.n_fluid)[0]
            x[:] = per.wrap(x)

    def _inlets(self, ts, t, dt):
        self.run.relayout.constrain_inlets()

    def _check(self, ts, t, dt):
        r = self.run
        r.check_state(t)
        if r.opts["debug"]:
            r.check_particles()

    def _observe(self, ts, t, dt):
        if self.run.case.on_step is not None:
            self.run.case.on_step(self.run.view)

    def _probe(self, ts, t, dt):
        self.probes.after_step(t)

    def _output(self, ts, t, dt):
        r = self.run
        self.output_written = r.frames.due(t, ts.getMaxTime())
        if self.output_written:
            r.frames.write_output(t)
            # the case's stop test (a steady state): the TS ends here, and
            # the run with it as at its end time (this output is the last)
            if r.case.stop is not None and r.case.stop(r.view):
                self.stopped = True
                ts.setConvergedReason(PETSc.TS.ConvergedReason.CONVERGED_USER)

    def _sense(self, ts, t, dt):
        self.sensors.after_step(t, self.output_written)

    def _progress(self, ts, t, dt):
        self.progress(t, self.run.step_count, dt)

    def _signals(self, ts, t, dt):
        if self.signal is not None:
            path = self.run.frames.write_checkpoint()
            raise RunInterrupted(self.signal, self.run.step_count, t, path)

    def _checkpoint(self, ts, t, dt):
        every = self.run.opts["checkpoint_every"]
        fr = self.run.frames
        if every > 0 and time.perf_counter() - fr.last_checkpoint >= 60.0 * every:
            fr.write_checkpoint()

    def _particle_set(self, ts, t, dt):
        """Particles enter or leave, or left their part: the TS stops here
        (after the output of this state) and :meth:`run` goes on with the
        new particle set."""
        r, t_end = self.run, ts.getMaxTime()
        tol = 1e-9 * min(r.case.output_every, t_end)
        if t >= t_end - tol or r.step_count >= ts.getMaxSteps() or self.stopped:
            return
        rl = r.relayout
        if r.case.open:
            change = rl.inflow_changes(t)
            if change is not None:
                rl.pending = ("resize", change)
        if rl.pending is None:
            x, _, _ = r.unpack(r.Y)
            move, rebalance = r.layout.needs_relayout(x, r.n_fluid)
            if move:
                rl.pending = ("migrate", rebalance)
        if rl.pending is not None:
            ts.setConvergedReason(PETSc.TS.ConvergedReason.CONVERGED_USER)

    # ----------------------------------------------------------------- run
    def _on_signal(self, signum, frame) -> None:
        """SIGINT/SIGTERM: finish the step, write checkpoint.h5, stop.  A
        second signal stops at once, with exit status 128 + n and no
        checkpoint: an exception raised here would leave through a TS
        callback or a compiled call (a traceback, then a crash at exit), so
        the process ends here; the files written so far are whole (each is
        written under a temporary name and renamed)."""
        if self.signal is not None:
            sys.stderr.write(f"gsph: stopped at once by a second signal "
                             f"({signal.Signals(signum).name}); no checkpoint written\n")
            sys.stderr.flush()
            os._exit(128 + signum)
        self.signal = signum

    def run_loop(self) -> None:
        """TS solves to the final time, relayouts between them."""
        r, ts = self.run, self.ts
        self.progress = Progress(ts.getMaxTime(), r.opts["monitor_every"],
                                 rank=r.layout.rank)
        st = stage("gsph.timestepping")
        st.push()
        t0 = time.perf_counter()
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        rl = r.relayout
        try:
            self.probes.start(ts.getTime())     # the start state's sample
            self.sensors.start(ts.getTime())
            if r.case.open:      # a restart from a step where particles were due
                change = rl.inflow_changes(ts.getTime())
                if change is not None:
                    rl.resize(*change)
            while True:
                self.ts.solve(r.Y)
                if rl.pending is None:
                    break
                kind, arg = rl.pending
                rl.pending = None
                with timed("gsph.inflow" if kind == "resize" else "gsph.migrate"):
                    rl.resize(*arg) if kind == "resize" else rl.migrate(arg)
        except Exception as exc:
            # petsc4py hands back the callback's exception or a PETSc.Error
            self.failed = True
            err = self.error if self.error is not None else exc
            _FAILED_CALLBACKS.append(err)
            from .checks import NonFiniteState
            if isinstance(err, NonFiniteState):      # the step's own check, in effect
                raise SimulationDiverged(str(err), r.step_count, ts.getTime()) from None
            raise err from None
        finally:
            st.pop()
            for s, h in old.items():
                signal.signal(s, h)
        self.wall_seconds = time.perf_counter() - t0
