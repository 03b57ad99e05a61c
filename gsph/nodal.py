"""The nodal-quadrature evaluation in one compiled pass over the particles.

With nodal quadrature (41)-(44) the quadrature points are the particles
(``W_k = M_k / rho_k``) and the particle shape functions serve the forces
and the rates alike.  :func:`nodal_pass` therefore does, point after point,
what :func:`gsph.shape.shape_functions`, :func:`gsph.forces.galerkin_forces_materials`
and :func:`gsph.forces.particle_rates` do in three passes:

- the shape functions of the point (1), Shepard or (8)-(15), by the same
  row routine :func:`gsph.shape._row`;
- the velocity gradient (31)/(62), the Tait pressure (64) and the stress
  (60)-(62), the internal (67) and body (68) forces and the row-sum mass (56);
- the interpolated velocity (75) and the density rate (70);

the last two by the per-point terms of :mod:`gsph.pointwise`, which the
three-pass kernels use too: the sums are theirs, term for term.

The gradients of a point live in a scratch row while its forces are
summed, so only ``N`` (12 bytes per pair with its column) is kept along
the CSR: 16 bytes per pair less memory than storing ``grad N``, and the
functions are read from cache rather than memory.  ``gradients=True`` keeps
them as well (the leapfrog's drift uses them again).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .pointwise import (add_forces_and_mass, density_gradient, density_rate,
                        newtonian_stress, tait_pressure, velocity_terms)
from .shape import SHAPES, WEIGHTS, ShapeFunctions, _row, row_buffers


@numba.njit(cache=True, fastmath=True)
def _nodal_pass(xs, vol, indptr, indices, h, kid, shape, weight, cond_max, grad_max,
                gradients, v, rho, rho0q, kappaq, gamma, muq, gx, gy, n_nodes,
                zeta_per_rho, p_back, grad_rho, slope, grad_v):
    nq = indptr.shape[0] - 1
    N, dNx, dNy = row_buffers(indptr, indices.shape[0], gradients)
    fallback = np.zeros(nq, dtype=np.int8)
    f = np.zeros((n_nodes, 2))
    lumped = np.zeros(n_nodes)
    pq = np.empty(nq)
    vhat = np.zeros((nq, 2))
    drho = np.zeros(nq)
    G = np.zeros((nq if grad_rho else 0, 2))
    L = np.zeros((nq if grad_v else 0, 4))
    ih = 1.0 / h
    for k in range(nq):
        a = indptr[k]
        b = indptr[k + 1]
        o = 0 if gradients else a
        if b > a:
            fallback[k] = _row(xs[k, 0], xs[k, 1], xs, vol, indices, a, b, h, ih,
                               kid, shape, weight, cond_max, grad_max, N, dNx, dNy, o)
        s0, s1, div, l00, l01, l10, l11 = velocity_terms(indices, a, b, N, dNx, dNy,
                                                          o, v)   # (75), (70), (31)/(62)
        if grad_rho:      # the delta-SPH term's G (gsph.diffusion)
            g0, g1 = density_gradient(indices, a, b, dNx, dNy, o, xs, rho, rho0q, slope,
                                      gx, gy, k, nq, 0.0, 0.0)
            G[k, 0] = g0
            G[k, 1] = g1
        if grad_v:        # the shifting's transport term (gsph.shifting)
            L[k, 0] = l00
            L[k, 1] = l01
            L[k, 2] = l10
            L[k, 3] = l11
        rk = rho[k]
        vhat[k, 0] = s0
        vhat[k, 1] = s1
        drho[k] = density_rate(rk, div)                                   # (70)
        pk = tait_pressure(rk, rho0q[k], kappaq[k], gamma) + p_back       # (64)
        pq[k] = pk
        s00, s01, s11 = newtonian_stress(l00, l01, l10, l11, pk, muq[k],
                                         zeta_per_rho, rk)                # (60)-(62)
        # W_k = M_k / rho_k (41); (67), (68), (56)
        add_forces_and_mass(f, lumped, indices, a, b, N, dNx, dNy, o, s00, s01, s11,
                            vol[k], rk, gx, gy)
    if not gradients:
        return N, dNx[:0], dNy[:0], fallback, f, lumped, pq, vhat, drho, G, L
    return N, dNx, dNy, fallback, f, lumped, pq, vhat, drho, G, L


def nodal_pass(xs, vol, indptr, indices, h, kernel_id, shape, weight, cond_max,
               v, rho, rho0q, kappaq, gamma, muq, gravity, zeta_per_rho=0.0,
               p_back=0.0, gradients=False, slope=None, grad_v=False,
               grad_max=math.inf):
    """Shape functions, forces, row-sum mass and rates of nodal quadrature.

    ``xs``, ``vol``: the nodes (the ``nq = len(indptr) - 1`` particles
    first, whose volumes are the weights ``W_k``, then any fixed boundary
    nodes); ``indptr``, ``indices``: each particle's neighbour nodes;
    ``v``: every node's velocity parameters; ``rho``, ``rho0q``, ``kappaq``,
    ``muq``: the particles' density and material.  Returns the shape
    functions (``dNx``/``dNy`` None unless ``gradients``), the nodal forces
    and row-sum masses (one row per node), the particles' pressure,
    interpolated velocity and density rate; given the hydrostatic
    ``slope`` of :func:`gsph.diffusion.hydrostatic_slopes` also the density
    gradient ``G`` of the delta-SPH term (:mod:`gsph.diffusion`), else an
    empty array; with ``grad_v`` the velocity gradients ``L`` (31)/(62) at
    the particles, rows ``(L_00, L_01, L_10, L_11)`` (else empty).
    """
    nq = indptr.shape[0] - 1
    N, dNx, dNy, fb, f, lumped, pq, vhat, drho, G, L = _nodal_pass(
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
        float(gravity[1]), len(xs), float(zeta_per_rho), float(p_back), slope is not None,
        np.zeros(0) if slope is None else slope, bool(grad_v))
    sf = ShapeFunctions(indptr, indices, N, dNx if gradients else None,
                        dNy if gradients else None, fb)
    return sf, f, lumped, pq, vhat, drho, G, L
