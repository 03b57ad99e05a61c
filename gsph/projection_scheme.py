"""``-gsph_scheme projection``: an incompressible step free of the sound
speed, as a PETSc TS of type python.

One step from ``(x^n, u^n, rho^n)`` (the particles carry their velocity
values; nodal quadrature, the points are the particles):

1. the intermediate velocity ``u* = u^n + dt a*``, ``a*`` the method's
   evaluation without pressure (the Tait constant set to 0): viscous
   stress (60)-(62), body force (68), the shift's transport term, over the
   row-sum masses (56); the Lennard-Jones walls (111)-(113) only if
   ``-gsph_wall_strength`` is given (the pressure keeps the fluid out of
   the walls);
2. the pressure equation's boundary at ``x^n`` (:mod:`gsph.free_surface`):
   the free-surface particles (Dirichlet, :func:`surface_pressure`) and
   the test functions' gradient correction;
3. the projection (:mod:`gsph.projection`): ``A p = D~ u*/dt`` with the
   Petrov-Galerkin operator plus the value penalty (``-gsph_pressure_penalty``),
   KSP prefix ``pressure_`` (GMRES, GAMG built on the symmetric
   ``K + beta R``; ``-gsph_pressure_test plain``: ``K + beta R`` itself with
   CG), then ``u^(n+1) = u* - dt G p / rho0``, less its
   component into a wall within dx of it (:func:`gsph.free_surface.off_planes`);
4. ``x^(n+1) = x^n + dt (u^(n+1) + u_s)`` (``u_s`` the shift).  The
   particle volumes ``M/rho`` stay as they start (incompressible); the
   volume change the remaining weak divergence makes,
   ``sum_steps dt (D~u)_i / m_i`` per particle off the free surface, is
   the scheme's volume error (the summary's ``volume_drift_mean`` and
   ``volume_drift_max``).

The time step (:func:`stable_dt`): ``C h / max|u|``, ``C_nu rho h^2/mu``
and ``C_f sqrt(h / max|a*|)`` (``-gsph_cfl``, ``-gsph_cfl_viscous``,
``-gsph_cfl_force``), no sound speed.

The walls' pressure (:meth:`ProjectionScheme.wall_loads`, for the sensors
and ``forces.csv``): ``p(x_s)`` at the wall flux's points, the load
``p(x_s) n w_s`` on the fluid along the normal into it, ``w_s`` the wetted
wall's length each point stands for (:func:`gsph.free_surface.wetted`).
It is what a flush transducer reads; it is not the whole of the walls'
action on the fluid's momentum (step 3's removal of the velocity into a
wall carries a share of it: docs/projection.md).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from . import free_surface, state
from .integrator import max_norm
from .monitor import timed
from .pressure import PressureSolver, point_rows
from .projection import Ranks, project


def stable_dt(h: float, vmax: float, amax: float, mu: float, rho_min: float,
              c_cfl: float, c_visc: float, c_force: float) -> float:
    """The projection's limits: flow CFL, viscous, force (no c0)."""
    dt = math.inf
    if vmax > 0.0:
        dt = c_cfl * h / vmax
    if mu > 0.0:
        dt = min(dt, c_visc * rho_min * h * h / mu)
    if amax > 0.0 and math.isfinite(amax):
        dt = min(dt, c_force * math.sqrt(h / amax))
    return dt


