"""The quadrature variants whose points move with the flow (48).

Stress points attached to the particles (54), the dual cloud of stress
points (48)-(51) and nodal + stress points (52)-(53): their points are
advanced between steps by (48) with the trapezoidal rule (:class:`_Advected`;
the module docstring of :mod:`gsph.quadrature` says how), and they keep
records of their own for the restart files (``state``/``load_state``).
"""
from __future__ import annotations

import math

import numpy as np

from .cells import dual_cloud, lattice_origin, occupied_cells, voronoi_areas
from .interpolation import interpolate
from .quadrature import (QuadraturePoints, interpolated_density, interpolated_velocity,
                         run_option, shape_at)
from .shape_functions import ShapeFunctions, concat_shape


class _Advected:
    """Points advected by (48) with the trapezoidal rule between
    ``pre_step`` and ``post_step`` (see the module docstring)."""

    def _begin_step(self, sim, xs):
        """Shape functions at the points ``xs`` in the configuration of the
        step's start; keeps what the stages and ``post_step`` need."""
        x, v, rho = sim.state()
        sf = shape_at(sim, xs, x, rho)
        self._ref = (np.array(x), np.array(xs), sf, interpolated_velocity(sf, v))

    def _reference(self, sim):
        if getattr(self, "_ref", None) is None:
            self._begin_step(sim, self._positions_at_step(sim))
        return self._ref

    def _stage_positions(self, sim, x):
        """Points of the stage with particle positions ``x``: the step-start
        points plus the interpolated particle displacement."""
        x_ref, xs_ref, sf, _ = self._reference(sim)
        d = np.asarray(x - x_ref, dtype=float)
        if sf.fixed is not None:        # boundary nodes do not move
            d = np.concatenate([d, np.zeros((len(sf.fixed[0]), 2))])
        return xs_ref + interpolate(sf.indptr, sf.indices, sf.N,
                                           np.ascontiguousarray(d))

    def _end_step(self, sim, dt) -> np.ndarray:
        """(48) by the trapezoidal rule; returns the new point positions."""
        _, xs, _, vs = self._reference(sim)
        x, v, rho = sim.state()
        pred = xs + dt * vs
        vs_new = interpolated_velocity(shape_at(sim, pred, x, rho), v)
        self._ref = None
        return xs + 0.5 * dt * (vs + vs_new)


