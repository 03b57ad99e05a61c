"""The method's per-point terms: one implementation for every kernel.

At one evaluation point ``k`` with neighbours ``indices[a:b]`` and their
shape functions ``N[p]``, ``dNx[p - o]``, ``dNy[p - o]`` (``o = 0``: the
gradients stored along the CSR; ``o = a``: the scratch row of the fused
nodal pass, as in :func:`gsph.shape._row`):

- :func:`velocity_terms`: the interpolated velocity (75), the divergence
  of (70) and the velocity gradient (31)/(62), in one loop over the row;
- :func:`density_rate`: continuity by collocation (70);
- :func:`tait_pressure`: the Tait law (64);
- :func:`newtonian_stress`: the stress (60)-(62);
- :func:`add_forces_and_mass`: the point's share of the internal (67) and
  body (68) forces and of the row-sum lumped mass (56).

:func:`gsph.nodal.nodal_pass` (one pass) and :mod:`gsph.forces` (three
passes) take their physics from here, so the two paths cannot drift apart.
The terms are inlined at numba IR level (``inline="always"``), so each
kernel computes what it did with the terms written out, to the
bit: the three-pass kernels use part of :func:`velocity_terms` and the
compiler drops the rest.  Called as compiled functions instead, they
changed the last bits of both paths (multiplies and adds contract into
FMAs otherwise) and the three-pass kernels computed every sum.  Under
``fastmath`` the written order of the operations decides the rounding:
keep it.  numba caches a kernel against its own file only; the kernels
that inline these terms are compiled afresh after an edit here because
the cache is keyed by all the package's sources (:mod:`gsph.kernel_cache`).
"""
from __future__ import annotations

import numba


@numba.njit(inline="always", fastmath=True)
def velocity_terms(indices, a, b, N, dNx, dNy, o, v):
    """``v^ = sum_j N_j v_j`` (75), ``div v = sum_j v_j . grad N_j`` (70)
    and ``L_ab = d v_a / d x_b = sum_j v_ja dN_j/dx_b`` (31)/(62) at one
    point; returns ``(v^_0, v^_1, div v, L_00, L_01, L_10, L_11)``."""
    s0 = s1 = div = 0.0
    l00 = l01 = l10 = l11 = 0.0
    for p in range(a, b):
        j = indices[p]
        gxp = dNx[p - o]
        gyp = dNy[p - o]
        s0 += N[p] * v[j, 0]
        s1 += N[p] * v[j, 1]
        div += v[j, 0] * gxp + v[j, 1] * gyp
        l00 += v[j, 0] * gxp
        l01 += v[j, 0] * gyp
        l10 += v[j, 1] * gxp
        l11 += v[j, 1] * gyp
    return s0, s1, div, l00, l01, l10, l11


@numba.njit(inline="always", fastmath=True)
def density_rate(rho, div):
    """Continuity by collocation (70): ``drho/dt = -rho div v``."""
    return -rho * div


@numba.njit(inline="always", fastmath=True)
def tait_pressure(rho, rho0, kappa, gamma):
    """Tait equation of state (64): ``p = kappa [(rho/rho0)^gamma - 1]``."""
    return kappa * ((rho / rho0) ** gamma - 1.0)


@numba.njit(inline="always", fastmath=True)
def newtonian_stress(l00, l01, l10, l11, p, mu, zeta_per_rho, rho):
    """Newtonian stress (60)-(62) from the velocity gradient ``L``:
    ``sigma = -p I + 2 mu d' + zeta div(v) I`` with ``d = (L + L^T)/2``,
    the deviator ``d' = d - tr(d)/2 I`` (61) and the optional bulk
    viscosity ``zeta = zeta_per_rho rho``; returns ``(s00, s01, s11)``."""
    tr2 = 0.5 * (l00 + l11)
    bulk = zeta_per_rho * rho * (l00 + l11)
    s00 = -p + 2.0 * mu * (l00 - tr2) + bulk
    s11 = -p + 2.0 * mu * (l11 - tr2) + bulk
    s01 = mu * (l01 + l10)
    return s00, s01, s11


@numba.njit(inline="always", fastmath=True)
def add_forces_and_mass(f, lumped, indices, a, b, N, dNx, dNy, o, s00, s01, s11,
                        w, rho, gx, gy):
    """Add the share of a point of weight ``w`` (41) to its neighbours
    ``i``: the internal force (67) ``f_i -= sigma grad N_i w``, the body
    force (68) ``f_i += N_i rho g w`` and the row-sum mass (56)
    ``M_i += rho N_i w``."""
    bx = rho * gx * w
    by = rho * gy * w
    rw = rho * w
    for p in range(a, b):
        i = indices[p]
        gxp = dNx[p - o]
        gyp = dNy[p - o]
        f[i, 0] += -(s00 * gxp + s01 * gyp) * w + N[p] * bx
        f[i, 1] += -(s01 * gxp + s11 * gyp) * w + N[p] * by
        lumped[i] += rw * N[p]


@numba.njit(inline="always", fastmath=True)
def separation(x, i, j, L0, L1):
    """``x_j - x_i``, by the nearest periodic image where a period ``L`` is
    > 0 (the columns of periodic images map back to their particle)."""
    d0 = x[j, 0] - x[i, 0]
    d1 = x[j, 1] - x[i, 1]
    if L0 > 0.0:
        d0 -= L0 * round(d0 / L0)
    if L1 > 0.0:
        d1 -= L1 * round(d1 / L1)
    return d0, d1


@numba.njit(inline="always", fastmath=True)
def hydrostatic_difference(s_i, s_j, gx, gy, d0, d1):
    """``rho^H_j - rho^H_i`` of a fluid at rest (Fourtakas et al. 2019) for
    ``x_j - x_i = (d0, d1)``: ``grad rho = s(rho) g`` with the slopes ``s``
    of :func:`gsph.diffusion.hydrostatic_slopes`, their mean over the pair
    so that the difference is antisymmetric."""
    return 0.5 * (s_i + s_j) * (gx * d0 + gy * d1)


@numba.njit(inline="always", fastmath=True)
def density_gradient(indices, a, b, dNx, dNy, o, x, rho, rho0, slope, gx, gy, k,
                     n_fluid, L0, L1):
    """The shape-function gradient at particle ``k`` of its density's
    deviation from rest, ``G_k = sum_j (rho_j - rho_k - rho^H_jk) grad N_j(x_k)``
    over the fluid columns ``j < n_fluid`` of ``k``'s own fluid (``slope``
    zero: ``rho^H = 0``).  With linear MLS it is exact for a linear field:
    the renormalised gradient of the delta-SPH term (Antuono et al. 2010)."""
    g0 = g1 = 0.0
    rk = rho[k]
    for p in range(a, b):
        j = indices[p]
        if j >= n_fluid or rho0[j] != rho0[k]:
            continue
        d0, d1 = separation(x, k, j, L0, L1)
        dr = rho[j] - rk - hydrostatic_difference(slope[k], slope[j], gx, gy, d0, d1)
        g0 += dr * dNx[p - o]
        g1 += dr * dNy[p - o]
    return g0, g1
