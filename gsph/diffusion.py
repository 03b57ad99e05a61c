"""Density diffusion in the continuity equation: the delta-SPH term.

Continuity by collocation (70) carries no dissipation, and its errors grow
at free surfaces and where particles cluster (the pressure noise of the
dam break, docs/known-problems.md).  Molteni & Colagrossi (2009) add a
diffusive term to the density rate; :func:`density_diffusion` uses the
renormalised form of Antuono et al. (2010), with the hydrostatic part
subtracted as Fourtakas et al. (2019) do so that a fluid at rest does not
drift::

    D_i = delta h c0 sum_j psi_ji . grad_i W_ij V_j,
    psi_ji = 2 (rho_j - rho_i - rho^H_ji) (x_j - x_i)/|x_j - x_i|^2 - (G_i + G_j),

with ``V_j = M_j/rho_j`` and ``G`` the gradient of the density's deviation
from rest, by the shape functions (:func:`gsph.generated.pointwise2.density_gradient`;
the linear MLS gradient is exact for a linear field, which is what the
renormalisation asks).  ``D`` vanishes for any linear density field and for
the hydrostatic one, over any neighbourhood, truncated ones included.
``psi_ij = psi_ji`` and ``grad_i W_ij = -grad_j W_ji``, so
``sum_i V_i D_i = 0``.  The sums run over pairs of one fluid (never across
an interface of two fluids, whose densities differ by their ratio) and over
fluid particles only (no boundary nodes, no wall particles), unless
``-gsph_delta_ghosts`` lets the ghost nodes in (their particles' densities
and reflected G: :meth:`gsph.regularisation.Regularisation.diffusing`), so
that next to a wall the sums are the mirrored domain's.  The sums are
compiled with the shift's, in one pass over the pairs
(``gsph/templates/stabilisers.py.in``).
"""
from __future__ import annotations

import numpy as np

from .ops import for_dim


def hydrostatic_slopes(rho, rho0, kappa, gamma, hydro=True):
    """``s`` with ``grad rho = s g`` at rest, per particle: from
    ``grad p = rho g`` and the Tait law (64),
    ``s = rho0^2/(gamma kappa) (rho/rho0)^(2 - gamma)``; zeros without the
    hydrostatic subtraction (``-gsph_delta_hydrostatic false``)."""
    if not hydro:
        return np.zeros(len(rho))
    return rho0 * rho0 / (gamma * kappa) * (rho / rho0) ** (2.0 - gamma)


def density_gradients(sf, x, rho, rho0, slope, gravity, periods=None):
    """``G`` of :func:`gsph.generated.pointwise2.density_gradient` at every
    row of the particle shape functions ``sf`` (stored gradients);
    ``periods``: the periodic lengths (None or 0: none)."""
    dim = len(gravity)
    return for_dim(dim).stabilisers.density_gradients(
        sf, x, rho, rho0, slope, gravity, periods or (0.0,) * dim)


def density_diffusion(sf, x, rho, vol, rho0, slope, gravity, G, n_rows, h, kernel_id,
                      delta, c0, periods=None):
    """``D_i`` of the module doc for the first ``n_rows`` rows of the
    particle shape functions ``sf`` (its CSR gives the pairs; columns at or
    beyond ``len(rho)`` are boundary nodes and are skipped)."""
    dim = len(gravity)
    return for_dim(dim).stabilisers.stabiliser_sums(
        sf, x, vol, rho, rho0, slope, gravity, G, n_rows, 0, h, kernel_id,
        delta * h * c0, 1.0, 1.0, 0.0, periods or (0.0,) * dim)[0]