class AttachedQuadrature(_Advected):
    """Stress points attached to the particles (54): particle ``i`` owns
    ``ns = m^2`` points (``-gsph_quadrature_attached_points``, 1, 4, 9, 16)
    at the centres of an ``m x m`` sub-lattice of its nodal cell
    ``x_i + ((a + 1/2)/m - 1/2) dx`` (4 points: ``x_i +- dx/4``; 1: the
    particle itself), weights ``V_ik = V_i / ns`` with ``V_i = M_i / rho_i``
    (constant ratios, ``sum_k V_ik = V_i``), densities interpolated (49).

    Motion (``-gsph_quadrature_attached_motion``): ``rigid``, the offsets to
    the particle stay fixed; ``interpolated``, the points move by (48) in
    ``post_step`` and the offsets follow the flow.  :meth:`summary` reports
    the distortion ``rms |d_ik - d_k^0| / rms |d^0|`` of the offsets
    ``d_ik = x_ik - x_i`` (over ``dx`` for one point per particle) and the
    spread ``rms |d_ik| / rms |d^0|``."""

    name = "attached"

    def setup(self, sim):
        ns = int(run_option(sim, "quadrature_attached_points"))
        m = math.isqrt(ns)
        if ns < 1 or m * m != ns:
            raise ValueError(f"-gsph_quadrature_attached_points {ns}: valid "
                             "choices: 1, 4, 9, 16 (an m x m sub-lattice)")
        self.motion = run_option(sim, "quadrature_attached_motion")
        if self.motion not in ("rigid", "interpolated"):
            raise ValueError(f"-gsph_quadrature_attached_motion {self.motion!r}: "
                             "valid choices: rigid, interpolated")
        self.ns = ns
        s = ((np.arange(m) + 0.5) / m - 0.5) * sim.dx
        A, B = np.meshgrid(s, s, indexing="ij")
        self.offset0 = np.column_stack([A.ravel(), B.ravel()])      # (ns, 2)
        self.offsets = np.tile(self.offset0, (sim.n_fluid, 1, 1))   # (n, ns, 2)
        r0 = float(np.sqrt((self.offset0 ** 2).sum(1).mean()))
        self.scale = r0 if r0 > 0 else sim.dx
        self._ref = None

    def _positions_at_step(self, sim):
        x, _, _ = sim.state()
        return (x[:, None, :] + self.offsets).reshape(-1, 2)

    def points(self, sim, x, rho, mass, shape_particles: ShapeFunctions) -> QuadraturePoints:
        if not hasattr(self, "offsets"):
            self.setup(sim)
        xq = (np.asarray(x)[:, None, :] + self.offsets).reshape(-1, 2)
        wq = np.repeat(mass / rho / self.ns, self.ns)           # (54)
        sf = shape_at(sim, xq, x, rho)
        return QuadraturePoints(sf, wq, interpolated_density(sf, rho), xq)  # (49)

    def pre_step(self, sim, t, dt):
        if self.motion == "interpolated":
            self._begin_step(sim, self._positions_at_step(sim))

    def post_step(self, sim, t, dt):
        if self.motion == "interpolated":
            xs = self._end_step(sim, dt).reshape(sim.n_fluid, self.ns, 2)
            x, _, _ = sim.state()
            self.offsets = xs - np.asarray(x)[:, None, :]

    def distortion(self) -> float:
        d = self.offsets - self.offset0[None]
        return float(np.sqrt((d ** 2).sum(-1).mean()) / self.scale)

    def spread(self) -> float:
        return float(np.sqrt((self.offsets ** 2).sum(-1).mean()) / self.scale)

    def state(self) -> dict[str, np.ndarray]:
        return {"attached_offsets": self.offsets.copy()}

    def load_state(self, data: dict) -> None:
        self.offsets = np.array(data["attached_offsets"], dtype=float)
        self._ref = None

    def summary(self) -> dict:
        return {"quadrature_points": int(self.offsets.shape[0] * self.ns),
                "attached_motion": self.motion,
                "attached_distortion": self.distortion(),
                "attached_spread": self.spread()}


