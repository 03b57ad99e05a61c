"""Quadrature of the weak form (method.md section 4): points + weights.

Every integral is a sum over quadrature points ``k`` with weights ``W_k``:
``m_ij = sum_k rho_k N_i(x_k) N_j(x_k) W_k`` (42)/(45),
``f_i^int = -sum_k sigma_k grad N_i(x_k) W_k`` (43)/(46)/(67),
``f_i^ext = sum_k N_i(x_k) b_k W_k`` (44)/(47)/(68).
A variant supplies the points, their weights and densities and the shape
functions there; the mass matrix and the forces use the same code for all
(:func:`gsph.forces.galerkin_forces`, :func:`gsph.mass.consistent_mass_csr`
take any number of quadrature rows).

Variants (``-gsph_quadrature``):

- ``nodal`` (41)-(44): the particles, ``W_k = V_k = M_k / rho_k``.
- ``background`` (45)-(47): Gauss points of square cells covering the cells
  occupied by particles, rebuilt every evaluation.
- ``attached`` (54): ``ns`` points per particle inside its nodal region,
  ``W_ik = V_i / ns``; rigid or moved by (48).
- ``stress_points`` (48)-(51): a dual cloud at the corners of the initial
  lattice cells with masses ``M_s``, ``W_s = M_s / rho_s``, moved by (48).
- ``nodal_stress`` (52)-(53): particles and the dual cloud together, weights
  from the Voronoi diagram of the initial configuration.

The *fluid region* of the initial configuration, its cells, dual cloud and
Voronoi areas are the geometry of :mod:`gsph.cells`.

Densities at points that are not particles are interpolated from the
particles (49) ``rho_k = sum_j N_j(x_k) rho_j``.

Moving points (``attached -gsph_quadrature_attached_motion interpolated``,
``stress_points``, ``nodal_stress``) are advanced in ``post_step`` by (48)
``dx^s/dt = v^s = sum_j v_j N_j(x^s)`` with the trapezoidal rule (Heun):
``x^s* = x^s + dt v^s(t)``, ``x^s(t+dt) = x^s + dt/2 (v^s(t) + v^s*(t+dt))``,
``v^s*`` from the new nodal parameters at ``x^s*`` in the new configuration.
Inside a step (the integrator's stages) the points are carried along with
the particles **[choice]**: attached points keep their offsets to the
particle, dual-cloud points move by the interpolated particle displacement
``x^s + sum_j N_j(x^s) (x_j - x_j(t))`` (shape functions of the step's start).

Every method takes ``sim``, a read-only :class:`gsph.view.RunView` of the
run (its state, masses, options, ``dx`` and ``shape_at``); ``points(sim,
x, rho, mass, shape_particles)`` gets the evaluation's nodes.  Hooks (all
optional): ``setup(sim)`` once after the particles exist;
``pre_step(sim, t, dt)`` before and ``post_step(sim, t, dt)`` after every
time step (a variant whose
points move advances them here); ``state() -> dict[str, ndarray]`` and
``load_state(dict)`` for the checkpoint/restart files; ``summary() -> dict``
figures for ``summary.json``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import forces
from .cells import dual_cloud, lattice_origin, occupied_cells, voronoi_areas
from .shape import ShapeFunctions


@dataclass
class QuadraturePoints:
    shape: ShapeFunctions    # N_i(x_k), grad N_i(x_k) (rows k, columns i)
    weights: np.ndarray      # W_k
    density: np.ndarray      # rho_k
    position: np.ndarray | None = None   # x_k (for checks and output)


# ----------------------------------------------------------------- helpers
def _option(sim, name: str):
    """``sim.opts[name]`` or the declared default of ``-gsph_<name>``."""
    if name in sim.opts:
        return sim.opts[name]
    from . import options
    return options.table()["gsph_" + name].default


def shape_at(sim, xq, x, rho) -> ShapeFunctions:
    """Shape functions of the fluid particles (positions ``x``, densities
    ``rho``) at the points ``xq`` (14)/(15), boundary nodes and periodic
    images included: :meth:`gsph.view.RunView.shape_at`."""
    return sim.shape_at(xq, x, rho)


def _nodal(sf: ShapeFunctions, u, which: int) -> np.ndarray:
    """Particle values followed by the fixed boundary nodes' (if any)."""
    u = np.asarray(u, dtype=float)
    if sf.fixed is not None:
        u = np.concatenate([u, np.asarray(sf.fixed[which], dtype=float).reshape(
            (-1,) + u.shape[1:])])
    return np.ascontiguousarray(u)


def interpolated_density(sf: ShapeFunctions, rho) -> np.ndarray:
    """(49) ``rho_k = sum_j N_j(x_k) rho_j``."""
    return forces.interpolate(sf.indptr, sf.indices, sf.N,
                              _nodal(sf, rho, 0)[:, None])[:, 0]


def interpolated_velocity(sf: ShapeFunctions, v) -> np.ndarray:
    """(48) ``v^s = sum_j v_j N_j(x^s)``."""
    return forces.interpolate(sf.indptr, sf.indices, sf.N, _nodal(sf, v, 1))


