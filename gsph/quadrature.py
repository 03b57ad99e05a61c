"""Quadrature of the weak form (method.md section 4): points + weights.

Every integral is a sum over quadrature points ``k`` with weights ``W_k``:
``m_ij = sum_k rho_k N_i(x_k) N_j(x_k) W_k`` (42)/(45),
``f_i^int = -sum_k sigma_k grad N_i(x_k) W_k`` (43)/(46)/(67),
``f_i^ext = sum_k N_i(x_k) b_k W_k`` (44)/(47)/(68).
A variant supplies the points, their weights and densities and the shape
functions there; the mass matrix and the forces use the same code for all
(``galerkin_forces`` of :mod:`gsph.ops`, :func:`gsph.mass.consistent_mass_csr`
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

from dataclasses import dataclass

import numpy as np

from .cells import lattice_origin, occupied_cells
from .interpolation import interpolate
from .shape_functions import ShapeFunctions
from .view import writeable


@dataclass
class QuadraturePoints:
    shape: ShapeFunctions    # N_i(x_k), grad N_i(x_k) (rows k, columns i)
    weights: np.ndarray      # W_k
    density: np.ndarray      # rho_k
    position: np.ndarray | None = None   # x_k (for checks and output)


# ----------------------------------------------------------------- helpers
def run_option(sim, name: str):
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
    return np.ascontiguousarray(writeable(u))


def interpolated_density(sf: ShapeFunctions, rho) -> np.ndarray:
    """(49) ``rho_k = sum_j N_j(x_k) rho_j``."""
    return interpolate(sf.indptr, sf.indices, sf.N,
                              _nodal(sf, rho, 0)[:, None])[:, 0]


def interpolated_velocity(sf: ShapeFunctions, v) -> np.ndarray:
    """(48) ``v^s = sum_j v_j N_j(x^s)``."""
    return interpolate(sf.indptr, sf.indices, sf.N, _nodal(sf, v, 1))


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
        self.order = int(run_option(sim, "quadrature_background_order"))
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