class StressPointQuadrature(_Advected):
    """Stress points, dual cloud (48)-(51) (Dyka-Randles-Ingel): the points
    of :func:`dual_cloud` of the initial fluid cells (the lattice staggered
    by (dx/2, dx/2), the points of the free surface moved to the centroid of
    the fluid part of their dual cell, so all lie inside the fluid), initial
    weight the area of that part (``sum W_s = V`` to round-off, linear
    fields exact) and mass ``M_s = rho_s W_s`` with ``rho_s`` interpolated
    (49), so ``sum M_s = sum M_i`` to the interpolation error of the initial
    density (round-off for a uniform or linear one; 2e-6 relative for the
    hydrostatic tank's (65) at 8 rows).  Afterwards ``W_s = M_s / rho_s`` with ``rho_s`` (49); the points move
    by (48).

    Points placed *on* the free surface (the plain corners) made the
    elliptical drop blow up at its tips at t = 0.005 s whatever the time
    step: the one-sided MLS gradients there drive a mode of the surface
    rows; the centroids inside the fluid are stable."""

    name = "stress_points"

    def setup(self, sim):
        self._fluid_cells(sim)
        xs, area, _ = dual_cloud(self.cells, self.origin, sim.dx)
        self.xs, self.ms = xs, self._initial_masses(sim, xs, area)
        self._ref = None
        self.volume = float(area.sum())

    def _fluid_cells(self, sim):
        """The initial fluid region: the lattice's origin and occupied cells."""
        x, _, _ = sim.state()
        self.origin = lattice_origin(x, sim.dx)
        self.cells = occupied_cells(x, self.origin, sim.dx)

    def _initial_masses(self, sim, xs, area):
        """``M_s = rho_s W_s`` at the start, ``rho_s`` from (49)."""
        x, _, rho = sim.state()
        return interpolated_density(shape_at(sim, xs, x, rho), rho) * area

    def _positions_at_step(self, sim):
        return self.xs

    def _stress_points(self, sim, x, rho):
        xq = self._stage_positions(sim, x)
        sf = shape_at(sim, xq, x, rho)
        rs = interpolated_density(sf, rho)                             # (49)
        ws = np.where(rs > 0.0, self.ms / np.where(rs > 0.0, rs, 1.0), 0.0)
        self.volume = float(ws.sum())
        self.orphans = int((np.diff(sf.indptr) == 0).sum())
        return sf, ws, rs, xq

    def points(self, sim, x, rho, mass, shape_particles: ShapeFunctions) -> QuadraturePoints:
        if not hasattr(self, "xs"):
            self.setup(sim)
        sf, ws, rs, xq = self._stress_points(sim, x, rho)
        return QuadraturePoints(sf, ws, rs, xq)

    def pre_step(self, sim, t, dt):
        self._begin_step(sim, self.xs)

    def post_step(self, sim, t, dt):
        self.xs = self._end_step(sim, dt)                              # (48)

    def state(self) -> dict[str, np.ndarray]:
        return {"stress_points_position": self.xs.copy(),
                "stress_points_mass": self.ms.copy()}

    def load_state(self, data: dict) -> None:
        self.xs = np.array(data["stress_points_position"], dtype=float)
        self.ms = np.array(data["stress_points_mass"], dtype=float)
        self._ref = None

    def summary(self) -> dict:
        return {"quadrature_points": int(len(self.xs)),
                "stress_points_mass": float(self.ms.sum()),
                "stress_points_volume": self.volume,
                "stress_points_orphaned": getattr(self, "orphans", 0)}


class NodalStressQuadrature(StressPointQuadrature):
    """Nodal + stress points (52)-(53) (Belytschko et al.): the particles
    and a dual cloud are all quadrature points, weighing the areas of the
    Voronoi diagram of the particles and the corners of the initial fluid
    cells, clipped to the fluid region (``sum V_i^p + sum V_s = V`` to
    round-off).  Each stress point sits at the centroid of its clipped cell
    (inside the fluid; a particle's cell of the lattice is the diamond
    inscribed in its own fluid cell, centred on it), so linear fields
    integrate exactly on the initial lattice.  The diagram is built once
    **[choice]** (Eulerian kernels would rebuild it every step, method.md);
    afterwards a particle point weighs ``W_i = (V_i^p / V_i^0) M_i / rho_i``
    (its ratio to the particle volume fixed) and a stress point
    ``W_s = M_s / rho_s`` with ``M_s = rho_s^0 V_s``; the stress points move
    by (48)."""

    name = "nodal_stress"

    def setup(self, sim):
        x, _, rho = sim.state()
        dx = sim.dx
        self._fluid_cells(sim)
        _, _, corners = dual_cloud(self.cells, self.origin, dx)
        area, centroid = voronoi_areas(np.concatenate([x, corners]), self.cells,
                                       self.origin, dx)
        n = sim.n_fluid
        xs = centroid[n:]
        self.ratio = area[:n] / (np.asarray(sim.mass) / rho)
        self.xs, self.ms = xs, self._initial_masses(sim, xs, area[n:])
        self.area0 = area
        self.volume = float(area.sum())
        self._ref = None

    def points(self, sim, x, rho, mass, shape_particles: ShapeFunctions) -> QuadraturePoints:
        if not hasattr(self, "xs"):
            self.setup(sim)
        sf, ws, rs, xq = self._stress_points(sim, x, rho)
        wp = self.ratio * mass / rho                              # (52)
        self.volume += float(wp.sum())
        return QuadraturePoints(concat_shape(shape_particles, sf),
                                np.concatenate([wp, ws]),
                                np.concatenate([np.asarray(rho), rs]),
                                np.concatenate([np.asarray(x), xq]))

    def summary(self) -> dict:
        s = super().summary()
        s["quadrature_points"] += len(self.ratio)
        return s
