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
fluid particles only (no boundary nodes, no wall particles).
"""
from __future__ import annotations

import numba
import numpy as np

from .generated.kernels2 import kernel
from .generated.pointwise2 import density_gradient, hydrostatic_difference, separation


def hydrostatic_slopes(rho, rho0, kappa, gamma, hydro=True):
    """``s`` with ``grad rho = s g`` at rest, per particle: from
    ``grad p = rho g`` and the Tait law (64),
    ``s = rho0^2/(gamma kappa) (rho/rho0)^(2 - gamma)``; zeros without the
    hydrostatic subtraction (``-gsph_delta_hydrostatic false``)."""
    if not hydro:
        return np.zeros(len(rho))
    return rho0 * rho0 / (gamma * kappa) * (rho / rho0) ** (2.0 - gamma)


@numba.njit(cache=True, fastmath=True)
def _gradients(indptr, indices, dNx, dNy, x, rho, rho0, slope, gx, gy, n_fluid, L0, L1):
    n = indptr.shape[0] - 1
    G = np.zeros((n, 2))
    for k in range(n):
        g0, g1 = density_gradient(indices, indptr[k], indptr[k + 1], dNx, dNy, 0, x,
                                  rho, rho0, slope, gx, gy, k, n_fluid, L0, L1)
        G[k, 0] = g0
        G[k, 1] = g1
    return G


def density_gradients(sf, x, rho, rho0, slope, gravity, periods):
    """``G`` of :func:`gsph.generated.pointwise2.density_gradient` at every row of the
    particle shape functions ``sf`` (stored gradients)."""
    return _gradients(sf.indptr, sf.indices, sf.dNx, sf.dNy, np.ascontiguousarray(x),
                      rho, rho0, slope, float(gravity[0]), float(gravity[1]), len(rho),
                      float(periods[0]), float(periods[1]))


@numba.njit(cache=True, fastmath=True)
def _diffusion(indptr, indices, x, rho, vol, rho0, slope, gx, gy, G, n_rows, n_fluid,
               h, kid, coef, L0, L1):
    D = np.zeros(n_rows)
    for i in range(n_rows):
        ri = rho[i]
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j >= n_fluid or j == i or rho0[j] != rho0[i]:
                continue
            d0, d1 = separation(x, i, j, L0, L1)        # x_j - x_i
            r2 = d0 * d0 + d1 * d1
            if r2 <= 0.0:
                continue
            _, wx, wy = kernel(kid, -d0, -d1, h)       # grad_i W(x_i - x_j)
            dr = rho[j] - ri - hydrostatic_difference(slope[i], slope[j], gx, gy, d0, d1)
            c = 2.0 * dr / r2
            p0 = c * d0 - (G[i, 0] + G[j, 0])
            p1 = c * d1 - (G[i, 1] + G[j, 1])
            s += (p0 * wx + p1 * wy) * vol[j]
        D[i] = coef * s
    return D


def density_diffusion(sf, x, rho, vol, rho0, slope, gravity, G, n_rows, h, kernel_id,
                      delta, c0, periods):
    """``D_i`` of the module doc for the first ``n_rows`` rows of the
    particle shape functions ``sf`` (its CSR gives the pairs; columns at or
    beyond ``len(rho)`` are boundary nodes and are skipped)."""
    return _diffusion(sf.indptr, sf.indices, np.ascontiguousarray(x), rho, vol, rho0,
                      slope, float(gravity[0]), float(gravity[1]), G, int(n_rows),
                      len(rho), float(h), int(kernel_id), float(delta * h * c0),
                      float(periods[0]), float(periods[1]))
