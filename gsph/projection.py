"""One pressure projection (Chorin; Cummins & Rudman 1999) on the Galerkin
MLS operators of :mod:`gsph.pressure`.

Given an intermediate velocity ``u*`` at the quadrature points (nodal
quadrature: the particles), the pressure parameters solve::

    K p = D u* / dt,   K = D rho^-1 G,   p_i = p_s on the free-surface rows,

and the corrected velocity is ``u = u* - dt rho^-1 G p``.  Because K is
exactly ``D rho^-1 G``, ``D u = 0`` holds on every free row to the KSP's
tolerance: the projection is the W-orthogonal projection onto the fields
whose weak divergence vanishes there, so it is idempotent (a field it
produced comes back unchanged) and never adds kinetic energy
``sum_k W_k |u_k|^2``.  The wall condition is the weak form's natural one:
``D`` carries ``u . n`` at the end of the fluid's support, so the
projection also removes the velocity into a wall, and a fluid at rest under
gravity gets the hydrostatic pressure exactly (linear MLS reproduces the
linear field).

The free surface carries the same natural term, ``int N_i u . n`` over
the surface for every row whose support reaches it, so the projection
there also damps the motion normal to the surface (docs/projection.md
measures it): this is why no time scheme is built on it yet.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pressure import (PressureSolver, point_rows, corrected_divergence, dirichlet_rhs, gradient,
                       weak_divergence)


@dataclass
class Projected:
    """One projection's result and diagnostics."""
    velocity: np.ndarray       # u = u* - dt rho^-1 G p at the points
    pressure: np.ndarray       # the parameters p_j
    iterations: int
    residual: float            # the KSP's final residual over |b|
    divergence: float          # max over the free rows of dt |D u|_i / m_i


def project(sf, W, rho, u_star, dt: float, fixed, p_fixed, solver: PressureSolver,
            guess=None, xi=None, penalty: float = 0.0) -> Projected:
    """The projection of ``u_star`` (points x dim) with the shape functions
    ``sf`` at the points (stored gradients), weights ``W`` and densities
    ``rho`` there, over as many nodes as points (nodal quadrature); the
    ``fixed`` nodes (a mask) take the pressures ``p_fixed``; ``xi``: the
    test functions' gradient correction (None: the symmetric K);
    ``penalty``: beta of the parameters' value penalty
    (:func:`gsph.pressure.value_weights`)."""
    n = sf.n_points
    fixed = np.asarray(fixed, dtype=bool)
    ptr, ind, val, scale = solver.assemble(sf, W / rho, fixed, n, xi=xi, penalty=penalty)
    div = ((lambda u: weak_divergence(sf, W, u, n)) if xi is None else
           (lambda u: corrected_divergence(sf, W, u, n, xi)))
    du = div(u_star)
    b = dirichlet_rhs(ptr, ind, val, du / dt, fixed, np.asarray(p_fixed, float), n, scale)
    p = solver.solve(b, np.zeros(n) if guess is None else guess)
    u = u_star - dt * gradient(sf, p) / rho[:, None]
    return Projected(u, p, solver.iterations[-1], solver.residuals[-1],
                     divergence_error(sf, W, div(u), fixed, dt))


def divergence_error(sf, W, du, fixed, dt: float) -> float:
    """``max_i dt |D u|_i / m_i`` over the free rows, ``m_i = sum_k W_k
    N_i(x_k)``: the relative volume change of a particle's support that
    the remaining weak divergence makes in one step."""
    rows = point_rows(sf)
    m = np.bincount(sf.indices, weights=W[rows] * sf.N, minlength=len(du))[:len(du)]
    free = ~np.asarray(fixed, dtype=bool) & (m > 0)
    return float((dt * np.abs(du[free]) / m[free]).max(initial=0.0))
