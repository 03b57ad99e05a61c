"""The solver: one evaluation of the right-hand side and the run loop.

Data flow of one evaluation (one TS stage), method.md sections 1-8:
neighbour lists -> shape functions N, grad N at the particles and at the
quadrature points -> grad v, sigma at the quadrature points -> internal and
body forces (67)-(68), boundary forces (111)-(113) spread by (94), with
boundary nodes the mirror quadrature of the extended domain (the wall
traction of (44)) -> mass solve (KSP) or division by the lumped mass -> a;
continuity (70) -> drho/dt; interpolated velocity (75) -> dx/dt.  Periodic
directions by image points (:mod:`gsph.periodic`), several fluids by a
material table, moving walls by prescribed velocities, inflow and outflow
by a particle set that grows and shrinks between steps (``_resize``).
"""
from __future__ import annotations

import atexit
import json
import os
import signal
import time
import weakref
from dataclasses import dataclass

import numpy as np
from petsc4py import PETSc

from . import fluid, forces, integrator, output, restart
from .case import CaseSetup
from .kernels import BOX_SUPPORT, KERNELS, SUPPORT
from .mass import ConsistentMass, MassSolveError, reason_name, shape_matrix
from .monitor import Progress, max_rss_mb, stage, timed
from .neighbors import max_abs_difference, neighbor_lists, sort_rows
from .nodal import nodal_pass
from .parallel import Decomposition
from .particles import FIXED, FLUID, WALL, Particles
from .periodic import Periodic
from .quadrature import make_quadrature
from .shape import ShapeFunctions, shape_functions

__all__ = ["Simulation", "SimulationDiverged", "RunInterrupted", "Evaluation"]

_FAILED_CALLBACKS: list[BaseException] = []

# Simulations not destroyed by their owner: a TS still alive at PETSc's
# finalize (its callbacks hold the Simulation) crashed the interpreter at exit
# with SEGV and an MPI_ABORT, after a script or notebook that ran a case and
# never called destroy().  Python's atexit handlers run before petsc4py's
# finalize (a C-level exit function), so they are destroyed here first.
_LIVE: "weakref.WeakSet[Simulation]" = weakref.WeakSet()


@atexit.register
def _destroy_live() -> None:
    for sim in list(_LIVE):
        sim.destroy()


class SimulationDiverged(RuntimeError):
    """The run produced a non-finite or unphysical state (message says why:
    the cause and the worst particles)."""

    def __init__(self, message: str, step: int, time: float):
        super().__init__(message)
        self.step = step
        self.time = time