def _concat_shape(a: ShapeFunctions, b: ShapeFunctions) -> ShapeFunctions:
    """Rows of ``a`` followed by the rows of ``b`` (same columns)."""
    ip = np.concatenate([a.indptr, b.indptr[1:] + a.indptr[-1]]).astype(np.int32)
    return ShapeFunctions(ip, np.concatenate([a.indices, b.indices]),
                          np.concatenate([a.N, b.N]), np.concatenate([a.dNx, b.dNx]),
                          np.concatenate([a.dNy, b.dNy]),
                          np.concatenate([a.fallback, b.fallback]),
                          a.fixed if a.fixed is not None else b.fixed)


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
        return xs_ref + forces.interpolate(sf.indptr, sf.indices, sf.N,
                                           np.ascontiguousarray(d))

    def _end_step(self, sim, dt) -> np.ndarray:
        """(48) by the trapezoidal rule; returns the new point positions."""
        _, xs, _, vs = self._reference(sim)
        x, v, rho = sim.state()
        pred = xs + dt * vs
        vs_new = interpolated_velocity(shape_at(sim, pred, x, rho), v)
        self._ref = None
        return xs + 0.5 * dt * (vs + vs_new)


# --------------------------------------------------------------- variants
class NodalQuadrature:
    """Nodal integration (41)-(44): the points are the particles and
    ``W_k = V_k = M_k / rho_k``; the particle shape functions are reused."""

    name = "nodal"

    def points(self, sim, x, rho, mass, shape_particles: ShapeFunctions) -> QuadraturePoints:
        return QuadraturePoints(shape_particles, mass / rho, np.asarray(rho),
                                np.asarray(x))


class BackgroundQuadrature:
    """Background integration cells (45)-(47): square cells of side ``dx``
    (the case's particle spacing) on a grid aligned with the initial lattice,
    every cell holding at least one particle, each with ``g x g`` Gauss
    points (``-gsph_quadrature_background_order g``, 1-3), weight = Gauss
    weight x cell area.  Rebuilt from the occupied cells at every evaluation
    (method.md's [choice]).

    ``sum_k W_k`` is the area of the occupied cells: equal to the fluid
    volume ``sum_i V_i`` for the initial lattice, but not afterwards: where
    the flow stretches the particle distribution beyond one cell per
    particle, empty cells open inside the fluid and the quadrature misses
    their area (where it is compressed, cells of the free surface hold more
    than one particle).  The paper calls this variant unsuitable for
    Lagrangian SPH; it is a reference."""

    name = "background"

    def setup(self, sim):
        self.order = int(_option(sim, "quadrature_background_order"))
        if self.order not in (1, 2, 3):
            raise ValueError(f"-gsph_quadrature_background_order {self.order}: "
                             "valid choices: 1, 2, 3")
        self.cell = sim.dx
        x, _, _ = sim.state()
        self.origin = lattice_origin(x, self.cell)
        g, w = np.polynomial.legendre.leggauss(self.order)
        u = 0.5 * (g + 1.0)                       # Gauss abscissae in [0, 1]
        U, V = np.meshgrid(u, u, indexing="ij")
        self.local = np.column_stack([U.ravel(), V.ravel()])
        self.local_w = (np.outer(w, w).ravel() / 4.0) * self.cell ** 2
        self.n_points = 0
        self.area = 0.0

    def points(self, sim, x, rho, mass, shape_particles: ShapeFunctions) -> QuadraturePoints:
        if not hasattr(self, "origin"):
            self.setup(sim)
        cells = occupied_cells(x, self.origin, self.cell)
        xq = (self.origin + self.cell * (cells[:, None, :] + self.local[None]))
        xq = xq.reshape(-1, 2)
        wq = np.tile(self.local_w, len(cells))
        sf = shape_at(sim, xq, x, rho)
        self.n_points = len(xq)
        self.area = float(wq.sum())
        return QuadraturePoints(sf, wq, interpolated_density(sf, rho), xq)  # (49)

    def summary(self) -> dict:
        return {"quadrature_points": self.n_points,
                "quadrature_background_area": self.area}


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
        ns = int(_option(sim, "quadrature_attached_points"))
        m = math.isqrt(ns)
        if ns < 1 or m * m != ns:
            raise ValueError(f"-gsph_quadrature_attached_points {ns}: valid "
                             "choices: 1, 4, 9, 16 (an m x m sub-lattice)")
        self.motion = _option(sim, "quadrature_attached_motion")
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
        x, _, rho = sim.state()
        dx = sim.dx
        self.origin = lattice_origin(x, dx)
        self.cells = occupied_cells(x, self.origin, dx)
        xs, area, _ = dual_cloud(self.cells, self.origin, dx)
        self.xs, self.ms = xs, self._initial_masses(sim, xs, area)
        self._ref = None
        self.volume = float(area.sum())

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
        self.origin = lattice_origin(x, dx)
        self.cells = occupied_cells(x, self.origin, dx)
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
        return QuadraturePoints(_concat_shape(shape_particles, sf),
                                np.concatenate([wp, ws]),
                                np.concatenate([np.asarray(rho), rs]),
                                np.concatenate([np.asarray(x), xq]))

    def summary(self) -> dict:
        s = super().summary()
        s["quadrature_points"] += len(self.ratio)
        return s


QUADRATURES = {"nodal": NodalQuadrature, "background": BackgroundQuadrature,
               "attached": AttachedQuadrature,
               "stress_points": StressPointQuadrature,
               "nodal_stress": NodalStressQuadrature}


def make_quadrature(name: str):
    try:
        return QUADRATURES[name]()
    except KeyError:
        raise ValueError(f"-gsph_quadrature {name!r}: unknown; valid choices: "
                         + ", ".join(QUADRATURES)) from None
