"""The nodal-quadrature evaluation in 3D, in one compiled pass.

:func:`nodal_pass3` is :func:`gsph.nodal.nodal_pass` for points of three
coordinates: with nodal quadrature (41)-(44) the particles are the
quadrature points (``W_k = M_k / rho_k``), and point after point the pass
computes

- the shape functions (1), Shepard or (8)-(15), by the row routine
  :func:`gsph.shape3d._row3`;
- the velocity gradient (31)/(62), the Tait pressure (64), the stress
  (60)-(62), the internal (67) and body (68) forces and the row-sum mass
  (56);
- the interpolated velocity (75) and the density rate (70);

the per-point terms being those of :mod:`gsph.pointwise3d`.  As in 2D the
gradients of a point live in a scratch row while its forces are summed:
only ``N`` is kept along the CSR (``gradients=True`` keeps them too),
which in 3D saves 24 bytes per pair.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .pointwise import density_rate, tait_pressure
from .pointwise3d import (add_forces_and_mass3, density_gradient3, newtonian_stress3,
                          velocity_terms3)
from .shape import SHAPES, WEIGHTS
from .shape3d import ShapeFunctions3, _row3, row_buffers3


@numba.njit(cache=True, fastmath=True)
def _nodal_pass3(xs, vol, indptr, indices, h, kid, shape, weight, cond_max, grad_max,
                 gradients, v, rho, rho0q, kappaq, gamma, muq, gx, gy, gz, n_nodes,
                 zeta_per_rho, p_back, grad_rho, slope, grad_v):
    nq = indptr.shape[0] - 1
    N, dNx, dNy, dNz, S = row_buffers3(indptr, indices.shape[0], gradients)
    fallback = np.zeros(nq, dtype=np.int8)
    f = np.zeros((n_nodes, 3))
    lumped = np.zeros(n_nodes)
    pq = np.empty(nq)
    vhat = np.zeros((nq, 3))
    drho = np.zeros(nq)
    G = np.zeros((nq if grad_rho else 0, 3))
    L = np.zeros((nq if grad_v else 0, 9))
    ih = 1.0 / h
    for k in range(nq):
        a = indptr[k]
        b = indptr[k + 1]
        o = 0 if gradients else a
        if b > a:
            fallback[k] = _row3(xs[k, 0], xs[k, 1], xs[k, 2], xs, vol, indices, a, b, h,
                                ih, kid, shape, weight, cond_max, grad_max, N, dNx, dNy,
                                dNz, o, S)
        (s0, s1, s2, div, l00, l01, l02, l10, l11, l12, l20, l21,
         l22) = velocity_terms3(indices, a, b, N, dNx, dNy, dNz, o, v)  # (75), (70), (31)
        if grad_rho:      # the delta-SPH term's G (gsph.diffusion)
            g0, g1, g2 = density_gradient3(indices, a, b, dNx, dNy, dNz, o, xs, rho,
                                           rho0q, slope, gx, gy, gz, k, nq)
            G[k, 0] = g0
            G[k, 1] = g1
            G[k, 2] = g2
        if grad_v:        # the shifting's transport term (gsph.shifting)
            L[k, 0] = l00
            L[k, 1] = l01
            L[k, 2] = l02
            L[k, 3] = l10
            L[k, 4] = l11
            L[k, 5] = l12
            L[k, 6] = l20
            L[k, 7] = l21
            L[k, 8] = l22
        rk = rho[k]
        vhat[k, 0] = s0
        vhat[k, 1] = s1
        vhat[k, 2] = s2
        drho[k] = density_rate(rk, div)                                   # (70)
        pk = tait_pressure(rk, rho0q[k], kappaq[k], gamma) + p_back       # (64)
        pq[k] = pk
        t00, t01, t02, t11, t12, t22 = newtonian_stress3(
            l00, l01, l02, l10, l11, l12, l20, l21, l22, pk, muq[k], zeta_per_rho,
            rk)                                                           # (60)-(62)
        # W_k = M_k / rho_k (41); (67), (68), (56)
        add_forces_and_mass3(f, lumped, indices, a, b, N, dNx, dNy, dNz, o,
                             t00, t01, t02, t11, t12, t22, vol[k], rk, gx, gy, gz)
    if not gradients:
        return N, dNx[:0], dNy[:0], dNz[:0], fallback, f, lumped, pq, vhat, drho, G, L
    return N, dNx, dNy, dNz, fallback, f, lumped, pq, vhat, drho, G, L


def nodal_pass3(xs, vol, indptr, indices, h, kernel_id, shape, weight, cond_max,
                v, rho, rho0q, kappaq, gamma, muq, gravity, zeta_per_rho=0.0,
                p_back=0.0, gradients=False, slope=None, grad_v=False,
                grad_max=math.inf):
    """Shape functions, forces, row-sum mass and rates of nodal quadrature
    in 3D: the arguments and results of :func:`gsph.nodal.nodal_pass` with
    ``xs`` and ``v`` of shape (n_nodes, 3) and three components of
    ``gravity``.  Returns ``(sf, f, lumped, pq, vhat, drho, G, L)``: ``sf``
    a :class:`gsph.shape3d.ShapeFunctions3` (gradients None unless
    ``gradients``), ``f`` (n_nodes, 3), ``vhat`` and ``G`` (nq, 3), ``G``
    empty (0, 3) without ``slope``, ``L`` (nq, 9) rows
    ``(L_00, L_01, L_02, L_10, ..., L_22)`` with ``grad_v``, else (0, 9)."""
    nq = indptr.shape[0] - 1
    N, dNx, dNy, dNz, fb, f, lumped, pq, vhat, drho, G, L = _nodal_pass3(
        np.ascontiguousarray(xs, dtype=np.float64),
        np.ascontiguousarray(vol, dtype=np.float64), indptr, indices, float(h),
        int(kernel_id), SHAPES[shape] if isinstance(shape, str) else int(shape),
        WEIGHTS[weight] if isinstance(weight, str) else int(weight),
        float(cond_max), float(grad_max), bool(gradients),
        np.ascontiguousarray(v, dtype=np.float64),
        np.ascontiguousarray(rho[:nq], dtype=np.float64),
        np.ascontiguousarray(rho0q, dtype=np.float64),
        np.ascontiguousarray(kappaq, dtype=np.float64), float(gamma),
        np.ascontiguousarray(muq, dtype=np.float64), float(gravity[0]),
        float(gravity[1]), float(gravity[2]), len(xs), float(zeta_per_rho),
        float(p_back), slope is not None,
        np.zeros(0) if slope is None else np.ascontiguousarray(slope, dtype=np.float64),
        bool(grad_v))
    sf = ShapeFunctions3(indptr, indices, N, dNx if gradients else None,
                         dNy if gradients else None, dNz if gradients else None, fb)
    return sf, f, lumped, pq, vhat, drho, G, L