class RunInterrupted(RuntimeError):
    """SIGINT/SIGTERM arrived; a checkpoint was written at ``path``."""

    def __init__(self, signum: int, step: int, time: float, path: str | None):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum
        self.step = step
        self.time = time
        self.path = path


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
    """A gsph run of one case, on the ranks of ``comm`` (one or several;
    see gsph/parallel.py)."""

    _fields_current = False     # see current_fields

    def __init__(self, case: CaseSetup, opts: dict, output_dir: str | None = None,
                 comm=PETSc.COMM_WORLD, restart_from: restart.RestartData | None = None,
                 options_used: dict[str, str] | None = None):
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
        # several fluids: the material of each particle (fluid id -> table)
        nf0 = len(case.fluid_position)
        self.materials = case.materials or [{"name": "fluid", "rho0": case.rho0,
                                             "mu": case.mu}]
        fid_all = (np.zeros(nf0, dtype=int) if case.fluid_id is None
                   else np.asarray(case.fluid_id, dtype=int))
        self.multi = len(self.materials) > 1
        if self.multi and opts["quadrature"] != "nodal":
            raise ValueError(f"-gsph_quadrature {opts['quadrature']}: a case with several "
                             f"fluids needs nodal quadrature (the other variants "
                             f"interpolate densities (49) across the interfaces)")
        self.mass_solver = self._mass_solver(opts)
        if case.open and opts["quadrature"] != "nodal":
            raise ValueError(f"-gsph_quadrature {opts['quadrature']}: a case with inflow "
                             f"or outflow (case {case.name}) needs nodal quadrature (the "
                             f"other variants keep quadrature points of their own that "
                             f"do not follow entering and leaving particles)")
        self.gravity = case.gravity
        # bulk viscosity zeta = alpha rho c0 h in the stress (60)
        self.zeta_per_rho = opts["bulk_viscosity"] * self.c0 * self.h
        # background pressure of the stress (closed or periodic domains only)
        pb = opts["background_pressure"]
        self.p_back = (case.background_pressure if pb < 0 else pb)
        self.r0 = opts["wall_r0"] * self.h
        A = opts["wall_strength"]
        self.wall_A = A if A > 0 else 0.1 * self.c0 ** 2
        self.quadrature = make_quadrature(opts["quadrature"])
        # several ranks: slabs along x, ghosts within two supports
        # (gsph/parallel.py); one rank: no decomposition at all
        self.dd = None
        self.n_fluid_global = nf0
        self.local_ids = np.arange(nf0)        # global ids of this rank's fluid
        self._own: int | None = None          # owned rows while evaluating ghosts
        self._columns = None
        self._plan_valid = False
        self._migrate_pending = False
        self._wall_cache = None        # (x at build, indptr, indices, skin)
        if comm.getSize() > 1:
            self._check_parallel_support(case, opts)
            self.dd = Decomposition(comm, halo=2.0 * self.cutoff * (1.0 + 1e-9),
                                    imbalance=opts["mpi_imbalance"])
            xall = np.asarray(case.fluid_position if restart_from is None
                              else restart_from.fluid["position"], dtype=float).reshape(-1, 2)
            self.dd.balance(xall if comm.getRank() == 0 else xall[:0])
            self.local_ids = np.flatnonzero(self.dd.owner(xall) == comm.getRank())
        # the fluid's initial arrays: the case's, or (inflow/outflow: its
        # count changed during the run) the restart file's; ``_file_rows``
        # are this rank's rows of the restart file's fluid (by id)
        src = (case.fluid_position, case.fluid_density, case.fluid_mass)
        self._file_rows = self.local_ids
        if restart_from is not None and case.open:
            rf = restart_from.fluid
            self.local_ids = np.asarray(rf["id"], dtype=np.int64).ravel()
            self._file_rows = np.arange(len(self.local_ids))
            self.n_fluid_global = len(self.local_ids)
            fid_all = np.asarray(rf.get("fluid", np.zeros(len(self.local_ids))),
                                 dtype=int).ravel()
            src = (rf["position"], rf["density"], rf["mass"])
        self._set_fluid_ids(fid_all[self._file_rows])

        nf = len(self.local_ids)
        nw = len(case.wall_position)
        # the wall particles: every rank keeps them all for the forces, the
        # swarm (and so the output) has them on rank 0 only
        self.n_wall_swarm = nw if comm.getRank() == 0 else 0
        loc = self.local_ids
        rows = self._file_rows
        mode = opts["wall_nodes"]
        self.wall_nodes = case.wall_nodes if mode == "case" else mode
        if case.fixed_mirror is None and self.wall_nodes in ("noslip", "freeslip"):
            self.wall_nodes = "fixed" if len(case.fixed_position) else "none"
        nd = len(case.fixed_position) if self.wall_nodes != "none" else 0
        self.n_fluid, self.n_wall, self.n_fixed = nf, nw, nd
        # fixed boundary nodes: nodes of the approximation with prescribed
        # velocity parameters (no-slip walls), no equations of their own
        self.fixed_x = np.ascontiguousarray(case.fixed_position, dtype=float).reshape(-1, 2)[:nd]
        self.fixed_v = (np.zeros((nd, 2)) if case.fixed_velocity is None else
                        np.ascontiguousarray(case.fixed_velocity, dtype=float).reshape(-1, 2)[:nd])
        # mirror nodes (no-slip by antisymmetric extension): v_d = 2 v_w - v^(x_m)
        self.fixed_mirror = (None if case.fixed_mirror is None or not nd else
                             np.ascontiguousarray(case.fixed_mirror, dtype=float).reshape(-1, 2)[:nd])
        # the (up to two) wall normals of each mirror node, for free slip
        self.fixed_normals = (np.zeros((nd, 2, 2)) if case.fixed_normals is None else
                              np.asarray(case.fixed_normals, dtype=float).reshape(-1, 2, 2)[:nd])
        self._mirror_sf: ShapeFunctions | None = None
        self.fixed_rho = np.full(nd, self.rho0)
        self.fixed_vol = np.full(nd, case.dx * case.dx)
        self.particles = Particles(self.dim, comm=comm)
        nws = self.n_wall_swarm
        ws = slice(0, nws)
        fpos = np.asarray(src[0], dtype=float).reshape(-1, 2)[rows]
        fden = np.asarray(src[1], dtype=float).ravel()[rows]
        fmass = np.asarray(src[2], dtype=float).ravel()[rows]
        pos = np.concatenate([fpos, np.asarray(case.wall_position, float).reshape(-1, 2)[ws],
                              self.fixed_x])
        kind = np.concatenate([np.full(nf, FLUID), np.full(nws, WALL), np.full(nd, FIXED)])
        dens = np.concatenate([fden, np.full(nws, self.rho0), self.fixed_rho])
        mass = np.concatenate([fmass, np.zeros(nws), self.rho0 * self.fixed_vol])
        vol = np.concatenate([fmass / fden, np.zeros(nws), self.fixed_vol])
        normal = np.concatenate([np.zeros((nf, 2)),
                                 np.asarray(case.wall_normal, float).reshape(-1, 2)[ws],
                                 np.zeros((nd, 2))])
        fid = np.concatenate([self.fluid_id, np.full(nws + nd, -1)])
        vel = np.concatenate([np.zeros((nf + nws, 2)), self.fixed_v])
        # global ids: fluid 0..nf-1 (the case's order), walls, boundary nodes
        ids = np.concatenate([loc, nf0 + np.arange(nws), nf0 + nw + np.arange(nd)])
        self.particles.fill({"position": pos, "kind": kind, "density": dens,
                             "mass": mass, "volume": vol, "normal": normal, "fluid": fid,
                             "velocity": vel, "nodal_velocity": vel, "id": ids})
        self.mass = fmass.copy()
        # inflow/outflow (case.inlets, case.outlets): what entered and left,
        # and the ids of entering particles, above every id in use
        self.n_injected, self.n_removed = 0, 0
        self.mass_injected, self.mass_removed = 0.0, 0.0
        self.next_id = nf0 + nw + nd
        self._resize_pending = None
        N, ids0 = self.n_fluid_global, self.local_ids.astype(np.int64)
        # sums of the fluid ids and of their squares (check_particles)
        self._id_sums = (np.array([(ids0).sum(), (ids0 * ids0).sum()], dtype=np.int64)
                         if self.dd is None else
                         np.array([N * (N - 1) // 2, (N - 1) * N * (2 * N - 1) // 6],
                                  dtype=np.int64))
        # periodic directions (image points, gsph/periodic.py)
        self.periodic = (Periodic(case.periodic, self.cutoff)
                         if any(b is not None for b in case.periodic) else None)
        self.wall_x = np.ascontiguousarray(case.wall_position, dtype=float)
        if self.periodic is not None and nw:
            self.wall_x = self.periodic.wrap(self.wall_x)
        if self.periodic is not None and nd:
            self.fixed_x = self.periodic.wrap(self.fixed_x)
        self.wall_n = np.ascontiguousarray(case.wall_normal, dtype=float)
        # moving walls (a gate): prescribed velocity, positions x_w0 + v_w t;
        # the boundary force uses v_j - v_k^B (111)-(112)
        self.wall_v = (np.zeros_like(self.wall_x) if case.wall_velocity is None else
                       np.ascontiguousarray(case.wall_velocity, dtype=float).reshape(nw, 2))
        self.wall_x0 = self.wall_x.copy()
        self.moving_walls = bool(np.any(self.wall_v))

        if restart_from is not None:
            restart.check_against(restart_from, case, nf0)
            self.mass = np.asarray(restart_from.fluid["mass"], dtype=float)[rows].copy()
            self.particles.set("mass", self.mass, where=slice(0, nf))
        self.restarted = restart_from
        self.options_used = dict(options_used or {})
        self.domain = self._domain_box()
        g = np.asarray(case.gravity, dtype=float)
        xf0 = np.asarray(case.fluid_position, dtype=float)
        # reference of the potential energy: the initial fluid's lowest point
        self._x_ref = xf0[np.argmax(xf0 @ g)] if (nf0 and np.any(g)) else np.zeros(2)
        self.conserved_initial: dict | None = None

        self.consistent = (ConsistentMass(comm=comm if self.dd else PETSc.COMM_SELF,
                                          solver=self.mass_solver)
                           if opts["mass"] == "consistent" else None)
        self.acc = np.zeros((nf, 2))      # previous acceleration: KSP guess
        self.last: Evaluation | None = None
        self.n_evaluations = 0
        self.fallback_fraction = 0.0

        # state Vec Y = [x, v, rho]
        self.Y = self._state_vec(nf)
        y = self.Y.getArray()
        y[:2 * nf] = fpos.ravel()
        y[4 * nf:] = fden
        if restart_from is None:
            with timed("gsph.init"):
                y[2 * nf:4 * nf] = self.initial_velocity_parameters(
                    np.asarray(case.fluid_velocity, dtype=float).reshape(-1, 2)[loc]).ravel()
        else:    # the state of the file, exactly
            f = restart_from.fluid
            y[:2 * nf] = np.asarray(f["position"], dtype=float)[rows].ravel()
            y[2 * nf:4 * nf] = np.asarray(f["nodal_velocity"], dtype=float)[rows].ravel()
            y[4 * nf:] = np.asarray(f["density"], dtype=float).ravel()[rows]
        self.ts = None
        self.frames: list[tuple[float, str, int]] = []
        self.frame_index = 0          # number of the next particles_NNNN.h5
        self.step_count = 0
        self.next_output = 0.0
        self.total_mass_initial = self.allreduce(float(self.mass.sum()))
        self._signal: int | None = None
        self.failed = False
        _LIVE.add(self)      # destroyed at exit unless its owner does it
        self._last_checkpoint = time.perf_counter()
        if self.fixed_mirror is not None:      # the boundary nodes' initial values
            x0, _, rho0 = self.unpack(self.Y)
            self.update_mirror(self.wrap(np.array(x0)), np.array(rho0))
        # a quadrature with its own moving points builds them here and is
        # told of every step (see gsph/quadrature.py, "hooks")
        if hasattr(self.quadrature, "setup"):
            self.quadrature.setup(self)
        if restart_from is not None:
            self._restore_bookkeeping(restart_from)

    # ------------------------------------------------------------ conservation
    def conserved(self, x, vhat, rho) -> dict:
        """Momentum ``sum m_i v^_i`` and energy of the fluid particles:
        kinetic ``sum m_i |v^_i|^2 / 2``, potential ``-sum m_i g.(x_i - x_ref)``
        (x_ref: the initial fluid's lowest point along g) and the Tait internal
        energy ``sum m_i e(rho_i)`` (:func:`gsph.fluid.tait_internal_energy`)."""
        m = self.mass
        g = np.asarray(self.gravity, dtype=float)
        kin = 0.5 * float((m * (vhat ** 2).sum(1)).sum())
        pot = -float((m * ((x - self._x_ref) @ g)).sum())
        inner = float((m * fluid.tait_internal_energy(rho, self.rho0_p, self.kappa_p,
                                                      self.gamma)).sum())
        mom = (m[:, None] * vhat).sum(0)
        if self.dd is not None:
            mom0, mom1, kin, pot, inner = self.allreduce(
                np.array([mom[0], mom[1], kin, pot, inner]))
            mom = np.array([mom0, mom1])
        return {"momentum": mom.tolist(), "kinetic": kin,
                "potential": pot, "internal": inner, "energy": kin + pot + inner}

    # ------------------------------------------------------------- parallel
    def _check_parallel_support(self, case: CaseSetup, opts: dict) -> None:
        """What runs on several ranks (gsph/parallel.py); the rest is
        refused with the reason, before anything is built."""
        why = None
        if case.open:
            why = (f"case {case.name} has inflow or outflow; the swarm grows and "
                   f"shrinks on one rank only")
        elif opts["quadrature"] != "nodal":
            why = (f"-gsph_quadrature {opts['quadrature']} keeps quadrature points "
                   f"of its own that do not migrate yet; use -gsph_quadrature nodal")
        elif any(b is not None for b in case.periodic):
            why = f"case {case.name} is periodic; image points cross no ranks yet"
        elif len(case.fixed_position) and (opts["wall_nodes"] != "none" and not (
                opts["wall_nodes"] == "case" and case.wall_nodes == "none")):
            why = ("boundary nodes (-gsph_wall_nodes noslip|freeslip) are not "
                   "distributed yet; use -gsph_wall_nodes none (the paper's walls)")
        if why is not None:
            raise ValueError(f"mpiexec -n {self.comm.getSize()}: {why}, or run on one rank")

    def _set_fluid_ids(self, fid: np.ndarray) -> None:
        """This rank's fluid ids and their materials (rho0, kappa, mu)."""
        self.fluid_id = np.asarray(fid, dtype=int)
        if not hasattr(self, "_material_table"):
            rho0 = np.array([m["rho0"] for m in self.materials], dtype=float)
            self._material_table = (rho0, np.array([m["mu"] for m in self.materials], dtype=float),
                                    fluid.tait_kappa(rho0, self.c0, self.gamma))
        rho0, mu, kappa = self._material_table
        self.rho0_p = rho0[self.fluid_id]
        self.mu_p = mu[self.fluid_id]
        self.kappa_p = kappa[self.fluid_id]

    def _state_vec(self, n: int) -> PETSc.Vec:
        """The TS state Y = [x, v, rho] of ``n`` local particles (an MPI Vec
        on several ranks, each rank's block its own particles)."""
        if self.dd is None:
            return PETSc.Vec().createSeq(5 * n, comm=PETSc.COMM_SELF)
        self._row0 = self.dd.offset(n)
        self._rows = self._row0 + np.arange(n)
        return PETSc.Vec().createMPI((5 * n, PETSc.DECIDE), comm=self.comm)

    def allreduce(self, value, op: str = "sum"):
        """A sum/max/min over the ranks (the value itself on one rank)."""
        if self.dd is None:
            return value
        from mpi4py import MPI
        o = {"sum": MPI.SUM, "max": MPI.MAX, "min": MPI.MIN}[op]
        if isinstance(value, np.ndarray):
            out = np.empty_like(value)
            self.dd.mpi.Allreduce(np.ascontiguousarray(value), out, op=o)
            return out
        return self.dd.mpi.allreduce(value, op=o)

    def gather_fluid(self) -> dict[str, np.ndarray]:
        """Every fluid particle's position, velocity parameters, density,
        mass and fluid id, ordered by global id, on every rank (the local
        arrays themselves on one rank)."""
        x, v, rho = self.unpack(self.Y)
        d = {"x": x, "v": v, "rho": rho, "mass": self.mass, "fluid": self.fluid_id}
        return {k: self._by_id(np.asarray(a)) for k, a in d.items()}

    def _extend(self, x, v, rho):
        """This rank's particles followed by their ghosts (gsph/parallel.py):
        positions, velocity parameters, densities; the ghosts' masses,
        fluid ids and PETSc rows are kept for :meth:`_extended`."""
        with timed("gsph.ghosts"):
            gx, gv, gr, gm, gf, gg = self.dd.exchange(
                x, [x, v, rho, self.mass, self.fluid_id, self._rows])
        self._ghost = (gm, gf.astype(int), gg.astype(np.int64))
        xe = np.ascontiguousarray(np.concatenate([x, gx]))
        re = np.ascontiguousarray(np.concatenate([rho, gr]))
        self._ext_state = (xe, re)
        self._plan_valid = True
        return xe, np.ascontiguousarray(np.concatenate([v, gv])), re

    class _Extended:
        """Within: the per-particle arrays (count, masses, materials) are
        those of the particles and their ghosts; the first ``_own`` rows
        are this rank's."""

        def __init__(self, sim):
            self.sim = sim

        def __enter__(self):
            s = self.sim
            gm, gf, gg = s._ghost
            self.saved = (s.n_fluid, s.mass, s.fluid_id, s.rho0_p, s.kappa_p, s.mu_p)
            s._own = s.n_fluid
            s._columns = np.concatenate([s._rows, gg])
            s.n_fluid = s.n_fluid + len(gm)
            s.mass = np.concatenate([s.mass, gm])
            s._set_fluid_ids(np.concatenate([s.fluid_id, gf]))
            return s

        def __exit__(self, *exc):
            s = self.sim
            (s.n_fluid, s.mass, s.fluid_id, s.rho0_p, s.kappa_p, s.mu_p) = self.saved
            s._own = None
            return False

    # ------------------------------------------------------------------ state
    def unpack(self, Y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = Y.getArray(readonly=True) if isinstance(Y, PETSc.Vec) else Y
        n = self.n_fluid
        return (a[:2 * n].reshape(n, 2), a[2 * n:4 * n].reshape(n, 2), a[4 * n:])

    def _domain_box(self) -> np.ndarray:
        """The domain bounding box (xmin, xmax, ymin, ymax) of the check
        "particle outside the domain": the case's, or the box of the initial
        fluid and wall particles enlarged by its own size on every side (a
        splash above an open tank stays inside; a blow-up leaves it)."""
        if self.case.domain is not None:
            return np.asarray(self.case.domain, dtype=float)
        pts = np.concatenate([self.case.fluid_position, self.case.wall_position])
        lo, hi = pts.min(0), pts.max(0)
        ext = np.maximum(hi - lo, self.case.dx)
        return np.array([lo[0] - ext[0], hi[0] + ext[0], lo[1] - ext[1], hi[1] + ext[1]])

    # ------------------------------------------------------- checkpoint/restart
    def restart_data(self) -> tuple[dict[str, np.ndarray], dict]:
        """What a restart needs beyond the particle fields (module
        :mod:`gsph.restart`): integrator history, last evaluation, output
        bookkeeping, case and quadrature records, the run's options."""
        data: dict[str, np.ndarray] = {}
        g = self._by_id          # per-particle arrays in global id order
        pc = getattr(self, "pc", None)
        if getattr(pc, "rates", None) is not None:
            r, n = pc.rates.getArray(readonly=True), self.n_fluid
            data["rates"] = (r.copy() if self.dd is None else np.concatenate(
                [g(r[:2 * n].reshape(n, 2)).ravel(), g(r[2 * n:4 * n].reshape(n, 2)).ravel(),
                 g(r[4 * n:])]))
        if self.last is not None:
            data["acceleration"] = g(np.asarray(self.last.acceleration))
            data["move_velocity"] = g(np.asarray(self.last.move_velocity))
        data["ksp_guess"] = g(np.asarray(self.acc))
        data["frame_time"] = np.array([f[0] for f in self.frames], dtype=float)
        data["frame_name"] = np.array([f[1] for f in self.frames], dtype="S")
        data["frame_n"] = np.array([f[2] for f in self.frames], dtype=np.int64)
        if self.case.state is not None:
            for k, v in self.case.state().items():
                data[f"case/{k}"] = np.asarray(v)
        if hasattr(self.quadrature, "state"):
            for k, v in self.quadrature.state().items():
                data[f"quadrature/{k}"] = np.asarray(v)
        for i, inlet in enumerate(self.case.inlets):
            for k, v in inlet.state().items():
                data[f"inlet/{i}/{k}"] = np.asarray(v)
        attrs = {"next_output": self.next_output, "frame_index": self.frame_index,
                 "conserved_initial": json.dumps(self.conserved_initial),
                 "x_ref": np.asarray(self._x_ref),
                 "scheme": self.opts["scheme"],
                 "ts_type": self.ts.getType() if self.ts is not None else "",
                 "total_mass_initial": self.total_mass_initial,
                 "n_injected": self.n_injected, "n_removed": self.n_removed,
                 "mass_injected": self.mass_injected, "mass_removed": self.mass_removed,
                 "next_id": self.next_id,
                 "options": json.dumps(self.options_used, sort_keys=True)}
        return data, attrs

    def _by_id(self, a: np.ndarray) -> np.ndarray:
        """One row per local fluid particle -> every rank's rows by global
        id (the array itself on one rank)."""
        if self.dd is None:
            return a
        ids = np.concatenate(self.dd.mpi.allgather(self.local_ids))
        rows = np.concatenate(self.dd.mpi.allgather(np.asarray(a)))
        return rows[np.argsort(ids, kind="stable")]

    def _restore_bookkeeping(self, r: restart.RestartData) -> None:
        self.step_count = r.step
        self.next_output = float(r.attrs.get("next_output", r.time))
        # an output file stores the output time it was written at: the next
        # one comes after it (else a restart writes a frame one step in)
        self._advance_output(r.time)
        self.total_mass_initial = float(r.attrs.get("total_mass_initial",
                                                    self.mass.sum()))
        self.frame_index = int(r.attrs.get("frame_index", 0))
        self.conserved_initial = json.loads(r.attrs.get("conserved_initial", "null"))
        if "x_ref" in r.attrs:
            self._x_ref = np.asarray(r.attrs["x_ref"], dtype=float)
        same_dir = (self.output_dir is not None and os.path.abspath(self.output_dir)
                    == r.directory)
        if same_dir and "frame_time" in r.arrays:
            names = [n.decode() if isinstance(n, bytes) else str(n)
                     for n in r.arrays["frame_name"]]
            self.frames = [(float(t), nm, int(k)) for t, nm, k in
                           zip(r.arrays["frame_time"], names, r.arrays["frame_n"])]
        if "ksp_guess" in r.arrays:
            self.acc = np.array(r.arrays["ksp_guess"], dtype=float)[self._file_rows]
        self.n_injected = int(r.attrs.get("n_injected", 0))
        self.n_removed = int(r.attrs.get("n_removed", 0))
        self.mass_injected = float(r.attrs.get("mass_injected", 0.0))
        self.mass_removed = float(r.attrs.get("mass_removed", 0.0))
        self.next_id = int(r.attrs.get("next_id", self.next_id))
        for i, inlet in enumerate(self.case.inlets):
            inlet.load_state(r.prefixed(f"inlet/{i}"))
        if self.case.load_state is not None:
            self.case.load_state(r.prefixed("case"))
        if hasattr(self.quadrature, "load_state"):
            q = r.prefixed("quadrature")
            if q:
                self.quadrature.load_state(q)

    def write_checkpoint(self, name: str = "checkpoint.h5") -> str | None:
        """The current state to ``<output_dir>/checkpoint.h5`` (atomic; not a
        frame of the series, but restartable like one)."""
        if self.output_dir is None:
            return None
        path = os.path.join(self.output_dir, name)
        self.write_state(path)
        self._last_checkpoint = time.perf_counter()
        return path

    def write_state(self, path: str, **extra) -> None:
        """One HDF5 file of the current state (fields + restart group)."""
        fields = self.sync_swarm()
        ts = self.ts
        attrs = {"time": ts.getTime() if ts else 0.0, "step": self.step_count,
                 "dt": ts.getTimeStep() if ts else 0.0, "case": self.case.name,
                 "dim": self.dim, **extra}
        output.write_particles(path, fields, attrs,
                               groups={"restart": self.restart_data()},
                               comm=self.dd.mpi if self.dd is not None else None)
        return fields

    # ------------------------------------------------------ initial conditions
    def initial_velocity_parameters(self, vhat0: np.ndarray,
                                    zero_guess: bool = False) -> np.ndarray:
        """Solve (99) ``sum_j N_j(x_i) v_j = v^0_i`` with a KSP (prefix
        ``init_``, default GMRES + Jacobi, rtol 1e-12); the initial guess is
        v^0 itself unless ``zero_guess``."""
        x, _, rho = self.unpack(self.Y)
        vhat0 = np.asarray(vhat0, dtype=float)
        if not self.allreduce(int(np.any(vhat0)), "max"):
            return np.zeros_like(vhat0)
        if not self.opts["init_solve"]:
            return vhat0.copy()
        n = self.n_fluid
        comm, cols = PETSc.COMM_SELF, None
        # (99) needs the values N only: no gradients (16 B a pair less at the
        # run's peak memory, which this set-up solve can be)
        if self.dd is None:
            sf = self.particle_shape_functions(x, rho, gradients=False)
        else:       # rows of this rank's particles, columns global (ghosts)
            comm = self.comm
            xe, _, re = self._extend(x, np.zeros_like(x), rho)
            with self._Extended(self):
                sf = self.particle_shape_functions(xe, re, gradients=False)
                cols = self._columns
        if self.n_fixed:     # prescribed parameters of the fixed nodes to the RHS
            # (mirror nodes: the mirror of v^0 itself stands in for the mirror
            # of the unknown parameters)
            self.update_mirror(x, rho)
            self.nodal_velocity(vhat0)
            vf = forces.interpolate(sf.indptr, sf.indices, sf.N,
                                    self.with_fixed(np.zeros_like(vhat0), self.fixed_v))
            vhat0 = vhat0 - vf
            sf = sf.fluid_columns(n)
        A, _csr = shape_matrix(sf.indptr, sf.indices, sf.N, n, cols, self.n_fluid_global,
                               comm)
        del sf          # the Mat has its own sorted copy
        ksp = PETSc.KSP().create(comm=comm)
        ksp.setOptionsPrefix("init_")
        ksp.setType(PETSc.KSP.Type.GMRES)
        ksp.getPC().setType(PETSc.PC.Type.JACOBI)
        ksp.setTolerances(rtol=1e-12, atol=1e-300, max_it=10000)
        ksp.setInitialGuessNonzero(True)
        ksp.setOperators(A)
        ksp.setFromOptions()
        b, s = A.createVecs()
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
    def wrap(self, x) -> np.ndarray:
        """Positions in the periodic box (``x`` itself without periodicity)."""
        return x if self.periodic is None else self.periodic.wrap(x)

    def _nodes(self, x, rho, fixed: bool):
        """Positions and volumes of the nodes of the approximation: the
        fluid particles, then (``fixed``) the fixed boundary nodes as
        columns n.."""
        vol = self.mass / rho
        if fixed:
            x = np.concatenate([x, self.fixed_x])
            vol = np.concatenate([vol, self.fixed_vol])
        return x, vol

    def particle_shape_functions(self, x, rho, gradients: bool = True) -> ShapeFunctions:
        return self.shape_at(x, x, rho, gradients=gradients)

    def shape_at(self, xq, x, rho, boundary_nodes: bool = True,
                 gradients: bool = True) -> ShapeFunctions:
        """Shape functions of the fluid particles (positions ``x``, densities
        ``rho``) at the points ``xq`` (1)/(14)/(15); with periodic directions
        against the particles and their images, columns mapped back; the
        boundary nodes follow as columns n.. unless ``boundary_nodes`` is
        false (the fluid alone); ``gradients=False``: the values alone."""
        fixed = boundary_nodes and self.n_fixed > 0
        x, vol = self._nodes(x, rho, fixed)
        src = None
        if self.periodic is not None:
            xq = self.periodic.wrap(xq)
            x, src = self.periodic.extend(self.periodic.wrap(x))
            vol = vol[src]
        with timed("gsph.neighbors"):
            ip, ind = neighbor_lists(xq, x, self.cutoff, self.box)
        with timed("gsph.shape"):
            sf = shape_functions(xq, x, vol, ip, ind, self.h, self.kernel_id,
                                 self.opts["shape"], self.opts["weight"],
                                 self.opts["mls_cond_max"], gradients)
        if src is not None:
            sf.indices = Periodic.remap(sf.indices, src)
        if fixed:
            sf.fixed = (self.fixed_rho, self.fixed_v)
        return sf

    def update_mirror(self, x, rho) -> None:
        """Fluid-only shape functions at the mirror points of the fixed
        nodes, for :meth:`nodal_velocity` (once per evaluation)."""
        if self.fixed_mirror is None:
            return
        sf = self.shape_at(self.fixed_mirror, x, rho, boundary_nodes=False)
        self._mirror_sf = sf
        # densities of the mirror nodes (interpolation at quadrature points,
        # MLS weights): the mirror point's pressure plus rho0 g.(x_d - x_m)
        p = fluid.tait_pressure(rho, self.rho0_p, self.kappa_p, self.gamma)
        pm = forces.interpolate(sf.indptr, sf.indices, sf.N,
                                np.ascontiguousarray(p, dtype=float)[:, None])[:, 0]
        g = np.asarray(self.gravity, dtype=float)
        seen = np.diff(sf.indptr) > 0
        pd = np.where(seen, pm + self.rho0 * ((self.fixed_x - self.fixed_mirror) @ g), 0.0)
        self.fixed_rho = fluid.tait_density(pd, self.rho0, self.kappa, self.gamma)

    def nodal_velocity(self, v) -> np.ndarray:
        """Velocity parameters of the fluid particles followed by those of the
        fixed nodes: prescribed, or for mirror nodes the antisymmetric
        extension ``v_d = 2 v_w - sum_j N_j(x_m) v_j`` across the wall
        (Morris et al. 1997 in Galerkin form)."""
        if not self.n_fixed:
            return v
        if self.fixed_mirror is not None and self._mirror_sf is not None:
            sf = self._mirror_sf
            vm = forces.interpolate(sf.indptr, sf.indices, sf.N,
                                    np.ascontiguousarray(v, dtype=float))
            if self.wall_nodes == "freeslip":
                # reflect the normal components: v_d = v_m - 2 (v_m.n) n
                for k in range(2):
                    nrm = self.fixed_normals[:, k, :]
                    vm = vm - 2.0 * (vm * nrm).sum(1)[:, None] * nrm
                self.fixed_v = vm
            else:               # 2 v_w - v^(x_m), walls with boundary nodes at rest
                self.fixed_v = -vm
        return self.with_fixed(v, self.fixed_v)

    def mirror_points(self, x, rho):
        """Reflections of the fluid particles within the kernel support of a
        mirror line of the case (twice for the corners): positions, weights
        (the particles' volumes) and densities (the particle's pressure plus
        ``rho0 g.(x_g - x_i)``, through the inverse of (64))."""
        planes = self.case.mirror_planes
        if not planes:
            return np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0, dtype=int)
        reach = self.cutoff
        near, dist = [], []
        for p0, nrm, ext in planes:
            p0, nrm = np.asarray(p0, float), np.asarray(nrm, float)
            d = (x - p0) @ nrm
            m = (d < reach) & (d > -reach)
            if ext is not None:
                t = (x - p0) @ np.array([-nrm[1], nrm[0]])
                m &= (t > ext[0] - reach) & (t < ext[1] + reach)
            near.append(m)
            dist.append(d)
        pts, src = [], []
        for k, (p0, nrm, _) in enumerate(planes):
            idx = np.where(near[k])[0]
            pts.append(x[idx] - 2.0 * dist[k][idx, None] * np.asarray(nrm, float))
            src.append(idx)
        for a, b in self.case.mirror_corners:
            idx = np.where(near[a] & near[b])[0]
            na, nb = (np.asarray(planes[a][1], float), np.asarray(planes[b][1], float))
            pts.append(x[idx] - 2.0 * dist[a][idx, None] * na - 2.0 * dist[b][idx, None] * nb)
            src.append(idx)
        xg = np.concatenate(pts)
        src = np.concatenate(src)
        g = np.asarray(self.gravity, dtype=float)
        r0, kap = self.rho0_p[src], self.kappa_p[src]
        p = fluid.tait_pressure(rho[src], r0, kap, self.gamma)
        pg = p + r0 * ((xg - x[src]) @ g)
        rg = fluid.tait_density(pg, r0, kap, self.gamma)
        return np.ascontiguousarray(xg), self.mass[src] / rho[src], rg, src


    def with_fixed(self, a, fixed) -> np.ndarray:
        """A fluid-particle array followed by the fixed nodes' values."""
        if not self.n_fixed:
            return a
        return np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float), fixed]))

    def walls_at(self, t: float) -> None:
        """Moving walls to their positions at time ``t``."""
        if self.moving_walls:
            self.wall_x = np.ascontiguousarray(self.wall_x0 + t * self.wall_v)

    def evaluate(self, x, v, rho, t: float | None = None) -> Evaluation:
        """One evaluation of the discrete equations at state (x, v, rho) and
        time ``t`` (for moving walls; default: the TS time).  On several
        ranks: of this rank's particles, with their ghosts."""
        if self.dd is None:
            return self._evaluate(x, v, rho, t)
        xe, ve, re = self._extend(x, v, rho)
        with self._Extended(self):
            return self._evaluate(xe, ve, re, t)

    def _evaluate(self, x, v, rho, t: float | None = None) -> Evaluation:
        n = self.n_fluid
        nr = n if self._own is None else self._own     # rows owned
        if self.last is not None:
            # the previous shape functions served the leapfrog's drift; let
            # them go before the new ones are built (the largest per-particle
            # arrays: two sets would be alive at the peak), and the rates the
            # TS has copied already, as the forces (kept: the acceleration,
            # the KSP guess and the leapfrog's kick; the motion velocity for
            # the restart data; v^ and the row sums for the summary)
            last = self.last
            last.shape_particles = last.force = last.pressure_q = last.density_rate = None
        if self.moving_walls:
            self.walls_at(t if t is not None else (self.ts.getTime() if self.ts else 0.0))
        # the state these shape functions belong to, for sync_swarm to reuse
        # them (one rank, leapfrog: its steps end at the state of their last
        # evaluation but for v)
        self._shape_state = ((np.array(x), np.array(rho))
                             if self.dd is None and self._drift_reuses_shape() else None)
        x = self.wrap(x)
        self.update_mirror(x, rho)
        nodes = n + self.n_fixed
        vn = self.nodal_velocity(v)       # with the boundary nodes' parameters
        if self._fused():
            # nodal quadrature in one pass: shape functions, stresses, forces,
            # row-sum mass and rates point by point (gsph.nodal)
            sfp, f, lumped, pq, vhat, drho = self._nodal_pass(x, rho, vn)
            q = self.quadrature.points(self, x, rho, sfp)
            _, vmove, _ = self._motion(sfp, x, v, rho, vn, rates=(vhat, drho))
        else:
            sfp = self.particle_shape_functions(x, rho)
            q = self.quadrature.points(self, x, rho, sfp)
            with timed("gsph.forces"):
                r0q, kq, muq = self._materials(q.shape.n_points)
                f, lumped, pq = forces.galerkin_forces_materials(
                    q.shape.indptr, q.shape.indices, q.shape.N, q.shape.dNx, q.shape.dNy,
                    q.weights, q.density, vn, r0q, kq, self.gamma, muq, self.gravity[0],
                    self.gravity[1], nodes, self.zeta_per_rho, self.p_back)
            vhat, vmove, drho = self._motion(sfp, x, v, rho, vn)
        contacts = 0
        if self.n_wall:
            with timed("gsph.walls"):
                wx, wn, wv = self.wall_x, self.wall_n, self.wall_v
                if self.periodic is not None:
                    wx, wsrc = self.periodic.extend(wx, self.r0)
                    wn, wv = wn[wsrc], wv[wsrc]
                wip, wind = self._wall_pairs(x, wx)
                Fb, contacts = forces.wall_forces(
                    wip, wind, x, vmove, self.mass, wx, wn, wv, self.r0, self.wall_A, self.opts["wall_switch"],
                    self.opts["wall_friction"])
                if self.opts["wall_distribute"]:
                    forces.distribute(sfp.indptr, sfp.indices, sfp.N, Fb, f)  # (94)
                else:
                    f[:n] += Fb
        if self.n_fixed:
            # quadrature of the extended domain: the reflections of the fluid
            # particles near a wall (their volume, their pressure plus the
            # hydrostatic difference, the stress of the extended field, body
            # force), so the fluid nodes' functions are integrated over their
            # whole support: the wall traction of (44) in volume form
            with timed("gsph.forces"):
                xg, wg, rg, src = self.mirror_points(x, rho)
                if len(xg):
                    sfg = self.shape_at(xg, x, rho)
                    mug = (self.mu_p[src] if self.wall_nodes != "freeslip"
                           else np.zeros(len(src)))
                    fg, _, _ = forces.galerkin_forces_materials(
                        sfg.indptr, sfg.indices, sfg.N, sfg.dNx, sfg.dNy, wg, rg,
                        vn, self.rho0_p[src], self.kappa_p[src],
                        self.gamma, np.asarray(mug, dtype=float), self.gravity[0],
                        self.gravity[1], nodes, self.zeta_per_rho, self.p_back)
                    f += fg
        # the fixed nodes' rows are not unknowns (their acceleration is 0);
        # their share of the row sums (56) completes (57)
        self.lumped_boundary = float(lumped[n:].sum())
        f, lumped = f[:nr], lumped[:nr]
        mtype = self.opts["mass"]
        if mtype == "consistent":
            with timed("gsph.mass.assemble"):
                qs = q.shape.fluid_columns(n)      # M_ff; M_fd a_d = 0
                self.consistent.assemble(qs.indptr, qs.indices, qs.N,
                                         q.density * q.weights, n, rows=nr,
                                         columns=self._columns,
                                         n_global=self.n_fluid_global)
            with timed("gsph.mass.solve"):
                acc = self.consistent.solve(f, self.acc)
        elif mtype == "lumped":
            acc = f / lumped[:, None]
        else:
            acc = f / self.mass[:nr, None]
        if nr < n:          # the ghosts' rates were only means to the owned rows
            vhat, vmove, drho = vhat[:nr], vmove[:nr], drho[:nr]
        self.acc = acc
        self.n_evaluations += 1
        self.fallback_fraction = float(sfp.fallback[:nr].mean()) if nr else 0.0
        ev = Evaluation(sfp, vhat, vmove, acc, drho, f, lumped, pq, contacts)
        self.last = ev
        return ev

    def _wall_pairs(self, x, wx):
        """Candidate pairs (fluid particle, wall particle) of (111)-(113);
        the kernel keeps those within r0.  With walls at rest and a fixed
        particle set, a list built with a skin of r0/2 is reused until some
        particle has moved more than the skin since it was built (a wall
        search every few dozen steps instead of every evaluation; on several
        ranks for the rank's own particles, the ghosts searched afresh).  The
        rows are sorted, so the sums do not depend on when the list was built
        (restarts stay bit-identical)."""
        if self.moving_walls or self.periodic is not None:
            return neighbor_lists(x, wx, self.r0)
        if self.dd is not None and self._own is not None and self._own < len(x):
            # several ranks: this rank's particles from the list, the ghosts
            # (another set every evaluation) searched afresh
            no = self._own
            ip, ind = self._wall_pairs_cached(np.ascontiguousarray(x[:no]), wx)
            gp, gi = neighbor_lists(x[no:], wx, self.r0)
            sort_rows(gp, gi)          # the order of the owner's rows
            return (np.concatenate([ip, (gp[1:] + ip[-1]).astype(ip.dtype)]),
                    np.concatenate([ind, gi]).astype(np.int32))
        return self._wall_pairs_cached(x, wx)

    def _wall_pairs_cached(self, x, wx):
        c = self._wall_cache
        if (c is not None and c[0].shape == x.shape
                and float(max_abs_difference(x, c[0])) * np.sqrt(2.0) < c[3]):
            return c[1], c[2]
        skin = 0.5 * self.r0
        ip, ind = neighbor_lists(x, wx, self.r0 + skin)
        sort_rows(ip, ind)
        self._wall_cache = (np.array(x), ip, ind, skin)
        return ip, ind

    def _fused(self) -> bool:
        """Whether this evaluation takes the one-pass nodal kernel
        (-gsph_fused, nodal quadrature; not with periodic images, whose
        columns are mapped back after the shape functions)."""
        return (self.opts["fused"] and self.quadrature.name == "nodal"
                and self.periodic is None)

    def _materials(self, nq: int):
        """Reference density, Tait constant and viscosity at ``nq``
        quadrature points: with nodal quadrature (which several fluids
        need) the points are the particles, with their own (their table
        lookups, no copies); else the one fluid's."""
        if self.quadrature.name == "nodal":
            return self.rho0_p, self.kappa_p, self.mu_p
        return (np.full(nq, self.rho0, dtype=float), np.full(nq, self.kappa, dtype=float),
                np.full(nq, self.mu, dtype=float))

    def _nodal_pass(self, x, rho, vn):
        """:func:`gsph.nodal.nodal_pass` at the particles ``x`` against the
        particles and the fixed boundary nodes (the columns of
        :meth:`shape_at`).  The gradients are kept only for the leapfrog,
        whose drift takes them again."""
        xs, vol = self._nodes(x, rho, self.n_fixed > 0)
        with timed("gsph.neighbors"):
            ip, ind = neighbor_lists(x, xs, self.cutoff, self.box)
        r0q, kq, muq = self._materials(len(x))
        with timed("gsph.nodal"):
            sf, f, lumped, pq, vhat, drho = nodal_pass(
                xs, vol, ip, ind, self.h, self.kernel_id, self.opts["shape"],
                self.opts["weight"], self.opts["mls_cond_max"], vn, rho, r0q, kq,
                self.gamma, muq, self.gravity, self.zeta_per_rho, self.p_back,
                gradients=self.opts["scheme"] == "leapfrog")
        if self.n_fixed:
            sf.fixed = (self.fixed_rho, self.fixed_v)
        return sf, f, lumped, pq, vhat, drho

    def _motion(self, sfp: ShapeFunctions, x, v, rho, vn=None, rates=None):
        """Interpolated velocity (75), the velocity the particles move with
        (-gsph_move: (75), nodal, or XSPH (84)) and the density rate (70),
        from the particle shape functions ``sfp`` at positions ``x``; ``vn``:
        ``v`` with the boundary nodes' parameters, if already at hand;
        ``rates``: (75) and (70) if already computed (the fused pass)."""
        if vn is None:
            vn = self.nodal_velocity(v)
        with timed("gsph.rates"):
            if rates is not None:
                vhat, drho = rates
            else:
                vhat, drho = forces.particle_rates(sfp.indptr, sfp.indices, sfp.N,
                                                   sfp.dNx, sfp.dNy, vn, rho)
            move = self.opts["move"]
            if move == "interpolated":
                vmove = vhat
            elif move == "nodal":
                vmove = np.array(v)
            else:
                ip, ind = sfp.indptr, sfp.indices
                xs = self.with_fixed(x, self.fixed_x)
                vs = vn
                rs = self.with_fixed(rho, self.fixed_rho)
                ms = self.with_fixed(self.mass, self.fixed_rho * self.fixed_vol)
                if self.periodic is not None:      # pairs need the image positions
                    xs, src = self.periodic.extend(self.periodic.wrap(xs))
                    vs, rs, ms = (np.ascontiguousarray(a[src]) for a in (vs, rs, ms))
                    ip, ind = neighbor_lists(xs[:len(x)], xs, self.cutoff, self.box)
                vmove = forces.xsph_velocity(ip, ind, xs, vs, rs, ms, self.h,
                                             self.kernel_id, self.opts["xsph_eps"])
        return vhat, vmove, drho

    def drift_rates(self, x, v, rho) -> tuple[np.ndarray, np.ndarray]:
        """Motion velocity and density rate for velocity parameters ``v``
        with the shape functions of the last evaluation (which must have been
        at positions ``x``; on several ranks the ghosts' new ``v`` come along
        the last exchange, or after a migration everything afresh)."""
        if self.dd is None:
            sf = self.last.shape_particles
            if sf is None or sf.dNx is None:    # values alone (the fused pass)
                sf = self.last.shape_particles = self.particle_shape_functions(
                    self.wrap(x), rho)
            _, vmove, drho = self._motion(sf, x, v, rho)
            return vmove, drho
        n = self.n_fluid
        if self._plan_valid:
            (gv,) = self.dd.refresh([v])
            xe, re = self._ext_state
            ve = np.ascontiguousarray(np.concatenate([v, gv]))
            sf = self.last.shape_particles
            if sf is not None and sf.dNx is None:   # values alone (the fused pass)
                sf = None
        else:
            xe, ve, re = self._extend(x, v, rho)
            sf = None
        with self._Extended(self):
            if sf is None:
                sf = self.particle_shape_functions(xe, re)
                self.last.shape_particles = sf
            _, vmove, drho = self._motion(sf, xe, ve, re)
        return vmove[:n], drho[:n]

    def rhs(self, ts, t, Y, F) -> None:
        x, v, rho = self.unpack(Y)
        ev = self.evaluate(x, v, rho, t)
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
        vmax = float(integrator.max_norm(ev.move_velocity)) if self.n_fluid else 0.0
        amax = float(integrator.max_norm(ev.acceleration)) if self.n_fluid else 0.0
        rho_min = float(rho.min()) if self.n_fluid else self.rho0
        if self.dd is not None:     # the global limits
            vmax, amax = self.allreduce(np.array([vmax, amax]), "max")
            rho_min = self.allreduce(rho_min, "min")
        # the bulk viscosity zeta = alpha rho c0 h adds to the viscous limit
        mu_eff = float(self.mu_p.max(initial=self.mu)) + self.zeta_per_rho * rho_min
        return integrator.stable_dt(self.h, self.c0, vmax, amax, mu_eff, rho_min,
                                    self.opts["cfl"], self.opts["cfl_viscous"],
                                    self.opts["cfl_force"])

    def _prestep(self, ts) -> None:
        t = ts.getTime()
        dt = self.stable_dt()
        if dt < self.opts["dt_min"]:
            x, _, _ = self.unpack(self.Y)
            a = np.sqrt((self.last.acceleration ** 2).sum(1))
            raise SimulationDiverged(
                f"time step {dt:.3e} s fell below -gsph_dt_min "
                f"{self.opts['dt_min']:.3e} s; largest accelerations at "
                + _worst(a, x, "|a|", ids=self.local_ids), self.step_count, t)
        # land exactly on output times and on the final time
        t_end = ts.getMaxTime()
        for target in (self.next_output, t_end):
            if t < target - 1e-12 * max(1.0, abs(target)) and t + dt > target:
                dt = target - t
        if t + dt > t_end - 1e-12 * max(1.0, abs(t_end)):
            dt = t_end - t      # an output time a round-off short of the end
        ts.setTimeStep(dt)
        if hasattr(self.quadrature, "pre_step"):
            self.quadrature.pre_step(self, t, dt)

    def _poststep(self, ts) -> None:
        self.step_count += 1
        t = ts.getTime()
        if hasattr(self.quadrature, "post_step"):
            self.quadrature.post_step(self, t, ts.getTimeStep())
        if self.periodic is not None:        # keep positions in the box (after
            # the quadrature has taken the step's displacements)
            n = self.n_fluid
            y = self.Y.getArray()
            y[:2 * n] = self.periodic.wrap(y[:2 * n].reshape(n, 2)).ravel()
        self._constrain_inlets()
        self.check_state(t)
        if self.opts["debug"]:
            self.check_particles()
        if self.case.on_step is not None:
            self.case.on_step(self)
        tol = 1e-9 * min(self.case.output_every, ts.getMaxTime())
        t_end = ts.getMaxTime()
        if t >= self.next_output - tol or t >= t_end - tol:
            self.write_output(t, ts.getTimeStep())
        self.progress(t, self.step_count, ts.getTimeStep())
        if self._signal is not None:
            path = self.write_checkpoint()
            raise RunInterrupted(self._signal, self.step_count, t, path)
        every = self.opts["checkpoint_every"]
        if every > 0 and time.perf_counter() - self._last_checkpoint >= 60.0 * every:
            self.write_checkpoint()
        if self.case.open and t < t_end - tol and self.step_count < ts.getMaxSteps():
            # particles enter or leave: the TS stops here and run() goes on
            # with the new particle set (after the output of this state)
            self._resize_pending = self._inflow_changes(t)
            if self._resize_pending is not None:
                ts.setConvergedReason(PETSc.TS.ConvergedReason.CONVERGED_USER)
        if self.dd is not None and t < t_end - tol and self.step_count < ts.getMaxSteps():
            # particles that left their slab (or a slab too full) move: the
            # TS stops here and run() goes on with the new layout
            x, _, _ = self.unpack(self.Y)
            leave = int(np.any(self.dd.owner(x) != self.dd.rank))
            rebalance = self.dd.needs_rebalance(self.n_fluid)
            if self.allreduce(leave, "max") or rebalance:
                self._migrate_pending = True
                self._rebalance = rebalance
                ts.setConvergedReason(PETSc.TS.ConvergedReason.CONVERGED_USER)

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
        """Stop on a non-finite state, a particle outside the domain box or
        a density outside [0.5, 2] rho0, naming the worst particles (on
        several ranks: every rank stops, with the first rank's finding)."""
        msg = self._state_problem()
        if self.dd is not None:
            found = [m for m in self.dd.mpi.allgather(msg) if m]
            msg = found[0] if found else None
        if msg:
            raise SimulationDiverged(msg, self.step_count, t)

    def check_particles(self) -> None:
        """No fluid particle lost or duplicated (by migration, inflow or
        outflow): the global count, the sums of the ids and of their
        squares, and the total physical mass equal those at the start plus
        what entered minus what left (to 1e-12)."""
        N = self.n_fluid_global
        ids = self.local_ids.astype(np.int64)
        got = self.allreduce(np.array([self.n_fluid, ids.sum(), (ids * ids).sum()],
                                      dtype=np.int64))
        want = np.array([N, *self._id_sums])
        mass = self.allreduce(float(self.mass.sum()))
        m0 = self.expected_mass
        if not (np.array_equal(got, want) and abs(mass - m0) <= 1e-12 * abs(m0)):
            raise SimulationDiverged(
                f"particles lost or duplicated: {got[0]} fluid particles "
                f"(expected {N}), id sums {got[1]}/{got[2]} (expected "
                f"{want[1]}/{want[2]}), mass {mass:.12g} kg (expected "
                f"{m0:.12g} kg)", self.step_count,
                self.ts.getTime() if self.ts is not None else 0.0)

    @property
    def expected_mass(self) -> float:
        """The total physical mass of the fluid: initial + entered - left."""
        return self.total_mass_initial + self.mass_injected - self.mass_removed

    # ------------------------------------------------------ inflow, outflow
    def _constrain_inlets(self) -> None:
        """The inlets' buffer particles (gsph.walls.Inlet): velocity
        parameters v = U, no acceleration (also in the integrator's
        history: the predictor-corrector's rates, the last evaluation's
        acceleration and the mass-KSP guess)."""
        if not self.case.inlets:
            return
        n = self.n_fluid
        y = self.Y.getArray()
        x, v = y[:2 * n].reshape(n, 2), y[2 * n:4 * n].reshape(n, 2)
        rates = getattr(getattr(self, "pc", None), "rates", None)
        r = rates.getArray()[2 * n:4 * n].reshape(n, 2) if rates is not None else None
        for inlet in self.case.inlets:
            m = inlet.in_buffer(x)
            if not m.any():
                continue
            v[m] = inlet.velocity
            if r is not None:
                r[m] = 0.0
            if self.last is not None:
                self.last.acceleration[m] = 0.0
            self.acc[m] = 0.0

    def _inflow_changes(self, t: float):
        """The particles due at the inlets by time ``t`` (a dict of their
        fields, or None) and the mask of those past an outlet (or None);
        None if nothing enters or leaves."""
        add = [a for a in (inlet.due(t) for inlet in self.case.inlets) if a is not None]
        x, _, _ = self.unpack(self.Y)
        remove = np.zeros(self.n_fluid, dtype=bool)
        for outlet in self.case.outlets:
            remove |= outlet.leaving(x)
        if not add and not remove.any():
            return None
        new = ({k: np.concatenate([a[k] for a in add]) for k in add[0]} if add else None)
        return new, (remove if remove.any() else None)

    def _resize(self, add: dict | None, remove: np.ndarray | None) -> None:
        """Fluid particles enter (``add``: position, velocity (parameters),
        density, mass, fluid) and leave (``remove``: mask of the fluid
        rows); serial.  The survivors keep their rows, in order, bit for
        bit (state, predictor-corrector history, last acceleration and
        motion velocity, KSP guess); the new ones follow with ids from a
        counter above every id in use, v = U, rho, the history of a
        particle moving at U (rates [U, 0, 0], no acceleration).  The state
        Vec, the swarm (fluid rows first, then the walls and boundary
        nodes), the particle shape functions of the last evaluation (the
        leapfrog's drift uses them) and the TS are rebuilt."""
        self._resize_pending = None
        n = self.n_fluid
        ts = self.ts
        t, dt, steps = ts.getTime(), ts.getTimeStep(), self.step_count
        keep = np.ones(n, dtype=bool) if remove is None else ~np.asarray(remove, dtype=bool)
        na = 0 if add is None else len(add["position"])
        z1, z2 = np.zeros(na), np.zeros((na, 2))
        vin = z2 if add is None else np.asarray(add["velocity"], dtype=float).reshape(na, 2)

        def cat(old, new):
            return np.ascontiguousarray(np.concatenate([np.asarray(old)[keep], new]))

        x, v, rho = self.unpack(self.Y)
        x2 = cat(x, z2 if add is None else np.asarray(add["position"], dtype=float))
        v2 = cat(v, vin)
        r2 = cat(rho, z1 if add is None else np.asarray(add["density"], dtype=float))
        m_in = z1 if add is None else np.asarray(add["mass"], dtype=float)
        f_in = (np.zeros(na, dtype=int) if add is None
                else np.asarray(add["fluid"], dtype=int))
        ids_in = self.next_id + np.arange(na, dtype=np.int64)
        rates = getattr(self.pc, "rates", None)
        packed = None
        if rates is not None:
            ra = rates.getArray(readonly=True)
            packed = np.concatenate([cat(ra[:2 * n].reshape(n, 2), vin).ravel(),
                                     cat(ra[2 * n:4 * n].reshape(n, 2), z2).ravel(),
                                     cat(ra[4 * n:], z1)])
        # bookkeeping
        if remove is not None:
            gone = ~keep
            self.n_removed += int(gone.sum())
            self.mass_removed += float(self.mass[gone].sum())
            ids_out = self.local_ids[gone].astype(np.int64)
            self._id_sums -= np.array([ids_out.sum(), (ids_out * ids_out).sum()])
        self.n_injected += na
        self.mass_injected += float(m_in.sum())
        self._id_sums += np.array([ids_in.sum(), (ids_in * ids_in).sum()])
        self.next_id += na
        n2 = int(keep.sum()) + na
        self.n_fluid = self.n_fluid_global = n2
        self.local_ids = cat(self.local_ids.astype(np.int64), ids_in)
        self.mass = cat(self.mass, m_in)
        self._set_fluid_ids(cat(self.fluid_id, f_in))
        self.acc = cat(self.acc, z2)
        ev = self.last
        # the swarm: the fluid rows anew, the walls and boundary nodes as they are
        fields = {k: self.particles.get(k) for k in self.particles.names()}
        rest = slice(n, None)
        fl = {"position": x2, "nodal_velocity": v2,
              "velocity": cat(fields["velocity"][:n], vin), "density": r2,
              "mass": self.mass, "volume": self.mass / r2,
              "pressure": cat(fields["pressure"][:n], z1), "normal": np.zeros((n2, 2)),
              "fluid": self.fluid_id, "kind": np.full(n2, FLUID), "id": self.local_ids}
        if "history" in fields:         # several ranks only
            fl["history"] = np.zeros((n2, fields["history"].shape[1]))
        self._fields_current = False
        self.particles.fill({k: np.concatenate([np.asarray(fl[k]).astype(fields[k].dtype),
                                                fields[k][rest]]) for k in fields})
        # the last evaluation, for the new particle set
        xw = self.wrap(x2)
        self.update_mirror(xw, r2)
        self.last = Evaluation(self.particle_shape_functions(xw, r2),
                               cat(ev.interpolated_velocity, vin), cat(ev.move_velocity, vin),
                               cat(ev.acceleration, z2), cat(ev.density_rate, z1),
                               cat(ev.force, z2), cat(ev.lumped_mass, m_in),
                               cat(ev.pressure_q, z1), ev.n_wall_contacts)
        self._new_layout(x2, v2, r2, packed, t, dt, steps)
        self.n_resizes = getattr(self, "n_resizes", 0) + 1

    def _state_problem(self) -> str | None:
        x, v, rho = self.unpack(self.Y)
        ids = self.local_ids
        arr = self.Y.getArray(readonly=True)
        if integrator.state_in_range(arr, x, rho, self.domain, self.rho0_p):
            return None         # the common case; the diagnosis below otherwise
        if not np.all(np.isfinite(arr)):
            bad = ~(np.isfinite(x).all(1) & np.isfinite(v).all(1) & np.isfinite(rho))
            return (f"non-finite position, velocity or density in {int(bad.sum())} "
                    f"particles; first " + _worst(bad.astype(float), x, "non-finite",
                                                  ids=ids))
        d = self.domain
        outside = np.maximum.reduce([d[0] - x[:, 0], x[:, 0] - d[1],
                                     d[2] - x[:, 1], x[:, 1] - d[3]])
        if outside.max(initial=0.0) > 0.0:
            return (f"{int((outside > 0).sum())} particles outside the domain box "
                    f"x in [{d[0]:.4g}, {d[1]:.4g}], y in [{d[2]:.4g}, {d[3]:.4g}]; "
                    f"farthest " + _worst(outside, x, "distance", ids=ids))
        ratio = rho / self.rho0_p         # each particle's own fluid
        dev = np.maximum(0.5 - ratio, ratio - 2.0)
        if dev.max(initial=-1.0) > 0.0:
            return (f"density outside [0.5, 2] rho0 in {int((dev > 0).sum())} "
                    f"particles; worst " + _worst(np.abs(ratio - 1.0), x, "rho/rho0",
                                                  ratio, ids=ids))
        return None

    # ----------------------------------------------------------------- output
    def _drift_reuses_shape(self) -> bool:
        """Whether the next step's drift takes the last evaluation's shape
        functions (the leapfrog of :mod:`gsph.integrator`)."""
        ts = getattr(self, "ts", None)
        return (ts is not None and ts.getType() == PETSc.TS.Type.PYTHON
                and isinstance(getattr(self, "pc", None), integrator.Leapfrog))

    def _output_shape_functions(self, x, rho) -> ShapeFunctions:
        """The particle shape functions at the current state for the output
        (one rank), without a second full set alive next to the last
        evaluation's (its N and grad N, about 570 B per particle): the
        last evaluation's set itself where it was built at this very state
        (the leapfrog), else that set is let go first (no other scheme uses
        it after the step) and a new one built, of the values alone (the
        output interpolates v^ (75) only)."""
        last = self.last
        key = getattr(self, "_shape_state", None)
        if last is not None and last.shape_particles is not None:
            if (key is not None and np.array_equal(key[0], x)
                    and np.array_equal(key[1], rho)):
                return last.shape_particles
            if not self._drift_reuses_shape():
                last.shape_particles = None
        return self.particle_shape_functions(x, rho, gradients=False)

    def sync_swarm(self) -> dict[str, np.ndarray]:
        """Write the current state into the swarm fields; return all fields."""
        x, v, rho = self.unpack(self.Y)
        nf = self.n_fluid
        # interpolated velocity (75) of the *current* state (the one stored
        # in the last evaluation belongs to a stage, not to this state)
        if self.dd is None:
            sf = self._output_shape_functions(x, rho)
            self.update_mirror(x, rho)
            vhat = forces.interpolate(sf.indptr, sf.indices, sf.N, self.nodal_velocity(v))
            del sf
        else:
            xe, ve, re = self._extend(np.array(x), np.array(v), np.array(rho))
            with self._Extended(self):
                sf = self.particle_shape_functions(xe, re, gradients=False)
                vhat = forces.interpolate(sf.indptr, sf.indices, sf.N, ve)
                del sf
            vhat = vhat[:nf]
            self._plan_valid = False   # the leapfrog's shape functions are not these
        p = fluid.tait_pressure(rho, self.rho0_p, self.kappa_p, self.gamma)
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
            if self.n_fixed:            # the boundary nodes' current parameters
                fx = slice(nf + self.n_wall_swarm, nf + self.n_wall_swarm + self.n_fixed)
                V[fx] = self.fixed_v
                VH[fx] = self.fixed_v
                R[fx, 0] = self.fixed_rho
            if self.moving_walls:       # the walls where they are now
                self.walls_at(self.ts.getTime() if self.ts is not None else 0.0)
                wl = slice(nf, nf + self.n_wall_swarm)
                X[wl] = self.wall_x[:self.n_wall_swarm]
                VH[wl] = self.wall_v[:self.n_wall_swarm]
        self._fields_current = True
        return self.current_fields

    @property
    def current_fields(self) -> dict[str, np.ndarray] | None:
        """The output fields of the last frame, this rank's (for the cases'
        output hooks, the PNG and the summary): read from the swarm, which
        is written at the outputs alone, rather than kept as a copy (about
        110 B per particle) between them; None before the first output or
        after the swarm was refilled (inflow, outflow, migration)."""
        if not self._fields_current:
            return None
        return {name: self.particles.get(name) for name in output.OUTPUT_FIELDS}

    def write_output(self, t: float, dt: float) -> None:
        with timed("gsph.output"):
            if self.output_dir is None:
                self.sync_swarm()
                self._advance_output(t)
                return
            name = f"particles_{self.frame_index:04d}.h5"
            # the file's restart data lists itself among the frames
            self.frame_index += 1
            self.frames.append((t, name, self.n_fluid_global + self.n_wall + self.n_fixed))
            self.write_state(os.path.join(self.output_dir, name))
            if self.case.png_frames and self.opts["png"]:
                self.write_png(os.path.join(self.output_dir, name.replace(".h5", ".png")),
                               t, color_by="fluid")
            if self.comm.getRank() == 0:
                output.write_xdmf(os.path.join(self.output_dir, "particles.xdmf"),
                                  self.frames, self.dim)
            if self.case.on_output is not None:
                self.case.on_output(self)
            self._advance_output(t)

    def write_png(self, path: str, t: float, color_by: str | None = None) -> None:
        """A PNG of the current fields (every rank's, drawn by rank 0)."""
        fields = self.current_fields
        if self.dd is not None:
            parts = self.dd.mpi.gather(fields, root=0)
            if self.dd.rank != 0:
                return
            fields = {k: np.concatenate([p[k] for p in parts]) for k in fields}
        kw = {} if color_by is None else {"color_by": color_by}
        output.write_png(path, fields, t, self.case.name, **kw)

    def _advance_output(self, t):
        every = self.case.output_every
        if self.case.output_times:      # the case's own frame times
            later = [s for s in self.case.output_times if s > t + 1e-9 * every]
            self.next_output = later[0] if later else float("inf")
            return
        while self.next_output <= t + 1e-9 * every:
            self.next_output += every

    # -------------------------------------------------------------------- run
    def setup_ts(self):
        x, v, rho = self.unpack(self.Y)
        r = self.restarted
        # rates at the start for the first dt (on restart: the shape functions
        # of this state; the evaluation's history comes from the file)
        self.evaluate(x, v, rho)
        if self.conserved_initial is None:
            self.conserved_initial = self.conserved(x, self.last.interpolated_velocity, rho)
        if r is not None and "acceleration" in r.arrays:
            loc = self._file_rows
            self.last.acceleration = np.array(r.arrays["acceleration"], dtype=float)[loc]
            self.last.move_velocity = np.array(r.arrays["move_velocity"], dtype=float)[loc]
            self.acc = np.array(r.arrays.get("ksp_guess", r.arrays["acceleration"]),
                                dtype=float)[loc]
        dt0 = r.dt if (r is not None and r.dt > 0) else self.stable_dt()
        self._error = None
        self._create_ts(dt0, r.time if r is not None else 0.0,
                        r.step if r is not None else 0)
        if r is not None:
            history = r.arrays.get("rates") if r.attrs.get("scheme") == self.opts["scheme"] else None
            if history is not None and self.dd is not None:
                history = self._local_packed(history)
            integrator.restore_history(self.pc, self.Y, history)
        self._constrain_inlets()
        return self.ts

    def run(self) -> dict:
        """Run to the final time; returns the summary (also written)."""
        if self.ts is None:
            self.setup_ts()
        ts = self.ts
        t_end = ts.getMaxTime()
        self.progress = Progress(t_end, self.opts["monitor_every"],
                                 rank=self.comm.getRank())
        if self.restarted is None or not self.frames:
            # a fresh run, or a restart into another directory: the first frame
            self.write_output(ts.getTime(), ts.getTimeStep())
        st = stage("gsph.timestepping")
        st.push()
        t0 = time.perf_counter()
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            if self.case.open:      # a restart from a step where particles were due
                change = self._inflow_changes(ts.getTime())
                if change is not None:
                    self._resize(*change)
            while True:
                self.ts.solve(self.Y)
                if self._resize_pending is not None:
                    with timed("gsph.inflow"):  # particles entered or left
                        self._resize(*self._resize_pending)
                elif self._migrate_pending:
                    with timed("gsph.migrate"):     # new layout, new TS, go on
                        self._migrate()
                else:
                    break
        except Exception as exc:
            # petsc4py hands back the callback's exception or a PETSc.Error
            self.failed = True
            err = self._error if self._error is not None else exc
            # keep the callback frames alive until PETSc's finalize: petsc4py
            # (3.18) wrappers of the TS made for the callbacks over-release
            # it when freed early, and PETSc then crashes at exit
            _FAILED_CALLBACKS.append(err)
            raise err from None
        finally:
            st.pop()
            for s, h in old.items():
                signal.signal(s, h)
        self.wall_seconds = time.perf_counter() - t0
        self.check_particles()
        ts = self.ts
        t = ts.getTime()
        self.progress(t, self.step_count, ts.getTimeStep(), force=True)
        if not self.frames or abs(self.frames[-1][0] - t) > 1e-12 * max(1, t):
            self.write_output(t, ts.getTimeStep())
        return self.summary()

    def _create_ts(self, dt0: float, t0: float, step0: int) -> None:
        self._error = None
        self.ts, self.pc = integrator.create_ts(
            self.comm if self.dd else PETSc.COMM_SELF, self._guarded(self.rhs),
            self.Y, self.case.end_time, dt0, self._guarded(self._prestep),
            self._guarded(self._poststep), scheme=self.opts["scheme"], sim=self,
            t0=t0, step0=step0)

    def _local_packed(self, packed: np.ndarray) -> np.ndarray:
        """A global [x, v, rho] array (by id, as in a file) -> this rank's."""
        N, loc = self.n_fluid_global, self.local_ids
        p = np.asarray(packed, dtype=float)
        return np.concatenate([p[:2 * N].reshape(N, 2)[loc].ravel(),
                               p[2 * N:4 * N].reshape(N, 2)[loc].ravel(),
                               p[4 * N:][loc]])

    def _migrate(self) -> None:
        """Move the particles that left their slab to their new rank with
        DMSwarm.migrate, carrying the integrator history along (predictor-
        corrector rates, last acceleration and motion velocity, KSP guess),
        then rebuild the state Vec and the TS and restore the history."""
        self._migrate_pending = False
        self._fields_current = False
        dd, n = self.dd, self.n_fluid
        ts = self.ts
        t, dt, steps = ts.getTime(), ts.getTimeStep(), self.step_count
        x, v, rho = (np.array(a) for a in self.unpack(self.Y))
        if self._rebalance:
            dd.balance(x)
        rates = getattr(self.pc, "rates", None)
        has_rates = self.allreduce(int(rates is not None), "max")
        r = (rates.getArray(readonly=True) if rates is not None
             else np.zeros(5 * n))
        hist = np.column_stack([r[:2 * n].reshape(n, 2), r[2 * n:4 * n].reshape(n, 2),
                                r[4 * n:], self.last.acceleration,
                                self.last.move_velocity, self.acc])
        sw = self.particles.swarm
        with self.particles.fields("position", "nodal_velocity", "density", "mass",
                                   "history") as (X, V, R, M, H):
            X[:n], V[:n], R[:n, 0], M[:n, 0], H[:n] = x, v, rho, self.mass, hist
        dest = np.full(self.particles.n_local, dd.rank, dtype=np.int32)
        dest[:n] = dd.owner(x)
        rk = sw.getField("DMSwarm_rank")
        rk[:] = dest
        sw.restoreField("DMSwarm_rank")
        sw.migrate(remove_sent_points=True)
        # this rank's particles: fluid by id, then its walls (rank 0)
        fields = {k: self.particles.get(k) for k in self.particles.names()}
        order = np.lexsort((fields["id"], fields["kind"]))
        for k, a in fields.items():
            self.particles.set(k, a[order])
        kind = fields["kind"][order]
        nf = int((kind == FLUID).sum())
        fl = slice(0, nf)
        self.n_fluid = nf
        self.local_ids = fields["id"][order][fl].astype(np.int64)
        self.mass = fields["mass"][order][fl].copy()
        self._set_fluid_ids(fields["fluid"][order][fl])
        h = fields["history"][order][fl].reshape(nf, -1)
        x, v, rho = (fields["position"][order][fl], fields["nodal_velocity"][order][fl],
                     fields["density"][order][fl])
        self.last.acceleration = np.ascontiguousarray(h[:, 5:7])
        self.last.move_velocity = np.ascontiguousarray(h[:, 7:9])
        self.acc = np.ascontiguousarray(h[:, 9:11])
        self._plan_valid = False          # ghosts and shape functions afresh
        packed = (np.concatenate([h[:, 0:2].ravel(), h[:, 2:4].ravel(), h[:, 4]])
                  if has_rates else None)
        self._new_layout(x, v, rho, packed, t, dt, steps)
        self.n_migrations = getattr(self, "n_migrations", 0) + 1

    def _new_layout(self, x, v, rho, packed, t: float, dt: float, steps: int) -> None:
        """After a migration or an inflow/outflow resize: the state Vec of
        the new particle set (x, v, rho), a new TS on it at (t, dt, steps)
        and the integrator history ``packed`` ([x, v, rho] rates of the
        predictor-corrector, or None); the old layout's Vecs are freed."""
        self.Y.destroy()
        self.Y = self._state_vec(len(rho))
        self.Y.getArray()[:] = np.concatenate([np.ravel(x), np.ravel(v), rho])
        self._wall_cache = None           # another particle set
        if hasattr(self.pc, "reset"):     # the old layout's history Vecs
            self.pc.reset()
        self.ts.destroy()
        self._create_ts(dt, t, steps)
        integrator.restore_history(self.pc, self.Y, packed)

    def _on_signal(self, signum, frame) -> None:
        """SIGINT/SIGTERM: finish the step, write checkpoint.h5, stop (a
        second signal stops at once)."""
        if self._signal is not None:
            raise KeyboardInterrupt
        self._signal = signum

    @staticmethod
    def _mass_solver(opts) -> str | None:
        """The consistent-mass solve used (``None`` for the diagonal masses):
        ``auto`` takes the factored solve wherever N is square (nodal
        quadrature); ``factored`` elsewhere is refused."""
        if opts["mass"] != "consistent":
            return None
        solver, nodal = opts["mass_solver"], opts["quadrature"] == "nodal"
        if solver == "auto":
            solver = "factored" if nodal else "assembled"
        elif solver == "factored" and not nodal:
            raise ValueError(f"-gsph_mass_solver factored: needs -gsph_quadrature nodal "
                             f"(the quadrature points must be the nodes for a square "
                             f"N); with -gsph_quadrature {opts['quadrature']} use "
                             f"-gsph_mass_solver assembled or auto")
        return solver

    def summary(self) -> dict:
        ts = self.ts
        steps = self.step_count
        # a restarted run's speed counts the steps of this process only
        ran = steps - (self.restarted.step if self.restarted is not None else 0)
        n_all = self.n_fluid_global + self.n_wall + self.n_fixed
        its = self.consistent.iterations if self.consistent else []
        lumped = (float(self.last.lumped_mass.sum()) + getattr(self, "lumped_boundary", 0.0)
                  if self.last is not None else 0.0)
        mass_final, lumped, n_fb = self.allreduce(np.array(
            [float(self.mass.sum()), lumped, self.fallback_fraction * self.n_fluid]))
        s = {
            "case": self.case.name, "dim": self.dim,
            "n_fluid": self.n_fluid_global, "n_wall": self.n_wall, "n_fixed": self.n_fixed,
            "ranks": self.comm.getSize(),
            "steps": steps,
            "final_time": ts.getTime() if ts else 0.0,
            "wall_seconds": getattr(self, "wall_seconds", 0.0),
            "steps_this_run": ran,
            "particle_steps_per_second": (n_all * ran / self.wall_seconds
                                          if getattr(self, "wall_seconds", 0) else 0.0),
            "rhs_evaluations": self.n_evaluations,
            "mass": self.opts["mass"], "mass_solver": self.mass_solver,
            "quadrature": self.opts["quadrature"],
            "shape": self.opts["shape"], "weight": self.opts["weight"],
            "kernel": self.opts["kernel"], "move": self.opts["move"],
            "ts_type": ts.getType() if ts else None, "scheme": self.opts["scheme"],
            "h": self.h, "dx": self.case.dx, "c0": self.c0, "mu": self.mu,
            "wall_strength": self.wall_A,
            "total_mass_initial": self.total_mass_initial,
            "total_mass_final": float(mass_final),
            # (57): the row-sum masses of the fluid (and boundary) nodes
            "total_lumped_mass_final": float(lumped),
            "mass_ksp_iterations_mean": float(np.mean(its)) if its else 0.0,
            "mls_fallback_fraction": float(n_fb) / max(self.n_fluid_global, 1),
            "max_rss_mb": self.allreduce(max_rss_mb(), "max"),
        }
        if self.dd is not None:
            s["migrations"] = getattr(self, "n_migrations", 0)
            s["rebalances"] = self.dd.n_rebalances
        if self.case.open:      # inflow/outflow: what entered and what left
            s.update({"n_fluid_initial": self.n_fluid_global - self.n_injected
                      + self.n_removed, "n_injected": self.n_injected,
                      "n_removed": self.n_removed, "mass_injected": self.mass_injected,
                      "mass_removed": self.mass_removed,
                      "total_mass_expected": self.expected_mass,
                      "resizes": getattr(self, "n_resizes", 0)})
        s.update(self._conservation_summary())
        if hasattr(self.quadrature, "summary"):
            s.update(self.quadrature.summary())
        if self.case.summary is not None:
            s.update(self.case.summary(self))
        return s

    def _conservation_summary(self) -> dict:
        """Initial and final momentum and energy, their drifts, and the mass
        identity (57) of the row-sum lumping."""
        c0 = self.conserved_initial
        if c0 is None or self.n_fluid_global == 0:
            return {}
        x, _, rho = self.unpack(self.Y)
        fields = getattr(self, "current_fields", None)
        if fields is not None:
            vhat = np.asarray(fields["velocity"])[np.asarray(fields["kind"]) == FLUID]
        else:
            vhat = self.last.interpolated_velocity
        c1 = self.conserved(x, vhat, rho)
        m = self.expected_mass
        # momentum drift relative to sum m |v^| (the drop's momentum is 0)
        pscale = max(self.allreduce(float((self.mass * np.sqrt((vhat ** 2).sum(1))).sum())),
                     1e-300)
        escale = max(abs(c0["energy"]), 1e-300)
        lumped = (self.allreduce(float(self.last.lumped_mass.sum())
                                 + getattr(self, "lumped_boundary", 0.0))
                  if self.last is not None else m)
        return {"momentum_initial": c0["momentum"], "momentum_final": c1["momentum"],
                "momentum_drift": float(np.hypot(*np.subtract(c1["momentum"],
                                                              c0["momentum"]))) / pscale,
                "energy_initial": c0, "energy_final": c1,
                "energy_drift": (c1["energy"] - c0["energy"]) / escale,
                "mass_drift": (lumped - m) / m}

    def destroy(self):
        """Free the PETSc objects (TS, state vector, swarm, mass KSP); a
        second call does nothing.  Called at interpreter exit for the
        simulations still alive."""
        _LIVE.discard(self)
        if self.failed:
            # after a TS solve that raised from a callback, destroying the
            # TS by hand crashes PETSc at exit (see _FAILED_CALLBACKS); its
            # objects are freed by PETSc's finalize instead
            return
        if self.consistent is not None:
            self.consistent.destroy()
            self.consistent = None
        if self.ts is not None:
            self.ts.destroy()
            self.ts = None
        self.Y.destroy()
        self.particles.destroy()


def _worst(score: np.ndarray, x: np.ndarray, label: str, values=None,
           k: int = 3, ids=None) -> str:
    """'particles (ids) [..] at (x, y), .. (label ..)' for the k largest
    scores (``values`` shown instead of the scores if given; ``ids``: the
    global ids of the rows)."""
    score = np.where(np.isfinite(score), score, np.inf)
    idx = np.argsort(-score, kind="stable")[:k]
    shown = score if values is None else np.asarray(values)
    pos = ", ".join(f"({x[i, 0]:.4g}, {x[i, 1]:.4g})" for i in idx)
    val = ", ".join(f"{shown[i]:.4g}" for i in idx)
    shown_ids = idx if ids is None else np.asarray(ids)[idx]
    return f"particles (ids) {shown_ids.tolist()} at {pos} ({label} {val})"
