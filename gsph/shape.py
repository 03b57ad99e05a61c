"""Shape functions N_j(x) and their gradients at arbitrary evaluation points.

For each evaluation point ``x`` (one CSR row) and each neighbour node ``j``:

- ``sph`` (1): ``N_j = V_j W_j(x)``, ``grad N_j = V_j grad W_j(x)``; not a
  partition of unity (3).
- ``shepard``: ``N_j = w_j / sum_k w_k`` (zero-order consistent).
- ``mls``: linear moving least squares in the scaled basis (15),
  ``p_j = (1, (x_j - x)/h, (y_j - y)/h)``, ``M(x) = sum_j w_j p_j p_j^T``
  (8)-(10), ``N_j = p(0)^T M^-1 p_j w_j`` (14)/(15), with weights
  ``w_j = W_j V_j`` (MLS-RKPM, (11)) or ``w_j = W_j`` (classic MLS, (12)).
  Gradients are analytic: ``grad M^-1 = -M^-1 (grad M) M^-1`` plus the
  x-dependence of ``p_j`` and ``w_j``.  They satisfy (16)-(17):
  ``sum N_j = 1``, ``sum grad N_j = 0``, ``sum x_j N_j = x``,
  ``sum x_j (x) grad N_j = I``.

Ill-conditioning (Dilts): where the 1-norm condition number of the moment
matrix in an isotropic scaling (``m00`` and the mean second moment to 1)
exceeds ``cond_max`` (or it is not positive definite), or where the largest
``|grad N_j| h`` exceeds ``grad_max``, the point falls back to Shepard
functions; the per-point flag is returned.  The scaling makes the
condition number independent of h and of the kernel: 1 on a full lattice,
growing as ``(h/t)^2`` at a film ``t`` thick.

The loops run in numba with scalar accumulators and an explicit symmetric
3x3 inverse (no allocation per point).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .generated.kernels2 import kernel
from .shape_functions import ShapeFunctions

SPH, SHEPARD, MLS = 0, 1, 2
SHAPES = {"sph": SPH, "shepard": SHEPARD, "mls": MLS}
WEIGHT_RKPM, WEIGHT_MLS = 0, 1
WEIGHTS = {"rkpm": WEIGHT_RKPM, "mls": WEIGHT_MLS}


@numba.njit(inline="always", fastmath=True)
def _weight(kid, x0, x1, xs, vol, j, h, weight):
    """The MLS weight of node ``j`` at ``(x0, x1)`` and its gradient:
    ``W_j V_j`` (11) or ``W_j`` (12)."""
    w, wx, wy = kernel(kid, x0 - xs[j, 0], x1 - xs[j, 1], h)
    if weight == WEIGHT_RKPM:
        w *= vol[j]
        wx *= vol[j]
        wy *= vol[j]
    return w, wx, wy


@numba.njit(inline="always", fastmath=True)
def _shepard(N, dNx, dNy, a, b, o, s, sx, sy):
    """Shepard functions ``w_j / s`` and their gradients from the weights
    stashed in ``N`` and the gradient row, ``s = sum w``, ``(sx, sy)`` its
    gradient."""
    is_ = 1.0 / s
    for p in range(a, b):
        w = N[p]
        N[p] = w * is_
        dNx[p - o] = (dNx[p - o] - w * sx * is_) * is_
        dNy[p - o] = (dNy[p - o] - w * sy * is_) * is_


def _row_source(x0, x1, xs, vol, indices, a, b, h, ih, kid, shape, weight,
                cond_max, grad_max, N, dNx, dNy, o):
    """The functions of one evaluation point ``(x0, x1)`` over its
    neighbours ``indices[a:b]``: ``N[p]`` and the gradients ``dNx[p - o]``,
    ``dNy[p - o]`` (``o = 0``: stored along the CSR; ``o = a``: a scratch
    row, as the fused nodal pass of :mod:`gsph.generated.nodal2` uses them).  Returns
    1 where MLS fell back to Shepard.  The one implementation of (1), the
    Shepard functions and (8)-(15), for every caller (compiled as
    :func:`row`, and as :func:`_row_inline` inlined into
    :func:`_shape_functions`, where inlining pays; the nodal pass calls
    :func:`row`, as inlining it there gains nothing and lengthens the first
    run's compilation)."""
    fb = 0
    if shape == SPH:
        for p in range(a, b):
            j = indices[p]
            w, wx, wy = kernel(kid, x0 - xs[j, 0], x1 - xs[j, 1], h)
            N[p] = vol[j] * w
            dNx[p - o] = vol[j] * wx
            dNy[p - o] = vol[j] * wy
        return 0
    # accumulate the moment matrix and its gradient (scalars)
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0
    x00 = x01 = x02 = x11 = x12 = x22 = 0.0   # d/dx
    y00 = y01 = y02 = y11 = y12 = y22 = 0.0   # d/dy
    for p in range(a, b):
        j = indices[p]
        w, wx, wy = _weight(kid, x0, x1, xs, vol, j, h, weight)
        N[p] = w        # stash w, grad w for the second pass
        dNx[p - o] = wx
        dNy[p - o] = wy
        px = (xs[j, 0] - x0) * ih
        py = (xs[j, 1] - x1) * ih
        m00 += w
        m01 += w * px
        m02 += w * py
        m11 += w * px * px
        m12 += w * px * py
        m22 += w * py * py
        x00 += wx
        x01 += wx * px - w * ih
        x02 += wx * py
        x11 += wx * px * px - 2.0 * w * px * ih
        x12 += wx * px * py - w * py * ih
        x22 += wx * py * py
        y00 += wy
        y01 += wy * px
        y02 += wy * py - w * ih
        y11 += wy * px * px
        y12 += wy * px * py - w * px * ih
        y22 += wy * py * py - 2.0 * w * py * ih
    use_shepard = shape == SHEPARD
    if not use_shepard:
        # explicit inverse of the symmetric 3x3 moment matrix
        c00 = m11 * m22 - m12 * m12
        c01 = m02 * m12 - m01 * m22
        c02 = m01 * m12 - m02 * m11
        c11 = m00 * m22 - m02 * m02
        c12 = m01 * m02 - m00 * m12
        c22 = m00 * m11 - m01 * m01
        det = m00 * c00 + m01 * c01 + m02 * c02
        if not (det > 0.0 and m00 > 0.0 and m11 > 0.0 and m22 > 0.0):
            use_shepard = True
        else:
            idet = 1.0 / det
            i00 = c00 * idet
            i01 = c01 * idet
            i02 = c02 * idet
            i11 = c11 * idet
            i12 = c12 * idet
            i22 = c22 * idet
            # the 1-norm condition number of S M S with the isotropic scaling
            # S = diag(m00, m2, m2)^(-1/2), m2 = (m11 + m22)/2: independent
            # of h and of the kernel's second moment (1 on a full lattice),
            # and, unlike a unit-diagonal scaling, it still sees a thin set
            # (nearly collinear neighbours: m22 << m11)
            d0 = math.sqrt(m00)
            d1 = math.sqrt(0.5 * (m11 + m22))
            d2 = d1
            a11 = m11 / (d1 * d1)
            a22 = m22 / (d2 * d2)
            a01 = abs(m01) / (d0 * d1)
            a02 = abs(m02) / (d0 * d2)
            a12 = abs(m12) / (d1 * d2)
            n1 = max(1.0 + a01 + a02, a01 + a11 + a12, a02 + a12 + a22)
            b00 = abs(i00) * m00
            b11 = abs(i11) * m11
            b22 = abs(i22) * m22
            b01 = abs(i01) * d0 * d1
            b02 = abs(i02) * d0 * d2
            b12 = abs(i12) * d1 * d2
            n1i = max(b00 + b01 + b02, b01 + b11 + b12, b02 + b12 + b22)
            if n1 * n1i > cond_max:
                use_shepard = True
    if use_shepard:
        if shape == MLS:
            fb = 1
        s = m00
        if s <= 0.0:
            for p in range(a, b):
                N[p] = 0.0
                dNx[p - o] = 0.0
                dNy[p - o] = 0.0
            return fb
        _shepard(N, dNx, dNy, a, b, o, s, x00, y00)
        return fb
    # c = M^-1 p(0) is the first column of M^-1
    k0 = i00
    k1 = i01
    k2 = i02
    # dc = -M^-1 (dM) c
    t0 = x00 * k0 + x01 * k1 + x02 * k2
    t1 = x01 * k0 + x11 * k1 + x12 * k2
    t2 = x02 * k0 + x12 * k1 + x22 * k2
    dk0x = -(i00 * t0 + i01 * t1 + i02 * t2)
    dk1x = -(i01 * t0 + i11 * t1 + i12 * t2)
    dk2x = -(i02 * t0 + i12 * t1 + i22 * t2)
    t0 = y00 * k0 + y01 * k1 + y02 * k2
    t1 = y01 * k0 + y11 * k1 + y12 * k2
    t2 = y02 * k0 + y12 * k1 + y22 * k2
    dk0y = -(i00 * t0 + i01 * t1 + i02 * t2)
    dk1y = -(i01 * t0 + i11 * t1 + i12 * t2)
    dk2y = -(i02 * t0 + i12 * t1 + i22 * t2)
    g2 = 0.0
    for p in range(a, b):
        j = indices[p]
        w = N[p]
        wx = dNx[p - o]
        wy = dNy[p - o]
        px = (xs[j, 0] - x0) * ih
        py = (xs[j, 1] - x1) * ih
        cp = k0 + k1 * px + k2 * py
        N[p] = cp * w
        gx = (dk0x + dk1x * px + dk2x * py - k1 * ih) * w + cp * wx
        gy = (dk0y + dk1y * px + dk2y * py - k2 * ih) * w + cp * wy
        dNx[p - o] = gx
        dNy[p - o] = gy
        g2 = max(g2, gx * gx + gy * gy)
    if g2 * h * h <= grad_max * grad_max:
        return fb
    # the gradients amplify: the Shepard functions of the same weights
    for p in range(a, b):
        N[p], dNx[p - o], dNy[p - o] = _weight(kid, x0, x1, xs, vol, indices[p], h, weight)
    _shepard(N, dNx, dNy, a, b, o, m00, x00, y00)
    return 1


row = numba.njit(fastmath=True)(_row_source)
_row_inline = numba.njit(inline="always", fastmath=True)(_row_source)


@numba.njit(cache=True, fastmath=True)
def _shape_functions(xq, xs, vol, indptr, indices, h, kid, shape, weight,
                     cond_max, grad_max, gradients):
    nq = xq.shape[0]
    N, dNx, dNy = row_buffers(indptr, indices.shape[0], gradients)
    fallback = np.zeros(nq, dtype=np.int8)
    ih = 1.0 / h
    for q in range(nq):
        a = indptr[q]
        b = indptr[q + 1]
        if b == a:
            continue
        fallback[q] = _row_inline(xq[q, 0], xq[q, 1], xs, vol, indices, a, b, h, ih, kid,
                           shape, weight, cond_max, grad_max, N, dNx, dNy,
                           0 if gradients else a)
    if not gradients:
        return N, dNx[:0], dNy[:0], fallback
    return N, dNx, dNy, fallback


@numba.njit(cache=True)
def row_buffers(indptr, nnz, gradients):
    """``N`` along the CSR and the gradient arrays for :func:`row`: along
    the CSR too (``o = 0``), or one scratch row as long as the longest row
    (``o = a``; the values alone are kept)."""
    N = np.empty(nnz)
    if gradients:
        return N, np.empty(nnz), np.empty(nnz)
    m = 1
    for q in range(indptr.shape[0] - 1):
        m = max(m, indptr[q + 1] - indptr[q])
    return N, np.empty(m), np.empty(m)


def shape_functions(xq, xs, vol, indptr, indices, h, kernel_id, shape="mls",
                    weight="rkpm", cond_max=1e6, gradients=True,
                    grad_max=math.inf) -> ShapeFunctions:
    """Evaluate N_j(x_q), grad N_j(x_q) on the CSR neighbour structure.

    ``xs`` node positions, ``vol`` node volumes V_j (used by SPH and by the
    RKPM weights (11)).  ``gradients=False``: the values alone (``grads``
    is None; 16 bytes per pair fewer, for interpolation only).
    Serial, no communication.
    """
    N, dNx, dNy, fb = _shape_functions(
        np.ascontiguousarray(xq, dtype=np.float64),
        np.ascontiguousarray(xs, dtype=np.float64),
        np.ascontiguousarray(vol, dtype=np.float64), indptr, indices,
        float(h), int(kernel_id), SHAPES[shape] if isinstance(shape, str)
        else int(shape), WEIGHTS[weight] if isinstance(weight, str)
        else int(weight), float(cond_max), float(grad_max), bool(gradients))
    return ShapeFunctions(indptr, indices, N, (dNx, dNy) if gradients else None, fb)