class ProjectionScheme:
    """The TS python context of one run (``run``: the Simulation);
    ``guard`` wraps the step so that its exception reaches the driver."""

    def __init__(self, run, guard):
        self.run, self.guard = run, guard
        o = run.opts
        self.penalty, self.threshold = o["pressure_penalty"], o["pressure_surface"]
        self.correction_max = o["pressure_correction_max"]
        self.corrected = o["pressure_test"] == "corrected"
        self.solver = PressureSolver(run.layout.solver_comm, rtol=o["pressure_rtol"],
                                     symmetric=not self.corrected)
        self.evaluations = 0
        self.values = None             # p at the particles, for the output
        self.wall = None               # the last step's wall points, particles and p
        self.log: list[tuple] = []     # (t, dt, iterations, residual, divergence, surface)
        # kept by id (keep, follow, carried): the pressure (the next guess), the
        # accelerations, the accumulated relative volume change

    def step(self, ts) -> None:
        self.guard(self._step)(ts)

    def _step(self, ts) -> None:
        r = self.run
        t, dt = ts.getTime(), ts.getTimeStep()
        Y = ts.getSolution()
        x, v, rho = (np.array(a) for a in r.unpack(Y.getArray()))
        lay, ids = r.layout, r.table.ids
        nodes = lay.extend(x, v, rho, r.table, r.n_fluid_global)
        nodes = dataclasses.replace(nodes, kappa=np.zeros_like(nodes.kappa))
        ev = r.evaluator.evaluate(nodes, t)           # a*: no Tait pressure
        self.evaluations += 1
        sf, nr = ev.shape_particles, nodes.n_own
        vol = nodes.mass / nodes.rho
        u_star = lay.with_halo(v + dt * ev.acceleration)
        with timed("gsph.pressure.boundary"):
            bnd = free_surface.boundary(r.evaluator.approx, r.case, r.cfg, nodes.x, vol, sf,
                                        r.case.dx, self.threshold,
                                        self.correction_max if self.corrected else np.inf)
        self.follow(ids)
        a = self.carried("acc", np.zeros_like(v))
        p_s = surface_pressure(r.table.rho0_p, a, r.evaluator.gravity, bnd.normal[:nr],
                               r.case.dx)
        surface = bnd.surface[:nr]
        fixed = lay.with_halo(surface.astype(float)) > 0.5
        ranks = None if nodes.columns is None else Ranks(
            nr, nodes.columns, nodes.n_global, lay.with_halo,
            lambda e: lay.allreduce(e, "max"))
        with timed("gsph.pressure.solve"):
            res = project(sf, vol, nodes.rho0, u_star, dt, fixed, lay.with_halo(p_s),
                          self.solver, guess=self.carried("p", np.zeros(nr)),
                          xi=bnd.xi if self.corrected else None, penalty=self.penalty,
                          ranks=ranks)
        u = free_surface.off_planes(res.velocity, x, r.case, r.case.dx)
        p_all = lay.with_halo(res.pressure)
        self.values = _values(sf, p_all)[:nr]
        # read only when the sensors or forces.csv sample (wall_loads)
        self.wall = (bnd.walls, nodes.x, p_all)
        dv = self.carried("dvol", np.zeros(nr)) + dt * res.volume_rate
        self.keep(ids, p=res.pressure, acc=(u - v) / dt, dvol=dv)
        shift = ev.move_velocity - v          # -gsph_move nodal: the shift alone
        y_x, y_v, _ = state.split(Y.getArray(), r.dim, nr)
        y_v[:] = u
        y_x += dt * (u + shift)
        self.log.append((t + dt, dt, res.iterations, res.residual, res.divergence,
                         int(lay.allreduce(float(surface.sum())))))
        ts.setTime(t + dt)

    def wall_loads(self, loads) -> None:
        """The walls' pressure on the fluid in the last step as point loads
        (:class:`gsph.wall_loads.PointLoads`): ``p(x_s) n w_s`` at each
        wetted wall point this rank answers for (on several ranks, each the
        one whose particles are complete within the support of it,
        :meth:`gsph.layout.Layout.complete_here`)."""
        walls, x, p = self.wall if self.wall is not None else (None, None, None)
        if walls is None:
            return
        r = self.run
        width = free_surface.wetted(walls, x, r.case, r.case.dx)
        mine = width > 0.0
        here = r.layout.complete_here(walls.x, r.cfg.cutoff)
        if here is not None:
            mine &= here
        pw = _values(walls.sf, p)[mine]
        loads.add(walls.x[mine], (pw * width[mine])[:, None] * walls.normal[mine],
                  [(int(k),) for k in walls.plane[mine]], width[mine])

    def keep(self, ids, **arrays) -> None:
        """Per-particle arrays for the next step, by particle id (the rows
        change order when particles migrate between ranks)."""
        self._ids = np.array(ids)
        self._kept = arrays

    def follow(self, ids) -> None:
        """The kept arrays in the rows of ``ids``, this rank's particles now.
        Collective: after a migration the kept rows follow their particles
        to their new ranks (once per step, before :meth:`carried`)."""
        if not getattr(self, "_kept", None):
            return
        ids = np.asarray(ids)
        same = len(self._ids) == len(ids) and np.array_equal(self._ids, ids)
        if self.run.layout.allreduce(int(not same), "max"):
            self._follow(ids)

    def carried(self, name: str, default) -> np.ndarray:
        """The array ``name`` kept at the last step, in the rows of the last
        :meth:`follow` (``default``'s rows where a particle has none)."""
        kept = getattr(self, "_kept", {}).get(name)
        if kept is None:
            return default
        out = np.array(default, dtype=float)
        found = ~np.isnan(kept).reshape(len(kept), -1).any(axis=1)
        out[found] = kept[found]
        return out

    def _follow(self, ids) -> None:
        """The kept arrays in the rows of ``ids``, gathered from every rank
        by particle id (NaN rows for particles none of them kept)."""
        lay = self.run.layout
        names = sorted(self._kept)
        cols = [np.asarray(self._kept[k], dtype=float).reshape(len(self._ids), -1)
                for k in names]
        rows = np.concatenate([np.asarray(self._ids, dtype=float)[:, None]] + cols, axis=1)
        if lay.parallel:
            rows = np.concatenate(lay.mpi.allgather(rows))
        all_ids = rows[:, 0].astype(np.int64)
        order = np.argsort(all_ids, kind="stable")
        at = np.searchsorted(all_ids, ids, sorter=order).clip(0, max(len(order) - 1, 0))
        src = order[at] if len(order) else np.zeros(len(ids), dtype=np.int64)
        found = (all_ids[src] == ids) if len(order) else np.zeros(len(ids), dtype=bool)
        c0 = 1
        for k, c in zip(names, cols):
            w = c.shape[1]
            a = np.full((len(ids), w), np.nan)
            a[found] = rows[src[found], c0:c0 + w]
            self._kept[k] = a.reshape((len(ids),) + np.shape(self._kept[k])[1:])
            c0 += w
        self._ids = np.array(ids)

    def flow_maxima(self, vmax: float, amax: float) -> list[float]:
        """The largest speed and acceleration for the time step: the state's
        projected velocities (``vmax``: the evaluation's motion velocity,
        before the projection) and the last step's ``(u^(n+1) - u^n)/dt``
        beside ``amax`` (the evaluation's ``a*``)."""
        r = self.run
        _, v, _ = r.unpack(r.Y)
        out = [max(vmax, float(max_norm(v)) if len(v) else 0.0), amax]
        acc = getattr(self, "_kept", {}).get("acc")
        if acc is not None and len(acc):
            acc = acc[~np.isnan(acc).any(axis=1)]      # rows no rank kept
            out[1] = max(amax, float(max_norm(acc)) if len(acc) else 0.0)
        return out

    def summary(self) -> dict:
        """The solver's and the volume's figures for ``summary.json``."""
        r = self.run
        lay, ids = r.layout, r.table.ids
        self.follow(ids)
        dv = self.carried("dvol", np.zeros(len(ids)))
        n = lay.allreduce(float(len(dv)))
        its = [e[2] for e in self.log]
        return {
            "pressure_ksp_iterations_mean": float(np.mean(its)) if its else 0.0,
            "pressure_ksp_iterations_max": int(max(its, default=0)),
            "pressure_ksp_residual_max": float(max((e[3] for e in self.log), default=0.0)),
            "divergence_error_max": float(max((e[4] for e in self.log), default=0.0)),
            "divergence_error_mean": float(np.mean([e[4] for e in self.log])) if its else 0.0,
            "volume_drift_mean": lay.allreduce(float(dv.sum())) / n if n else 0.0,
            "volume_drift_max": float(lay.allreduce(float(np.abs(dv).max(initial=0.0)),
                                                    "max")),
            "pressure_penalty": self.penalty,
        }

    def write_log(self, path: str) -> None:
        """The per-step solver figures as CSV (t, dt, iterations, residual,
        divergence error, free-surface particles)."""
        from .output import write_csv
        write_csv(path, ["t", "dt", "iterations", "residual", "divergence", "surface"],
                  self.log)

    def free(self) -> None:
        """The pressure KSP and Mats (the TS calls a context's ``destroy``
        with itself; this is the run's)."""
        self.solver.destroy()


def surface_pressure(rho0, a, g, normal, dx: float) -> np.ndarray:
    """The Dirichlet pressure of a free-surface particle: the surface lies
    half a spacing outside it along the outward ``normal``, and across that
    half spacing ``grad p = rho (g - a)`` (the fluid's own acceleration
    ``a``, the last step's), so ``p_s = rho0 (a - g) . n dx/2``, not below 0:
    ``rho0 g dx/2`` at rest, 0 in free fall."""
    return np.maximum(0.0, rho0 * ((a - g[None, :]) * normal).sum(1) * 0.5 * dx)


def _values(sf, p) -> np.ndarray:
    """``p(x_k) = sum_j N_j(x_k) p_j`` at the points of ``sf``."""
    rows = point_rows(sf)
    return np.bincount(rows, weights=sf.N * p[sf.indices], minlength=sf.n_points)
