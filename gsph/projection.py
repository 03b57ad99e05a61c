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
    volume_rate: np.ndarray | None = None   # (D u)_i / m_i, owned rows (0 on fixed ones)


@dataclass
class Ranks:
    """The rows of one rank among several: the first ``n_own`` nodes and
    points are its own, ``columns`` the nodes' global numbers (of
    ``n_global``); ``exchange`` takes one value per owned row to the rows
    with the halo's, ``reduce_max`` a number to its maximum over the ranks."""
    n_own: int
    columns: np.ndarray
    n_global: int
    exchange: object
    reduce_max: object


def project(sf, W, rho, u_star, dt: float, fixed, p_fixed, solver: PressureSolver,
            guess=None, xi=None, penalty: float = 0.0, ranks: Ranks | None = None
            ) -> Projected:
    """The projection of ``u_star`` (points x dim) with the shape functions
    ``sf`` at the points (stored gradients), weights ``W`` and densities
    ``rho`` there, over as many nodes as points (nodal quadrature); the
    ``fixed`` nodes (a mask) take the pressures ``p_fixed``; ``xi``: the
    test functions' gradient correction (None: the symmetric K);
    ``penalty``: beta of the parameters' value penalty
    (:func:`gsph.pressure.value_weights`).  On several ranks (``ranks``)
    the arrays hold the owned rows and the halo's, and the result the
    owned rows'."""
    n = sf.n_points
    nr = n if ranks is None else ranks.n_own
    fixed = np.asarray(fixed, dtype=bool)
    cols = None if ranks is None else ranks.columns
    ptr, ind, val, scale = solver.assemble(
        sf, W / rho, fixed, n, rows=nr, columns=cols,
        n_global=None if ranks is None else ranks.n_global, xi=xi, penalty=penalty)
    div = ((lambda u: weak_divergence(sf, W, u, n)) if xi is None else
           (lambda u: corrected_divergence(sf, W, u, n, xi)))
    du = div(u_star)[:nr]
    b = dirichlet_rhs(ptr, ind, val, du / dt, fixed, np.asarray(p_fixed, float), nr, scale)
    p = solver.solve(b, np.zeros(nr) if guess is None else guess)
    p_all = p if ranks is None else ranks.exchange(p)
    u = u_star[:nr] - dt * gradient(sf, p_all)[:nr] / rho[:nr, None]
    u_all = u if ranks is None else ranks.exchange(u)
    rate = volume_rate(sf, W, div(u_all)[:nr], fixed[:nr])
    err = float(dt * np.abs(rate).max(initial=0.0))
    if ranks is not None:
        err = ranks.reduce_max(err)
    return Projected(u, p, solver.iterations[-1], solver.residuals[-1], err, rate)


def volume_rate(sf, W, du, fixed) -> np.ndarray:
    """``(D u)_i / m_i``, ``m_i = sum_k W_k N_i(x_k)``, on the free rows (0
    on the fixed ones): the relative rate at which the weak divergence
    changes the volume of a particle's support."""
    rows = point_rows(sf)
    n = len(du)
    m = np.bincount(sf.indices, weights=W[rows] * sf.N, minlength=n)[:n]
    free = ~np.asarray(fixed, dtype=bool) & (m > 0)
    out = np.zeros(n)
    out[free] = du[free] / m[free]
    return out
