"""The solver: one evaluation of the right-hand side and the run loop.

Data flow of one evaluation (one TS stage), method.md sections 1-8:
neighbour lists -> shape functions N, grad N at the particles and at the
quadrature points -> grad v, sigma at the quadrature points -> internal and
body forces (67)-(68), boundary forces (111)-(113) spread by (94) -> mass
solve (KSP) or division by the lumped mass -> a; continuity (70) -> drho/dt;
interpolated velocity (75) -> dx/dt.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
from petsc4py import PETSc

from . import fluid, forces, integrator, output
from .case import CaseSetup
from .kernels import BOX_SUPPORT, KERNELS, SUPPORT
from .mass import ConsistentMass, MassSolveError, reason_name
from .monitor import Progress, max_rss_mb, stage, timed
from .neighbors import neighbor_lists
from .particles import FLUID, WALL, Particles
from .quadrature import make_quadrature
from .shape import ShapeFunctions, shape_functions

__all__ = ["Simulation", "SimulationDiverged", "Evaluation"]


class SimulationDiverged(RuntimeError):
    """The run produced a non-finite or unphysical state (message says why)."""

    def __init__(self, message: str, step: int, time: float):
        super().__init__(message)
        self.step = step
        self.time = time


@dataclass
class Evaluation:
    """Everything one RHS evaluation computed (kept for output and dt)."""
    shape_particles: ShapeFunctions
    interpolated_velocity: np.ndarray   # v^ (75)
    move_velocity: np.ndarray           # what dx/dt uses
    acceleration: np.ndarray
    density_rate: np.ndarray
    force: np.ndarray                   # F = f_int + f_ext + f_boundary
    lumped_mass: np.ndarray             # (56) row sums
    pressure_q: np.ndarray
    n_wall_contacts: int


class Simulation:
    """A gsph run of one case.  Serial for now (communicator ``comm``)."""

    def __init__(self, case: CaseSetup, opts: dict, output_dir: str | None = None,
                 comm=PETSc.COMM_WORLD):
        if comm.getSize() > 1:
            raise NotImplementedError("gsph runs on one MPI rank for now")
        self.comm = comm
        self.case = case
        self.opts = opts
        self.output_dir = output_dir
        self.dim = 2
        self.kernel_id = KERNELS[opts["kernel"]]
        self.box = BOX_SUPPORT[self.kernel_id]
        self.h = opts["hdx"] * case.dx
        self.cutoff = SUPPORT * self.h
        self.gamma = opts["gamma"]
        self.rho0 = case.rho0
        self.c0 = case.c0
        self.mu = case.mu
        self.kappa = fluid.tait_kappa(self.rho0, self.c0, self.gamma)
        self.gravity = case.gravity
        # bulk viscosity zeta = alpha rho c0 h in the stress (60)
        self.zeta_per_rho = opts["bulk_viscosity"] * self.c0 * self.h
        self.r0 = opts["wall_r0"] * self.h
        A = opts["wall_strength"]
        self.wall_A = A if A > 0 else 0.1 * self.c0 ** 2
        self.quadrature = make_quadrature(opts["quadrature"])

        nf = len(case.fluid_position)
        nw = len(case.wall_position)
        self.n_fluid, self.n_wall = nf, nw
        self.particles = Particles(self.dim, comm=comm)
        pos = np.concatenate([case.fluid_position, case.wall_position])
        kind = np.concatenate([np.full(nf, FLUID), np.full(nw, WALL)])
        dens = np.concatenate([case.fluid_density, np.full(nw, self.rho0)])
        mass = np.concatenate([case.fluid_mass, np.zeros(nw)])
        vol = np.concatenate([case.fluid_mass / case.fluid_density, np.zeros(nw)])
        normal = np.concatenate([np.zeros((nf, 2)), case.wall_normal])
        self.particles.fill({"position": pos, "kind": kind, "density": dens,
                             "mass": mass, "volume": vol, "normal": normal})
        self.mass = np.asarray(case.fluid_mass, dtype=float).copy()
        self.wall_x = np.ascontiguousarray(case.wall_position, dtype=float)
        self.wall_n = np.ascontiguousarray(case.wall_normal, dtype=float)
        self.wall_v = np.zeros_like(self.wall_x)

        self.consistent = (ConsistentMass(comm=PETSc.COMM_SELF)
                           if opts["mass"] == "consistent" else None)
        self.acc = np.zeros((nf, 2))      # previous acceleration: KSP guess
        self.last: Evaluation | None = None
        self.n_evaluations = 0
        self.fallback_fraction = 0.0

        # state Vec Y = [x, v, rho]
        self.Y = PETSc.Vec().createSeq(5 * nf, comm=PETSc.COMM_SELF)
        y = self.Y.getArray()
        y[:2 * nf] = np.asarray(case.fluid_position, dtype=float).ravel()
        y[4 * nf:] = case.fluid_density
        with timed("gsph.init"):
            y[2 * nf:4 * nf] = self.initial_velocity_parameters(
                case.fluid_velocity).ravel()
        self.ts = None
        self.frames: list[tuple[float, str, int]] = []
        self.step_count = 0
        self.next_output = 0.0
        self.total_mass_initial = float(self.mass.sum())
        # a quadrature with its own moving points builds them here and is
        # told of every step (see gsph/quadrature.py, "hooks")
        if hasattr(self.quadrature, "setup"):
            self.quadrature.setup(self)

    # ------------------------------------------------------------------ state
    def unpack(self, Y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = Y.getArray(readonly=True) if isinstance(Y, PETSc.Vec) else Y
        n = self.n_fluid
        return (a[:2 * n].reshape(n, 2), a[2 * n:4 * n].reshape(n, 2), a[4 * n:])

    # ------------------------------------------------------ initial conditions
    def initial_velocity_parameters(self, vhat0: np.ndarray,
                                    zero_guess: bool = False) -> np.ndarray:
        """Solve (99) ``sum_j N_j(x_i) v_j = v^0_i`` with a KSP (prefix
        ``init_``, default GMRES + Jacobi, rtol 1e-12); the initial guess is
        v^0 itself unless ``zero_guess``."""
        x, _, rho = self.unpack(self.Y)
        vhat0 = np.asarray(vhat0, dtype=float)
        if not np.any(vhat0):
            return np.zeros_like(vhat0)
        if not self.opts["init_solve"]:
            return vhat0.copy()
        sf = self.particle_shape_functions(x, rho)
        n = self.n_fluid
        A = PETSc.Mat().createAIJ(size=(n, n), csr=(sf.indptr, sf.indices, sf.N),
                                  comm=PETSc.COMM_SELF)
        A.assemble()
        ksp = PETSc.KSP().create(comm=PETSc.COMM_SELF)
        ksp.setOptionsPrefix("init_")
        ksp.setType(PETSc.KSP.Type.GMRES)
        ksp.getPC().setType(PETSc.PC.Type.JACOBI)
        ksp.setTolerances(rtol=1e-12, atol=1e-300, max_it=10000)
        ksp.setInitialGuessNonzero(True)
        ksp.setOperators(A)
        ksp.setFromOptions()
        b = PETSc.Vec().createSeq(n, comm=PETSc.COMM_SELF)
        s = b.duplicate()
        out = np.empty_like(vhat0)
        self.init_iterations = []
        for c in range(2):
            b.getArray()[:] = vhat0[:, c]
            s.getArray()[:] = 0.0 if zero_guess else vhat0[:, c]
            ksp.solve(b, s)
            r = ksp.getConvergedReason()
            if r < 0:
                raise MassSolveError(f"initial velocity solve (99) did not "
                                     f"converge: {reason_name(r)}; tune -init_ksp_* "
                                     f"or use -gsph_init_solve 0")
            self.init_iterations.append(ksp.getIterationNumber())
            out[:, c] = s.getArray()
        for o in (A, ksp, b, s):
            o.destroy()
        return out

    # -------------------------------------------------------------- evaluation
    def particle_shape_functions(self, x, rho) -> ShapeFunctions:
        with timed("gsph.neighbors"):
            ip, ind = neighbor_lists(x, x, self.cutoff, self.box)
        with timed("gsph.shape"):
            vol = self.mass / rho
            return shape_functions(x, x, vol, ip, ind, self.h, self.kernel_id,
                                   self.opts["shape"], self.opts["weight"],
                                   self.opts["mls_cond_max"])

    def evaluate(self, x, v, rho) -> Evaluation:
        """One evaluation of the discrete equations at state (x, v, rho)."""
        n = self.n_fluid
        sfp = self.particle_shape_functions(x, rho)
        q = self.quadrature.points(self, x, rho, sfp)
        with timed("gsph.forces"):
            f, lumped, pq = forces.galerkin_forces(
                q.shape.indptr, q.shape.indices, q.shape.N, q.shape.dNx,
                q.shape.dNy, q.weights, q.density, v, self.rho0, self.kappa,
                self.gamma, self.mu, self.gravity[0], self.gravity[1], n,
                self.zeta_per_rho)
        vhat, vmove, drho = self._motion(sfp, x, v, rho)
        contacts = 0
        if self.n_wall:
            with timed("gsph.walls"):
                wip, wind = neighbor_lists(x, self.wall_x, self.r0)
                Fb, contacts = forces.wall_forces(
                    wip, wind, x, vmove, self.mass, self.wall_x, self.wall_n,
                    self.wall_v, self.r0, self.wall_A, self.opts["wall_switch"],
                    self.opts["wall_friction"])
                if self.opts["wall_distribute"]:
                    forces.distribute(sfp.indptr, sfp.indices, sfp.N, Fb, f)  # (94)
                else:
                    f += Fb
        mtype = self.opts["mass"]
        if mtype == "consistent":
            with timed("gsph.mass.assemble"):
                self.consistent.assemble(q.shape.indptr, q.shape.indices,
                                         q.shape.N, q.density * q.weights, n)
            with timed("gsph.mass.solve"):
                acc = self.consistent.solve(f, self.acc)
        elif mtype == "lumped":
            acc = f / lumped[:, None]
        else:
            acc = f / self.mass[:, None]
        self.acc = acc
        self.n_evaluations += 1
        self.fallback_fraction = float(sfp.fallback.mean()) if n else 0.0
        ev = Evaluation(sfp, vhat, vmove, acc, drho, f, lumped, pq, contacts)
        self.last = ev
        return ev

    def _motion(self, sfp: ShapeFunctions, x, v, rho):
        """Interpolated velocity (75), the velocity the particles move with
        (-gsph_move: (75), nodal, or XSPH (84)) and the density rate (70),
        from the particle shape functions ``sfp`` at positions ``x``."""
        with timed("gsph.rates"):
            vhat, drho = forces.particle_rates(sfp.indptr, sfp.indices, sfp.N,
                                               sfp.dNx, sfp.dNy, v, rho)
            move = self.opts["move"]
            if move == "interpolated":
                vmove = vhat
            elif move == "nodal":
                vmove = np.array(v)
            else:
                vmove = forces.xsph_velocity(sfp.indptr, sfp.indices, x, v, rho,
                                             self.mass, self.h, self.kernel_id,
                                             self.opts["xsph_eps"])
        return vhat, vmove, drho

    def drift_rates(self, x, v, rho) -> tuple[np.ndarray, np.ndarray]:
        """Motion velocity and density rate for velocity parameters ``v``
        with the shape functions of the last evaluation (which must have been
        at positions ``x``)."""
        _, vmove, drho = self._motion(self.last.shape_particles, x, v, rho)
        return vmove, drho

    def rhs(self, ts, t, Y, F) -> None:
        x, v, rho = self.unpack(Y)
        ev = self.evaluate(x, v, rho)
        with timed("gsph.integrate"):
            out = F.getArray()
            n = self.n_fluid
            out[:2 * n] = ev.move_velocity.ravel()
            out[2 * n:4 * n] = ev.acceleration.ravel()
            out[4 * n:] = ev.density_rate

    # -------------------------------------------------------------- time loop
    def stable_dt(self) -> float:
        if self.opts["dt"] > 0:
            return self.opts["dt"]
        ev = self.last
        _, _, rho = self.unpack(self.Y)
        vmax = float(np.sqrt((ev.move_velocity ** 2).sum(1)).max()) if self.n_fluid else 0.0
        amax = float(np.sqrt((ev.acceleration ** 2).sum(1)).max()) if self.n_fluid else 0.0
        rho_min = float(rho.min()) if self.n_fluid else self.rho0
        # the bulk viscosity zeta = alpha rho c0 h adds to the viscous limit
        mu_eff = self.mu + self.zeta_per_rho * rho_min
        return integrator.stable_dt(self.h, self.c0, vmax, amax, mu_eff, rho_min,
                                    self.opts["cfl"], self.opts["cfl_viscous"],
                                    self.opts["cfl_force"])

    def _prestep(self, ts) -> None:
        t = ts.getTime()
        dt = self.stable_dt()
        if dt < self.opts["dt_min"]:
            raise SimulationDiverged(
                f"time step {dt:.3e} s fell below -gsph_dt_min "
                f"{self.opts['dt_min']:.3e} s", self.step_count, t)
        # land exactly on output times and on the final time
        t_end = ts.getMaxTime()
        for target in (self.next_output, t_end):
            if t < target - 1e-12 * max(1.0, abs(target)) and t + dt > target:
                dt = target - t
        ts.setTimeStep(dt)
        if hasattr(self.quadrature, "pre_step"):
            self.quadrature.pre_step(self, t, dt)

    def _poststep(self, ts) -> None:
        self.step_count += 1
        t = ts.getTime()
        if hasattr(self.quadrature, "post_step"):
            self.quadrature.post_step(self, t, ts.getTimeStep())
        self.check_state(t)
        if self.case.on_step is not None:
            self.case.on_step(self)
        tol = 1e-9 * min(self.case.output_every, ts.getMaxTime())
        t_end = ts.getMaxTime()
        if t >= self.next_output - tol or t >= t_end - tol:
            self.write_output(t, ts.getTimeStep())
        self.progress(t, self.step_count, ts.getTimeStep())

    def _guarded(self, fn):
        """petsc4py turns a Python exception in a callback into a PETSc error;
        keep the original so the driver can report it cleanly."""
        def call(*args):
            try:
                return fn(*args)
            except Exception as exc:   # noqa: BLE001 - re-raised after solve
                if self._error is None:
                    self._error = exc
                raise
        return call

    def check_state(self, t: float) -> None:
        """Stop on a non-finite state or density outside [0.5, 2] rho0."""
        x, v, rho = self.unpack(self.Y)
        arr = self.Y.getArray(readonly=True)
        if not np.all(np.isfinite(arr)):
            bad = np.where(~(np.isfinite(x).all(1) & np.isfinite(v).all(1)
                             & np.isfinite(rho)))[0]
            raise SimulationDiverged(
                f"non-finite state at step {self.step_count}, t = {t:.6g} s; "
                f"worst particles (ids) {bad[:5].tolist()}", self.step_count, t)
        ratio = rho / self.rho0
        bad = np.where((ratio < 0.5) | (ratio > 2.0))[0]
        if bad.size:
            raise SimulationDiverged(
                f"density outside [0.5, 2] rho0 at step {self.step_count}, "
                f"t = {t:.6g} s; particles (ids) {bad[:5].tolist()} at "
                f"{x[bad[:3]].tolist()}", self.step_count, t)

    # ----------------------------------------------------------------- output
    def sync_swarm(self) -> dict[str, np.ndarray]:
        """Write the current state into the swarm fields; return all fields."""
        x, v, rho = self.unpack(self.Y)
        nf = self.n_fluid
        # interpolated velocity (75) of the *current* state (the one stored
        # in the last evaluation belongs to a stage, not to this state)
        sf = self.particle_shape_functions(x, rho)
        vhat, _ = forces.particle_rates(sf.indptr, sf.indices, sf.N, sf.dNx,
                                        sf.dNy, v, rho)
        p = fluid.tait_pressure(rho, self.rho0, self.kappa, self.gamma)
        fl = slice(0, nf)
        with self.particles.fields("position", "nodal_velocity", "velocity",
                                   "density", "volume", "pressure") as (
                X, V, VH, R, VOL, P):
            X[fl] = x
            V[fl] = v
            VH[fl] = vhat
            R[fl, 0] = rho
            VOL[fl, 0] = self.mass / rho
            P[fl, 0] = p
        return {name: self.particles.get(name) for name in output.OUTPUT_FIELDS}

    def write_output(self, t: float, dt: float) -> None:
        with timed("gsph.output"):
            fields = self.sync_swarm()
            self.current_fields = fields
            if self.output_dir is None:
                self._advance_output(t)
                return
            k = len(self.frames)
            name = f"particles_{k:04d}.h5"
            output.write_particles(os.path.join(self.output_dir, name), fields,
                                   {"time": t, "step": self.step_count, "dt": dt,
                                    "case": self.case.name, "dim": self.dim})
            self.frames.append((t, name, len(fields["id"])))
            output.write_xdmf(os.path.join(self.output_dir, "particles.xdmf"),
                              self.frames, self.dim)
            if self.case.on_output is not None:
                self.case.on_output(self)
            self._advance_output(t)

    def _advance_output(self, t):
        every = self.case.output_every
        while self.next_output <= t + 1e-9 * every:
            self.next_output += every

    # -------------------------------------------------------------------- run
    def setup_ts(self):
        x, v, rho = self.unpack(self.Y)
        self.evaluate(x, v, rho)          # rates at t = 0 for the first dt
        dt0 = self.stable_dt()
        self._error = None
        self.ts, self.pc = integrator.create_ts(
            PETSc.COMM_SELF, self._guarded(self.rhs), self.Y, self.case.end_time,
            dt0, self._guarded(self._prestep), self._guarded(self._poststep),
            scheme=self.opts["scheme"], sim=self)
        return self.ts

    def run(self) -> dict:
        """Run to the final time; returns the summary (also written)."""
        if self.ts is None:
            self.setup_ts()
        ts = self.ts
        t_end = ts.getMaxTime()
        self.progress = Progress(t_end, self.opts["monitor_every"],
                                 rank=self.comm.getRank())
        self.write_output(0.0, ts.getTimeStep())
        st = stage("gsph.timestepping")
        st.push()
        t0 = time.perf_counter()
        try:
            ts.solve(self.Y)
        except PETSc.Error:
            if self._error is not None:
                raise self._error from None
            raise
        finally:
            st.pop()
        self.wall_seconds = time.perf_counter() - t0
        t = ts.getTime()
        self.progress(t, self.step_count, ts.getTimeStep(), force=True)
        if not self.frames or abs(self.frames[-1][0] - t) > 1e-12 * max(1, t):
            self.write_output(t, ts.getTimeStep())
        return self.summary()

    def summary(self) -> dict:
        ts = self.ts
        steps = self.step_count
        n_all = self.n_fluid + self.n_wall
        its = self.consistent.iterations if self.consistent else []
        s = {
            "case": self.case.name, "dim": self.dim,
            "n_fluid": self.n_fluid, "n_wall": self.n_wall, "steps": steps,
            "final_time": ts.getTime() if ts else 0.0,
            "wall_seconds": getattr(self, "wall_seconds", 0.0),
            "particle_steps_per_second": (n_all * steps / self.wall_seconds
                                          if getattr(self, "wall_seconds", 0) else 0.0),
            "rhs_evaluations": self.n_evaluations,
            "mass": self.opts["mass"], "quadrature": self.opts["quadrature"],
            "shape": self.opts["shape"], "weight": self.opts["weight"],
            "kernel": self.opts["kernel"], "move": self.opts["move"],
            "ts_type": ts.getType() if ts else None, "scheme": self.opts["scheme"],
            "h": self.h, "dx": self.case.dx, "c0": self.c0, "mu": self.mu,
            "wall_strength": self.wall_A,
            "total_mass_initial": self.total_mass_initial,
            "total_mass_final": float(self.mass.sum()),
            # (57): the row-sum lumped masses add up to the total mass
            "total_lumped_mass_final": (float(self.last.lumped_mass.sum())
                                        if self.last is not None else 0.0),
            "mass_ksp_iterations_mean": float(np.mean(its)) if its else 0.0,
            "mls_fallback_fraction": self.fallback_fraction,
            "max_rss_mb": max_rss_mb(),
        }
        if self.case.summary is not None:
            s.update(self.case.summary(self))
        return s

    def destroy(self):
        if self.consistent is not None:
            self.consistent.destroy()
        if self.ts is not None:
            self.ts.destroy()
        self.Y.destroy()
        self.particles.destroy()
