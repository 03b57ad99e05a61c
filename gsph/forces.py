"""Discrete Galerkin forces, continuity and interpolation (compiled loops).

- :func:`galerkin_forces`: at each quadrature point ``k`` the velocity
  gradient from the nodal parameters (31)/(62)
  ``L_k = sum_j v_j (x) grad N_j(x_k)``, the Tait pressure (64), the Newtonian
  stress (60)-(62) ``sigma_k = -p_k I + 2 mu d'_k``, then
  internal force (67) ``f_i -= sigma_k grad N_i(x_k) W_k``,
  body force (68) ``f_i += N_i(x_k) rho_k g W_k``,
  and the row-sum lumped mass (56) ``M_i += rho_k N_i(x_k) W_k``;
  :func:`galerkin_forces_materials` the same with each quadrature point's
  own material (several fluids) -- the one compiled kernel of both.
  Its per-point terms are those of :mod:`gsph.pointwise`, as in the fused
  nodal pass (:mod:`gsph.nodal`).
- :func:`particle_rates`: interpolated velocity (72)/(75)
  ``v^_i = sum_j N_j(x_i) v_j`` and continuity by collocation (70)
  ``drho_i/dt = -rho_i sum_j v_j . grad N_j(x_i)`` (:mod:`gsph.pointwise` too).
- :func:`xsph_velocity`: XSPH (84), for comparison only.
"""
from __future__ import annotations

import numba
import numpy as np

from .kernels import kernel
from .pointwise import (add_forces_and_mass, density_rate, newtonian_stress, tait_pressure,
                        velocity_terms)


def galerkin_forces(indptr, indices, N, dNx, dNy, wq, rhoq, v, rho0, kappa,
                    gamma, mu, gx, gy, n_nodes, zeta_per_rho=0.0, p_back=0.0):
    """Internal (67) and body (68) forces, row-sum lumped mass (56) and the
    quadrature-point pressure, for one set of quadrature points (rows) of a
    single fluid: :func:`galerkin_forces_materials` with constant material
    (one compiled kernel for every caller, so results do not depend on how
    the compiler inlined it)."""
    nq = indptr.shape[0] - 1
    return galerkin_forces_materials(indptr, indices, N, dNx, dNy, wq, rhoq, v,
                                     np.full(nq, float(rho0)), np.full(nq, float(kappa)),
                                     gamma, np.full(nq, float(mu)), gx, gy, n_nodes,
                                     zeta_per_rho, p_back)


@numba.njit(cache=True, fastmath=True)
def galerkin_forces_materials(indptr, indices, N, dNx, dNy, wq, rhoq, v, rho0q,
                              kappaq, gamma, muq, gx, gy, n_nodes, zeta_per_rho=0.0,
                              p_back=0.0):
    """:func:`galerkin_forces` with each quadrature point's own material:
    reference density ``rho0q``, Tait constant ``kappaq`` (64) and viscosity
    ``muq`` (several fluids)."""
    nq = indptr.shape[0] - 1
    f = np.zeros((n_nodes, 2))
    lumped = np.zeros(n_nodes)
    pq = np.empty(nq)
    for k in range(nq):
        a = indptr[k]
        b = indptr[k + 1]
        # the rates' sums are unused here, and compiled away
        _, _, _, l00, l01, l10, l11 = velocity_terms(indices, a, b, N, dNx, dNy, 0,
                                                     v)                   # (31)/(62)
        rk = rhoq[k]
        pk = tait_pressure(rk, rho0q[k], kappaq[k], gamma) + p_back       # (64)
        pq[k] = pk
        s00, s01, s11 = newtonian_stress(l00, l01, l10, l11, pk, muq[k],
                                         zeta_per_rho, rk)                # (60)-(62)
        add_forces_and_mass(f, lumped, indices, a, b, N, dNx, dNy, 0, s00, s01, s11,
                            wq[k], rk, gx, gy)                    # (67), (68), (56)
    return f, lumped, pq


@numba.njit(cache=True, fastmath=True)
def particle_rates(indptr, indices, N, dNx, dNy, v, rho):
    """Interpolated velocity (75) and density rate (70) at the particles."""
    n = indptr.shape[0] - 1
    vhat = np.zeros((n, 2))
    drho = np.zeros(n)
    for i in range(n):
        # the velocity gradient's sums are unused here, and compiled away
        s0, s1, div, _, _, _, _ = velocity_terms(indices, indptr[i], indptr[i + 1], N,
                                                 dNx, dNy, 0, v)          # (75), (70)
        vhat[i, 0] = s0
        vhat[i, 1] = s1
        drho[i] = density_rate(rho[i], div)
    return vhat, drho


@numba.njit(cache=True, fastmath=True)
def interpolate(indptr, indices, N, u):
    """u(x_q) = sum_j N_j(x_q) u_j for a field u of shape (n, m)."""
    nq = indptr.shape[0] - 1
    m = u.shape[1]
    out = np.zeros((nq, m))
    for q in range(nq):
        for p in range(indptr[q], indptr[q + 1]):
            j = indices[p]
            for c in range(m):
                out[q, c] += N[p] * u[j, c]
    return out


@numba.njit(cache=True, fastmath=True)
def xsph_velocity(indptr, indices, x, v, rho, mass, h, kid, eps):
    """XSPH (84): v_i + eps sum_j 2 M_j/(rho_i+rho_j) (v_j - v_i) W_j(x_i)."""
    n = indptr.shape[0] - 1
    out = np.empty((n, 2))
    for i in range(n):
        s0 = s1 = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            w, _, _ = kernel(kid, x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], h)
            c = 2.0 * mass[j] / (rho[i] + rho[j]) * w
            s0 += c * (v[j, 0] - v[i, 0])
            s1 += c * (v[j, 1] - v[i, 1])
        out[i, 0] = v[i, 0] + eps * s0
        out[i, 1] = v[i, 1] + eps * s1
    return out
