"""Particle regularisation: a Fickian shift of the particle positions.

Particles that move with the interpolated velocity (75) follow the flow
exactly, so a strain that lasts (the stagnation points of Taylor-Green, a
spreading front) stretches the particle distribution until the shape
functions degrade.  The shift of Lind et al. (2012), in the delta+-SPH form
of Sun et al. (2017), moves each particle down the gradient of the
particle concentration ``C_i = sum_j V_j W_ij``::

    delta r_i = -A h U dt grad C_i,
    grad C_i = sum_j V_j [1 + R (W_ij / W(dx))^4] grad_i W_ij,

with Sun et al.'s tensile term ``R = -gsph_shift_close``, which weighs
close neighbours more, and ``U`` the largest interpolated speed (over every
rank), so that a
fluid at rest never shifts.  gsph writes it as a shifting velocity
``u_s = -A h U grad C`` added to the velocity the particles move with:
every integrator then takes it without a separate position update, and
``|u_s| <= U`` keeps each step's shift below the step's largest
displacement (a CFL fraction of h).  ``grad C`` is the raw kernel sum, not
an MLS gradient: the MLS gradient of a constant is zero and cannot see
disorder.

Free surfaces: the kernel sum is truncated there and ``grad C`` points
inwards, so a shift would push the particles out.  A particle whose
``div r / 2 = tr(B_i)/2``, ``B_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij``
(the renormalisation matrix, ``I`` in the bulk, disordered or not; Marrone
et al. 2010) is below ``-gsph_shift_surface`` is at the surface; it and
every particle with a surface particle among its neighbours keep only the
anti-clustering part of the shift, ``R ((W_ij/W(dx/2))^4 - 1)`` for the
neighbours closer than dx/2 (zero there), which pushes apart particles that
pair up, and nothing else.

Walls: the Lennard-Jones wall particles carry no volume, so next to them
the sum is truncated too; within the support of a wall particle the shift
loses its component into the wall (:func:`off_walls`).  Boundary nodes take
part in the sums as nodes.

The fields are carried to the shifted positions by the ALE transport terms
(first order, with the MLS gradients): ``drho/dt += grad rho . u_s`` and
``dv/dt += (grad v) u_s``.  The particle masses do not change, so the
mass identity (57) holds exactly.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .generated.kernels2 import kernel
from .generated.pointwise2 import separation, velocity_terms

#: the anti-clustering part acts on neighbours closer than this times dx
#: (1 dx also pushes apart the neighbours of a flow that compresses the
#: lattice anisotropically, as the elliptical drop's: 25x its semi-axis error)
CLOSE = 0.5


@numba.njit(cache=True, fastmath=True, inline="always")
def tensile_weight(w, vj, w_dx, R):
    """The pair's weight in grad C: ``V_j (1 + R (W/W(dx))^4)``, Sun et
    al.'s tensile term (module doc); the 3D kernel's too."""
    q = w / w_dx
    q *= q
    return vj * (1.0 + R * q * q)


@numba.njit(cache=True, fastmath=True, inline="always")
def close_weight(w, vj, w_close, R):
    """The anti-clustering part's weight, ``V_j R ((W/W(CLOSE dx))^4 - 1)``,
    for pairs closer than CLOSE dx (``w > w_close``; zero there)."""
    q = w / w_close
    q *= q
    return vj * R * (q * q - 1.0)


@numba.njit(cache=True, fastmath=True)
def _concentration(indptr, indices, xs, vol, n_rows, h, kid, L0, L1, w_dx, w_close, R):
    gC = np.zeros((n_rows, 2))
    gclose = np.zeros((n_rows, 2))
    lam = np.zeros(n_rows)
    for i in range(n_rows):
        c0 = c1 = e0 = e1 = 0.0
        b00 = b11 = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j == i:
                continue
            d0, d1 = separation(xs, i, j, L0, L1)        # x_j - x_i
            w, wx, wy = kernel(kid, -d0, -d1, h)       # grad_i W(x_i - x_j)
            vj = vol[j]
            t = tensile_weight(w, vj, w_dx, R)
            c0 += t * wx
            c1 += t * wy
            if w > w_close:      # closer than CLOSE dx: the anti-clustering part
                t = close_weight(w, vj, w_close, R)
                e0 += t * wx
                e1 += t * wy
            b00 += vj * d0 * wx
            b11 += vj * d1 * wy
        gC[i, 0] = c0
        gC[i, 1] = c1
        gclose[i, 0] = e0
        gclose[i, 1] = e1
        # div r / dim = tr(B)/2: 1 in the bulk, also where it is disordered
        lam[i] = 0.5 * (b00 + b11)
    return gC, gclose, lam


def concentration_gradient(sf, xs, vol, n_rows, h, kernel_id, periods, dx, R=0.2):
    """``grad C_i`` with the tensile term ``R``, its anti-clustering part
    and ``div r / 2`` (module doc) for the first ``n_rows`` rows of the
    particle shape functions ``sf`` (its CSR gives the pairs), against the
    nodes ``xs`` of volumes ``vol`` (particles, then boundary nodes)."""
    return _concentration(sf.indptr, sf.indices, np.ascontiguousarray(xs),
                          np.ascontiguousarray(vol), int(n_rows), float(h),
                          int(kernel_id), float(periods[0]), float(periods[1]),
                          float(kernel(int(kernel_id), float(dx), 0.0, float(h))[0]),
                          float(kernel(int(kernel_id), float(CLOSE * dx), 0.0, float(h))[0]),
                          float(R))


@numba.njit(cache=True, fastmath=True)
def _velocity_gradients(indptr, indices, N, dNx, dNy, v, n_rows):
    L = np.zeros((n_rows, 4))
    for k in range(n_rows):
        _, _, _, l00, l01, l10, l11 = velocity_terms(indices, indptr[k], indptr[k + 1], N,
                                                     dNx, dNy, 0, v)
        L[k, 0] = l00
        L[k, 1] = l01
        L[k, 2] = l10
        L[k, 3] = l11
    return L


def transport_acceleration(L, us):
    """The ALE transport of the velocity, ``(grad v) u_s`` per row, from
    ``L`` rows ``(L_00, L_01, L_10, L_11)``."""
    return np.column_stack([L[:, 0] * us[:, 0] + L[:, 1] * us[:, 1],
                            L[:, 2] * us[:, 0] + L[:, 3] * us[:, 1]])


def velocity_gradients(sf, v, n_rows):
    """``L = grad v`` (31)/(62) at the first ``n_rows`` rows of ``sf``
    (stored gradients), rows ``(L_00, L_01, L_10, L_11)``."""
    return _velocity_gradients(sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy,
                               np.ascontiguousarray(v), int(n_rows))


@numba.njit(cache=True)
def _near_surface(indptr, indices, lam, n_rows, surface):
    near = np.zeros(n_rows, dtype=np.bool_)
    for i in range(n_rows):
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j < lam.shape[0] and lam[j] < surface:
                near[i] = True
                break
    return near


def near_surface(sf, lam, n_rows, surface):
    """Rows with a free-surface particle (``lam < surface``) among their
    neighbours, themselves included: there ``grad C`` is mostly the
    truncation of the kernel sum, not disorder."""
    return _near_surface(sf.indptr, sf.indices, lam, int(n_rows), float(surface))


@numba.njit(cache=True, fastmath=True)
def _shifting_velocity(grad_c, grad_close, near, speed, coef):
    n = grad_c.shape[0]
    us = np.empty((n, 2))
    for i in range(n):
        g0 = grad_close[i, 0] if near[i] else grad_c[i, 0]
        g1 = grad_close[i, 1] if near[i] else grad_c[i, 1]
        u0 = -coef * g0
        u1 = -coef * g1
        norm = math.sqrt(u0 * u0 + u1 * u1)
        if norm > speed:
            u0 *= speed / norm
            u1 *= speed / norm
        us[i, 0] = u0
        us[i, 1] = u1
    return us


def shifting_velocity(grad_c, grad_close, near, speed, h, strength):
    """``u_s = -A h U grad C`` (module doc); on the rows ``near`` a free
    surface the anti-clustering part alone; its length at most ``U``."""
    return _shifting_velocity(np.ascontiguousarray(grad_c), np.ascontiguousarray(grad_close),
                              near, float(speed), float(strength * h * speed))


@numba.njit(cache=True, fastmath=True)
def _off_walls(indptr, indices, x, wx, wn, us, reach):
    out = us.copy()
    for i in range(indptr.shape[0] - 1):
        best = reach * reach
        kb = -1
        for p in range(indptr[i], indptr[i + 1]):
            k = indices[p]
            d0 = x[i, 0] - wx[k, 0]
            d1 = x[i, 1] - wx[k, 1]
            r2 = d0 * d0 + d1 * d1
            if r2 < best:
                best = r2
                kb = k
        if kb >= 0:
            un = out[i, 0] * wn[kb, 0] + out[i, 1] * wn[kb, 1]
            if un >= 0.0:       # away from the wall: free
                continue
            out[i, 0] -= un * wn[kb, 0]
            out[i, 1] -= un * wn[kb, 1]
    return out


def off_walls(us, x, walls, reach):
    """``u_s`` without its component into the wall, along the normal of
    the nearest wall particle within ``reach`` (the support): next to a
    Lennard-Jones wall the kernel sum is truncated, and the shift would push
    the particles into the wall; along it and away from it the shift is free."""
    if not walls.n or not len(us):
        return us
    wx, wn, ip, ind = walls.pairs_within(np.ascontiguousarray(x[:len(us)]), reach)
    return _off_walls(ip, ind, np.ascontiguousarray(x), wx, wn, us, float(reach))
