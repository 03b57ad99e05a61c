"""Pair dissipation: the dissipative part of a Riemann solver between nodes.

Zhang, Hu & Adams (2017) replace the pair pressure of SPH by the solution of
a one-dimensional Riemann problem along each pair ``i, j`` (left state
``i``, right ``j``, ``e_ij = (x_j - x_i)/r_ij``, ``U_L = v_i . e_ij``,
``U_R = v_j . e_ij``):

    P* = (rho_L p_R + rho_R p_L)/(rho_L + rho_R)
         + beta rho_L rho_R (U_L - U_R)/(rho_L + rho_R),
    beta = min(eta max(U_L - U_R, 0), c),

with the limiter ``eta`` (3 in their paper) and the sound speed ``c``: the
linearised (Roe) solver's dissipation ``rho c dU/2`` where the pair
approaches fast, quadratic in ``dU`` where it approaches slowly, none where
it separates.  Its momentum equation is ``dv_i/dt = -2 sum_j m_j P*/(rho_i
rho_j) grad_i W_ij``.

The Galerkin form has its pressure from the stress at the quadrature
points (60)-(68); what it lacks is the second term.  With nodal quadrature
a velocity mode that alternates from node to node is invisible to the
linear MLS gradient (the fit averages it out), and such modes are what
rings where a front hits a wall.  :func:`forces` adds the second term as a
force between velocity parameters,

    F_ij = -2 m_i m_j beta (U_L - U_R)/(rho_i + rho_j) grad_i W(x_i - x_j),

which is antisymmetric (``F_ji = -F_ij``: momentum is kept exactly, and no
force reaches a wall), dissipative (the power ``sum_i F_i . v_i`` is
``sum_pairs 2 m_i m_j beta dU^2 W'(r)/(rho_i + rho_j) <= 0``) and zero on any
rigid motion (``(v_i - v_j) . (x_i - x_j) = 0``).  ``-gsph_riemann eta``
turns it on (0: off); the pairs are those of the particle shape functions,
the fluid particles' alone.
"""
from __future__ import annotations

import numpy as np

from .monitor import timed
from .ops import for_dim


def forces(sf, x, v, vol, rho, n_rows, n_fluid, h, kernel_id, eta, c0, periods):
    """``sum_j F_ij`` on each of the first ``n_rows`` rows of the particle
    shape functions ``sf`` (their CSR pairs), over the columns ``j <
    n_fluid`` (the particles): ``x``, ``v``, ``vol``, ``rho`` of the
    particles (owned, then halo), ``c0`` the sound speed of (64)."""
    ops = for_dim(x.shape[1]).dissipation
    with timed("gsph.dissipation"):
        return ops.pair_forces(sf.indptr, sf.indices, x, v, vol, rho, n_rows,
                               n_fluid, h, kernel_id, eta, c0, periods)
