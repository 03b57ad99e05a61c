"""Particle rates and forces at other quadrature points in 3D (compiled loops).

:func:`particle_rates3` is
:func:`gsph.forces.particle_rates` in 3D: the leapfrog's drift.
:func:`galerkin_forces_materials3` is
:func:`gsph.forces.galerkin_forces_materials` in 3D: the forces at
quadrature points other than the particles (the boundary nodes' mirror
points, :mod:`gsph.boundary`).
"""
from __future__ import annotations

import numba
import numpy as np

from .pointwise import density_rate, tait_pressure
from .pointwise3d import add_forces_and_mass3, newtonian_stress3, velocity_terms3


@numba.njit(cache=True, fastmath=True)
def galerkin_forces_materials3(indptr, indices, N, dNx, dNy, dNz, wq, rhoq, v, rho0q,
                               kappaq, gamma, muq, gx, gy, gz, n_nodes,
                               zeta_per_rho=0.0, p_back=0.0):
    """Internal (67) and body (68) forces, row-sum lumped mass (56) and the
    quadrature-point pressure from stored shape-function gradients, each
    point of weight ``wq`` with its own material (reference density
    ``rho0q``, Tait constant ``kappaq`` (64), viscosity ``muq``): the
    per-point terms of the fused pass :func:`gsph.nodal3d.nodal_pass3`."""
    nq = indptr.shape[0] - 1
    f = np.zeros((n_nodes, 3))
    lumped = np.zeros(n_nodes)
    pq = np.empty(nq)
    for k in range(nq):
        a = indptr[k]
        b = indptr[k + 1]
        (_, _, _, _, l00, l01, l02, l10, l11, l12, l20, l21,
         l22) = velocity_terms3(indices, a, b, N, dNx, dNy, dNz, 0, v)   # (31)/(62)
        rk = rhoq[k]
        pk = tait_pressure(rk, rho0q[k], kappaq[k], gamma) + p_back       # (64)
        pq[k] = pk
        t00, t01, t02, t11, t12, t22 = newtonian_stress3(
            l00, l01, l02, l10, l11, l12, l20, l21, l22, pk, muq[k], zeta_per_rho,
            rk)                                                           # (60)-(62)
        add_forces_and_mass3(f, lumped, indices, a, b, N, dNx, dNy, dNz, 0,
                             t00, t01, t02, t11, t12, t22, wq[k], rk, gx, gy, gz)
    return f, lumped, pq


@numba.njit(cache=True, fastmath=True)
def particle_rates3(indptr, indices, N, dNx, dNy, dNz, v, rho):
    """Interpolated velocity (75) and density rate (70) at the particles,
    from stored shape-function gradients."""
    n = indptr.shape[0] - 1
    vhat = np.zeros((n, 3))
    drho = np.zeros(n)
    for i in range(n):
        t = velocity_terms3(indices, indptr[i], indptr[i + 1], N, dNx, dNy, dNz, 0, v)
        vhat[i, 0] = t[0]
        vhat[i, 1] = t[1]
        vhat[i, 2] = t[2]
        drho[i] = density_rate(rho[i], t[3])                         # (70)
    return vhat, drho
