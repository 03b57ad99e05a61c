"""The method's per-point terms in 3D: those of :mod:`gsph.pointwise` with
a third coordinate.

At one evaluation point ``k`` with neighbours ``indices[a:b]``, their
shape functions ``N[p]`` and gradients ``dN*[p - o]`` (``o = 0``: along
the CSR; ``o = a``: the scratch row of the fused pass, as in
:func:`gsph.shape3d._row3`):

- :func:`velocity_terms3`: the interpolated velocity (75), the divergence
  of (70) and the 3 x 3 velocity gradient (31)/(62), in one loop;
- :func:`newtonian_stress3`: the stress (60)-(62), deviator over three
  dimensions (61);
- :func:`add_forces_and_mass3`: the point's share of the internal (67)
  and body (68) forces and of the row-sum lumped mass (56);
- :func:`density_gradient3`: the delta-SPH term's density gradient.

The density rate (70) and the Tait law (64) do not depend on the
dimension: :func:`gsph.pointwise.density_rate` and
:func:`gsph.pointwise.tait_pressure` serve both.  Inlined at numba IR
level (``inline="always"``) for the reasons given in :mod:`gsph.pointwise`;
under ``fastmath`` the written order decides the rounding.  After an edit
here the kernels that inline these terms are compiled afresh
(:mod:`gsph.kernel_cache`).
"""
from __future__ import annotations

import numba


@numba.njit(inline="always", fastmath=True)
def velocity_terms3(indices, a, b, N, dNx, dNy, dNz, o, v):
    """``v^ = sum_j N_j v_j`` (75), ``div v = sum_j v_j . grad N_j`` (70)
    and ``L_ab = sum_j v_ja dN_j/dx_b`` (31)/(62) at one point; returns
    ``(v^_0, v^_1, v^_2, div v, L_00, L_01, L_02, L_10, ..., L_22)``."""
    s0 = s1 = s2 = div = 0.0
    l00 = l01 = l02 = l10 = l11 = l12 = l20 = l21 = l22 = 0.0
    for p in range(a, b):
        j = indices[p]
        gxp = dNx[p - o]
        gyp = dNy[p - o]
        gzp = dNz[p - o]
        v0 = v[j, 0]
        v1 = v[j, 1]
        v2 = v[j, 2]
        s0 += N[p] * v0
        s1 += N[p] * v1
        s2 += N[p] * v2
        div += v0 * gxp + v1 * gyp + v2 * gzp
        l00 += v0 * gxp
        l01 += v0 * gyp
        l02 += v0 * gzp
        l10 += v1 * gxp
        l11 += v1 * gyp
        l12 += v1 * gzp
        l20 += v2 * gxp
        l21 += v2 * gyp
        l22 += v2 * gzp
    return s0, s1, s2, div, l00, l01, l02, l10, l11, l12, l20, l21, l22


@numba.njit(inline="always", fastmath=True)
def newtonian_stress3(l00, l01, l02, l10, l11, l12, l20, l21, l22, p, mu,
                      zeta_per_rho, rho):
    """Newtonian stress (60)-(62) from the velocity gradient ``L``:
    ``sigma = -p I + 2 mu d' + zeta div(v) I``, ``d = (L + L^T)/2``, the
    deviator ``d' = d - tr(d)/3 I`` (61), ``zeta = zeta_per_rho rho``;
    returns the six ``(s00, s01, s02, s11, s12, s22)``."""
    tr = l00 + l11 + l22
    tr3 = tr / 3.0
    bulk = zeta_per_rho * rho * tr
    s00 = -p + 2.0 * mu * (l00 - tr3) + bulk
    s11 = -p + 2.0 * mu * (l11 - tr3) + bulk
    s22 = -p + 2.0 * mu * (l22 - tr3) + bulk
    s01 = mu * (l01 + l10)
    s02 = mu * (l02 + l20)
    s12 = mu * (l12 + l21)
    return s00, s01, s02, s11, s12, s22


@numba.njit(inline="always", fastmath=True)
def add_forces_and_mass3(f, lumped, indices, a, b, N, dNx, dNy, dNz, o,
                         s00, s01, s02, s11, s12, s22, w, rho, gx, gy, gz):
    """Add the share of a point of weight ``w`` (41) to its neighbours
    ``i``: ``f_i -= sigma grad N_i w`` (67), ``f_i += N_i rho g w`` (68)
    and ``M_i += rho N_i w`` (56)."""
    bx = rho * gx * w
    by = rho * gy * w
    bz = rho * gz * w
    rw = rho * w
    for p in range(a, b):
        i = indices[p]
        gxp = dNx[p - o]
        gyp = dNy[p - o]
        gzp = dNz[p - o]
        f[i, 0] += -(s00 * gxp + s01 * gyp + s02 * gzp) * w + N[p] * bx
        f[i, 1] += -(s01 * gxp + s11 * gyp + s12 * gzp) * w + N[p] * by
        f[i, 2] += -(s02 * gxp + s12 * gyp + s22 * gzp) * w + N[p] * bz
        lumped[i] += rw * N[p]


@numba.njit(inline="always", fastmath=True)
def hydrostatic_difference3(s_i, s_j, gx, gy, gz, d0, d1, d2):
    """``rho^H_j - rho^H_i`` at rest for ``x_j - x_i = (d0, d1, d2)``, as
    :func:`gsph.pointwise.hydrostatic_difference`: the pair's mean slope,
    so that the difference is antisymmetric."""
    return 0.5 * (s_i + s_j) * (gx * d0 + gy * d1 + gz * d2)


@numba.njit(inline="always", fastmath=True)
def density_gradient3(indices, a, b, dNx, dNy, dNz, o, x, rho, rho0, slope,
                      gx, gy, gz, k, n_fluid):
    """``G_k = sum_j (rho_j - rho_k - rho^H_jk) grad N_j(x_k)`` over the
    fluid columns ``j < n_fluid`` of ``k``'s own fluid, as
    :func:`gsph.pointwise.density_gradient` (no periodic images in 3D)."""
    g0 = g1 = g2 = 0.0
    rk = rho[k]
    for p in range(a, b):
        j = indices[p]
        if j >= n_fluid or rho0[j] != rho0[k]:
            continue
        d0 = x[j, 0] - x[k, 0]
        d1 = x[j, 1] - x[k, 1]
        d2 = x[j, 2] - x[k, 2]
        dr = rho[j] - rk - hydrostatic_difference3(slope[k], slope[j], gx, gy, gz,
                                                   d0, d1, d2)
        g0 += dr * dNx[p - o]
        g1 += dr * dNy[p - o]
        g2 += dr * dNz[p - o]
    return g0, g1, g2
