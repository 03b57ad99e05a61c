"""The stabilising terms in 3D: delta-SPH density diffusion and the
Fickian particle shift.

The physics and its identities are those of :mod:`gsph.diffusion` (the
renormalised term of Antuono et al. with the hydrostatic part subtracted)
and :mod:`gsph.shifting` (Sun et al.'s shift, its surface and wall rules);
this module holds their compiled kernels with a third coordinate, on the
CSR structure of :class:`gsph.shape_functions.ShapeFunctions` and the kernels of
:func:`gsph.generated.kernels3.kernel`.  Across a periodic side ``x_j - x_i``
is taken to the nearest image, as in 2D.  In 3D the bulk value of
``div r = tr(B)`` is 3, so the surface measure is ``tr(B)/3``.

Kernels of their own rather than a dimension argument of the 2D ones: the
2D loops are inlined and cached against their files, and a third
component there would cost them work they never use.
:func:`transport_acceleration` is the one piece written for both
dimensions, as it is a small numpy product.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .generated.kernels3 import kernel, kernel_row
from .generated.pointwise3 import density_gradient, hydrostatic_difference, velocity_terms
from .shifting import CLOSE, close_weight, tensile_weight


@numba.njit(cache=True, fastmath=True)
def _gradients3(indptr, indices, dNx, dNy, dNz, x, rho, rho0, slope, gx, gy, gz, n_fluid,
                L0, L1, L2):
    n = indptr.shape[0] - 1
    G = np.zeros((n, 3))
    for k in range(n):
        G[k, 0], G[k, 1], G[k, 2] = density_gradient(
            indices, indptr[k], indptr[k + 1], dNx, dNy, dNz, 0, x, rho, rho0, slope,
            gx, gy, gz, k, n_fluid, L0, L1, L2)
    return G


def density_gradients3(sf, x, rho, rho0, slope, gravity, periods=(0.0, 0.0, 0.0)):
    """``G_k = sum_j (rho_j - rho_k - rho^H_jk) grad N_j(x_k)`` at every row
    of the particle shape functions ``sf`` (stored gradients), over the
    fluid columns ``j < len(rho)`` of ``k``'s own fluid: the 3D
    :func:`gsph.generated.pointwise3.density_gradient`, exact for a linear field where
    MLS did not fall back; ``periods``: the periodic lengths (0: none)."""
    return _gradients3(sf.indptr, sf.indices, sf.dNx, sf.dNy, sf.dNz,
                       np.ascontiguousarray(x), rho, rho0, slope, float(gravity[0]),
                       float(gravity[1]), float(gravity[2]), len(rho),
                       *(float(p) for p in periods))


@numba.njit(cache=True, fastmath=True)
def _pair_sums3(indptr, indices, xs, vol, rho, rho0, slope, gx, gy, gz, G, n_d, n_c,
                n_fluid, h, kid, coef, w_dx, w_close, R, L0, L1, L2):
    """One pass over the pairs for both terms, the kernel evaluated once a
    pair: D of the first ``n_d`` rows (fluid columns of the row's own fluid)
    and grad C, its anti-clustering part and tr(B)/3 of the first ``n_c``
    (every column: particles and boundary nodes); ``n_d`` or ``n_c`` 0
    leaves that term out.

    Why the scratch rows: row after row the pairs' data are first gathered
    (from one packed row per node: position, volume, density, G), the
    density differences zeroed where a column does not diffuse; then the
    kernel (:func:`gsph.generated.kernels3.kernel_row`) and the sums run
    branch-free over contiguous data, which the compiler vectorises.  The
    self pair adds nothing: its kernel gradient is zero, its difference
    masked."""
    D = np.zeros(n_d)
    gC = np.zeros((n_c, 3))
    gclose = np.zeros((n_c, 3))
    lam = np.zeros(n_c)
    n_rows = max(n_d, n_c)
    Q = np.zeros((xs.shape[0], 8))      # x, V, rho, G of each node
    for j in range(xs.shape[0]):
        Q[j, 0] = xs[j, 0]
        Q[j, 1] = xs[j, 1]
        Q[j, 2] = xs[j, 2]
        Q[j, 3] = vol[j]
        if n_d and j < n_fluid:
            Q[j, 4] = rho[j]
            Q[j, 5] = G[j, 0]
            Q[j, 6] = G[j, 1]
            Q[j, 7] = G[j, 2]
    m = 1
    for i in range(n_rows):
        m = max(m, indptr[i + 1] - indptr[i])
    S = np.empty((8, m))    # grad_i W(x_i - x_j), W; (x_j - x_i)/h, 1 (kernel_row)
    V = np.empty(m)         # V_j
    DR = np.empty(m)        # rho_j - rho_i - rho^H_ij where j diffuses, else 0
    GS = np.empty((3, m))   # G_i + G_j there, else 0
    ih = 1.0 / h
    for i in range(n_rows):
        do_d = i < n_d
        a = indptr[i]
        n = indptr[i + 1] - a
        for p in range(n):
            j = indices[a + p]
            d0 = Q[j, 0] - Q[i, 0]
            d1 = Q[j, 1] - Q[i, 1]
            d2 = Q[j, 2] - Q[i, 2]
            if L0 > 0.0:        # the nearest periodic image
                d0 -= L0 * round(d0 / L0)
            if L1 > 0.0:
                d1 -= L1 * round(d1 / L1)
            if L2 > 0.0:
                d2 -= L2 * round(d2 / L2)
            S[4, p] = d0 * ih
            S[5, p] = d1 * ih
            S[6, p] = d2 * ih
            S[7, p] = 1.0
            V[p] = Q[j, 3]
            if do_d and j != i and j < n_fluid and rho0[j] == rho0[i]:
                DR[p] = Q[j, 4] - Q[i, 4] - hydrostatic_difference(
                    slope[i], slope[j], gx, gy, gz, d0, d1, d2)
                GS[0, p] = Q[i, 5] + Q[j, 5]
                GS[1, p] = Q[i, 6] + Q[j, 6]
                GS[2, p] = Q[i, 7] + Q[j, 7]
            else:
                DR[p] = 0.0
                GS[0, p] = 0.0
                GS[1, p] = 0.0
                GS[2, p] = 0.0
        kernel_row(kid, S, n, h)
        s = 0.0
        c0 = c1 = c2 = e0 = e1 = e2 = 0.0
        tr = 0.0
        for p in range(n):
            w = S[3, p]
            wx = S[0, p]
            wy = S[1, p]
            wz = S[2, p]
            vj = V[p]
            d0 = h * S[4, p]
            d1 = h * S[5, p]
            d2 = h * S[6, p]
            # the diffusion's pair term (DR = 0, so c = 0, where j does not
            # diffuse; the 1e-300 keeps the self pair's 0/0 out)
            c = 2.0 * DR[p] / (d0 * d0 + d1 * d1 + d2 * d2 + 1e-300)
            s += ((c * d0 - GS[0, p]) * wx + (c * d1 - GS[1, p]) * wy
                  + (c * d2 - GS[2, p]) * wz) * vj
            t = tensile_weight(w, vj, w_dx, R)
            c0 += t * wx
            c1 += t * wy
            c2 += t * wz
            # closer than CLOSE dx (w > w_close): the anti-clustering part,
            # whose weight is negative farther out
            t = max(close_weight(w, vj, w_close, R), 0.0)
            e0 += t * wx
            e1 += t * wy
            e2 += t * wz
            tr += vj * (d0 * wx + d1 * wy + d2 * wz)
        if do_d:
            D[i] = coef * s
        if i < n_c:
            gC[i, 0] = c0
            gC[i, 1] = c1
            gC[i, 2] = c2
            gclose[i, 0] = e0
            gclose[i, 1] = e1
            gclose[i, 2] = e2
            # div r / dim = tr(B)/3: 1 in the bulk, also where it is disordered
            lam[i] = tr / 3.0
    return D, gC, gclose, lam


def stabiliser_sums3(sf, xs, vol, rho, rho0, slope, gravity, G, n_d, n_c, h, kernel_id,
                     delta, c0, dx, R=0.2, periods=(0.0, 0.0, 0.0)):
    """``D`` of :mod:`gsph.diffusion` for the first ``n_d`` rows and
    ``(grad C, its anti-clustering part, div r / 3)`` of :mod:`gsph.shifting`
    for the first ``n_c`` rows of the particle shape functions ``sf``, in one
    pass over its pairs: ``xs``, ``vol`` the nodes (particles, then boundary
    nodes, which D skips: columns at or beyond ``len(rho)``); ``G`` and
    ``slope`` of the particles (unused with ``n_d`` 0); ``periods``: the
    periodic lengths (0: none), pairs across them by the nearest image."""
    kid = int(kernel_id)
    g = np.zeros((0, 3)) if G is None else np.ascontiguousarray(G)
    return _pair_sums3(sf.indptr, sf.indices, np.ascontiguousarray(xs),
                       np.ascontiguousarray(vol), rho, rho0,
                       np.zeros(len(rho)) if slope is None else slope,
                       float(gravity[0]), float(gravity[1]), float(gravity[2]), g,
                       int(n_d), int(n_c), len(rho), float(h), kid,
                       float(delta * h * c0),
                       float(kernel(kid, float(dx), 0.0, 0.0, float(h))[0]),
                       float(kernel(kid, float(CLOSE * dx), 0.0, 0.0, float(h))[0]),
                       float(R), *(float(p) for p in periods))


def density_diffusion3(sf, x, rho, vol, rho0, slope, gravity, G, n_rows, h, kernel_id,
                       delta, c0):
    """``D_i`` of :mod:`gsph.diffusion` in 3D for the first ``n_rows`` rows
    of the particle shape functions ``sf`` (its CSR gives the pairs;
    columns at or beyond ``len(rho)`` are boundary nodes and are skipped)."""
    return stabiliser_sums3(sf, x, vol, rho, rho0, slope, gravity, G, n_rows, 0, h,
                            kernel_id, delta, c0, h)[0]


def concentration_gradient3(sf, xs, vol, n_rows, h, kernel_id, dx, R=0.2):
    """``grad C_i`` with the tensile term ``R``, its anti-clustering part
    and ``div r / 3`` (:mod:`gsph.shifting`) for the first ``n_rows`` rows
    of the particle shape functions ``sf`` (its CSR gives the pairs),
    against the nodes ``xs`` of volumes ``vol`` (particles, then boundary
    nodes)."""
    n = len(xs)
    return stabiliser_sums3(sf, xs, vol, np.zeros(n), np.zeros(n), None, (0.0, 0.0, 0.0),
                            None, 0, n_rows, h, kernel_id, 0.0, 0.0, dx, R)[1:]


@numba.njit(cache=True, fastmath=True)
def _shifting_velocity3(grad_c, grad_close, near, speed, coef):
    n = grad_c.shape[0]
    us = np.empty((n, 3))
    for i in range(n):
        g = grad_close if near[i] else grad_c
        u0 = -coef * g[i, 0]
        u1 = -coef * g[i, 1]
        u2 = -coef * g[i, 2]
        norm = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if norm > speed:
            u0 *= speed / norm
            u1 *= speed / norm
            u2 *= speed / norm
        us[i, 0] = u0
        us[i, 1] = u1
        us[i, 2] = u2
    return us


def shifting_velocity3(grad_c, grad_close, near, speed, h, strength):
    """``u_s = -A h U grad C`` (:mod:`gsph.shifting`); on the rows ``near``
    a free surface the anti-clustering part alone; its length at most ``U``."""
    return _shifting_velocity3(np.ascontiguousarray(grad_c), np.ascontiguousarray(grad_close),
                               np.ascontiguousarray(near, dtype=np.bool_), float(speed),
                               float(strength * h * speed))


@numba.njit(cache=True, fastmath=True)
def _off_walls3(nearest, wn, us):
    out = us.copy()
    for i in range(us.shape[0]):
        kb = nearest[i]
        if kb >= 0:
            un = out[i, 0] * wn[kb, 0] + out[i, 1] * wn[kb, 1] + out[i, 2] * wn[kb, 2]
            if un >= 0.0:       # away from the wall: free
                continue
            out[i, 0] -= un * wn[kb, 0]
            out[i, 1] -= un * wn[kb, 1]
            out[i, 2] -= un * wn[kb, 2]
    return out


def off_walls3(us, x, walls, reach):
    """``u_s`` without its component into the wall, along the normal of
    the nearest wall particle within ``reach`` (:func:`gsph.shifting.off_walls`);
    ``walls.nearest_within(x, reach)`` gives the normals and each point's
    nearest wall particle (-1: none within reach)."""
    if not walls.n or not len(us):
        return us
    wn, nearest = walls.nearest_within(np.ascontiguousarray(x[:len(us)]), reach)
    return _off_walls3(nearest, np.ascontiguousarray(wn), np.ascontiguousarray(us))


@numba.njit(cache=True, fastmath=True)
def _velocity_gradients3(indptr, indices, N, dNx, dNy, dNz, v, n_rows):
    L = np.zeros((n_rows, 9))
    for k in range(n_rows):
        t = velocity_terms(indices, indptr[k], indptr[k + 1], N, dNx, dNy, dNz, 0, v)
        for c in range(9):
            L[k, c] = t[4 + c]      # the sums (75) and (70) before them go unused
    return L


def velocity_gradients3(sf, v, n_rows):
    """``L_ab = d v_a / d x_b = sum_j v_ja dN_j/dx_b`` (31)/(62) at the first
    ``n_rows`` rows of ``sf`` (stored gradients), rows ``(L_00, L_01, L_02,
    L_10, ..., L_22)``."""
    return _velocity_gradients3(sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy, sf.dNz,
                                np.ascontiguousarray(v), int(n_rows))


def transport_acceleration(L, us):
    """The ALE transport of the velocity, ``(grad v) u_s`` per row, for
    ``d = us.shape[1]`` (2 or 3) and ``L`` with ``d*d`` columns row-major
    (``L_ab = d v_a / d x_b``)."""
    us = np.asarray(us)
    n, d = us.shape
    L = np.asarray(L)
    if L.shape != (n, d * d):
        raise ValueError(f"L has shape {L.shape}, expected {(n, d * d)}")
    return np.einsum("nab,nb->na", L.reshape(n, d, d), us)
