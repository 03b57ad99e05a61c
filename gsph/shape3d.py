"""Shape functions N_j(x) and their gradients at arbitrary points, in 3D.

The functions of :mod:`gsph.shape` with a third coordinate:

- ``sph`` (1): ``N_j = V_j W_j(x)``; not a partition of unity (3).
- ``shepard``: ``N_j = w_j / sum_k w_k`` (constant basis, zero order).
- ``mls``: linear moving least squares in the scaled basis (15),
  ``p_j = (1, (x_j - x)/h, (y_j - y)/h, (z_j - z)/h)``,
  ``M(x) = sum_j w_j p_j p_j^T`` (8)-(10), a symmetric 4x4 matrix, and
  ``N_j = p(0)^T M^-1 p_j w_j`` (14)/(15), with ``w_j = W_j V_j``
  (MLS-RKPM (11)) or ``w_j = W_j`` (classic MLS (12)).  Analytic
  gradients, ``grad M^-1 = -M^-1 (grad M) M^-1``; they satisfy (16)-(17).

The switch to the constant basis (Dilts) is the 2D one: Shepard where the
moment matrix is not positive definite, where the 1-norm condition number
of ``S M S``, ``S = diag(m00, m2, m2, m2)^(-1/2)`` with ``m2`` the mean
second moment, exceeds ``cond_max`` (1 on a full lattice, independent of h
and the kernel, large for a coplanar or collinear neighbourhood), or where
the largest ``|grad N_j| h`` exceeds ``grad_max``; the flag is returned
per point.

Why a 3D row routine of its own rather than one for both dimensions: the
2D routine (:func:`gsph.shape.row`) keeps the moment matrix, its two
gradients and its inverse in 24 scalars, which is what makes it fast; a
dimension-generic routine would hold them in small arrays (allocated per
point, or passed as scratch and indexed in loops the compiler cannot
unroll), or be specialised per dimension at compile time, which is two
routines again.  Here the moment matrix and its three gradients are 40
scalars; ``M`` is inverted by its Schur complement on ``m00``
(``S = A - b b^T / m00`` with ``A`` the 3x3 second moments and ``b`` the
first moments), whose 3x3 inverse is explicit, and ``M`` is positive
definite exactly when ``m00`` and the leading minors of ``S`` are
positive.  No allocation per point.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .generated.kernels3 import kernel_row
from .shape import MLS, SHAPES, SHEPARD, SPH, WEIGHT_RKPM, WEIGHTS
from .shape_functions import ShapeFunctions


@numba.njit(inline="always", fastmath=True)
def _shepard3(S, n, s, sx, sy, sz):
    """Shepard functions ``w_j / s`` and their gradients, in place in the
    scratch rows: from the weights ``S[3]`` and their gradients ``S[0:3]``
    (:func:`gsph.generated.kernels3.kernel_row`) into ``S[3]`` and ``S[0:3]``;
    ``s = sum w``, ``(sx, sy, sz)`` its gradient.  No neighbour weighs
    anything: all zero."""
    if not s > 0.0:
        for p in range(n):
            S[0, p] = 0.0
            S[1, p] = 0.0
            S[2, p] = 0.0
            S[3, p] = 0.0
        return
    is_ = 1.0 / s
    for p in range(n):
        w = S[3, p]
        S[3, p] = w * is_
        S[0, p] = (S[0, p] - w * sx * is_) * is_
        S[1, p] = (S[1, p] - w * sy * is_) * is_
        S[2, p] = (S[2, p] - w * sz * is_) * is_


@numba.njit(inline="always")
def _copy_out(S, n, N, dNx, dNy, dNz, a, o):
    """The functions from the scratch rows to ``N[a + p]`` and the
    gradients ``dN*[a + p - o]``, one array a loop (each a plain copy)."""
    for p in range(n):
        N[a + p] = S[3, p]
    for p in range(n):
        dNx[a + p - o] = S[0, p]
    for p in range(n):
        dNy[a + p - o] = S[1, p]
    for p in range(n):
        dNz[a + p - o] = S[2, p]


@numba.njit(inline="always", fastmath=True)
def _sym4(m00, m01, m02, m03, m11, m12, m13, m22, m23, m33, v0, v1, v2, v3):
    """The product of a symmetric 4x4 matrix (upper triangle) and a vector."""
    return (m00 * v0 + m01 * v1 + m02 * v2 + m03 * v3,
            m01 * v0 + m11 * v1 + m12 * v2 + m13 * v3,
            m02 * v0 + m12 * v1 + m22 * v2 + m23 * v3,
            m03 * v0 + m13 * v1 + m23 * v2 + m33 * v3)


@numba.njit(fastmath=True)
def row3(x0, x1, x2, xs, vol, indices, a, b, h, ih, kid, shape, weight,
          cond_max, grad_max, N, dNx, dNy, dNz, o, S):
    """The functions of one point ``(x0, x1, x2)`` over its neighbours
    ``indices[a:b]``: ``N[p]`` and the gradients ``dN*[p - o]`` (``o = 0``:
    along the CSR; ``o = a``: a scratch row, as a fused nodal pass would
    use them); ``S`` an (8, row length) scratch, which keeps the kernel's
    ``grad w_j`` and ``w_j`` in rows 0-3 and the scaled offsets in 4-6 on
    return.  Returns 1 where MLS fell back to Shepard.  The one 3D
    implementation of (1), the Shepard functions and (8)-(15).

    Why the scratch: the pairs are first copied into it (the offsets
    ``p_j`` and the weight factor), then the kernel
    (:func:`gsph.generated.kernels3.kernel_row`), the moment sums and the functions
    run over it alone, which the compiler vectorises (with the rows in
    separate arrays it could not rule out overlaps and kept the loops
    scalar); the gather is the only indirect access, the copy out the only
    other array written."""
    n = b - a
    rkpm = shape == SPH or weight == WEIGHT_RKPM
    for p in range(n):
        j = indices[a + p]
        S[4, p] = (xs[j, 0] - x0) * ih
        S[5, p] = (xs[j, 1] - x1) * ih
        S[6, p] = (xs[j, 2] - x2) * ih
        S[7, p] = vol[j] if rkpm else 1.0
    kernel_row(kid, S, n, h)      # w_j (11)/(12), grad w_j; (1): N_j = V_j W_j
    if shape == SPH:
        _copy_out(S, n, N, dNx, dNy, dNz, a, o)
        return 0
    # the moment matrix (8)-(10) and, in X, Y, Z, the sums sum grad w_j p_j p_j^T
    m00 = m01 = m02 = m03 = m11 = m12 = m13 = m22 = m23 = m33 = 0.0
    X00 = X01 = X02 = X03 = X11 = X12 = X13 = X22 = X23 = X33 = 0.0
    Y00 = Y01 = Y02 = Y03 = Y11 = Y12 = Y13 = Y22 = Y23 = Y33 = 0.0
    Z00 = Z01 = Z02 = Z03 = Z11 = Z12 = Z13 = Z22 = Z23 = Z33 = 0.0
    for p in range(n):
        w = S[3, p]
        wx = S[0, p]
        wy = S[1, p]
        wz = S[2, p]
        px = S[4, p]
        py = S[5, p]
        pz = S[6, p]
        q11 = px * px
        q12 = px * py
        q13 = px * pz
        q22 = py * py
        q23 = py * pz
        q33 = pz * pz
        m00 += w
        m01 += w * px
        m02 += w * py
        m03 += w * pz
        m11 += w * q11
        m12 += w * q12
        m13 += w * q13
        m22 += w * q22
        m23 += w * q23
        m33 += w * q33
        X00 += wx
        X01 += wx * px
        X02 += wx * py
        X03 += wx * pz
        X11 += wx * q11
        X12 += wx * q12
        X13 += wx * q13
        X22 += wx * q22
        X23 += wx * q23
        X33 += wx * q33
        Y00 += wy
        Y01 += wy * px
        Y02 += wy * py
        Y03 += wy * pz
        Y11 += wy * q11
        Y12 += wy * q12
        Y13 += wy * q13
        Y22 += wy * q22
        Y23 += wy * q23
        Y33 += wy * q33
        Z00 += wz
        Z01 += wz * px
        Z02 += wz * py
        Z03 += wz * pz
        Z11 += wz * q11
        Z12 += wz * q12
        Z13 += wz * q13
        Z22 += wz * q22
        Z23 += wz * q23
        Z33 += wz * q33
    # no weight at all: Shepard's zeros (and no division by m00 = 0, which
    # fastmath assumes finite)
    use_shepard = shape == SHEPARD or not m00 > 0.0
    if not use_shepard:
        # M^-1 by the Schur complement S = A - b b^T / m00 on m00
        im = 1.0 / m00
        s11 = m11 - m01 * m01 * im
        s12 = m12 - m01 * m02 * im
        s13 = m13 - m01 * m03 * im
        s22 = m22 - m02 * m02 * im
        s23 = m23 - m02 * m03 * im
        s33 = m33 - m03 * m03 * im
        c11 = s22 * s33 - s23 * s23
        c12 = s13 * s23 - s12 * s33
        c13 = s12 * s23 - s13 * s22
        c22 = s11 * s33 - s13 * s13
        c23 = s12 * s13 - s11 * s23
        c33 = s11 * s22 - s12 * s12
        det = s11 * c11 + s12 * c12 + s13 * c13
        # positive definite: m00 and the leading minors of S positive
        if not (s11 > 0.0 and c33 > 0.0 and det > 0.0):
            use_shepard = True
        else:
            idet = 1.0 / det
            i11 = c11 * idet
            i12 = c12 * idet
            i13 = c13 * idet
            i22 = c22 * idet
            i23 = c23 * idet
            i33 = c33 * idet
            u1 = (i11 * m01 + i12 * m02 + i13 * m03) * im    # S^-1 b / m00
            u2 = (i12 * m01 + i22 * m02 + i23 * m03) * im
            u3 = (i13 * m01 + i23 * m02 + i33 * m03) * im
            i00 = im + (m01 * u1 + m02 * u2 + m03 * u3) * im
            i01 = -u1
            i02 = -u2
            i03 = -u3
            # 1-norm condition number of S M S, S = diag(m00, m2, m2, m2)^(-1/2)
            d0 = math.sqrt(m00)
            d1 = math.sqrt((m11 + m22 + m33) / 3.0)
            e01 = d0 * d1
            e11 = d1 * d1
            a01 = abs(m01) / e01
            a02 = abs(m02) / e01
            a03 = abs(m03) / e01
            a11 = m11 / e11
            a22 = m22 / e11
            a33 = m33 / e11
            a12 = abs(m12) / e11
            a13 = abs(m13) / e11
            a23 = abs(m23) / e11
            n1 = max(max(1.0 + a01 + a02 + a03, a01 + a11 + a12 + a13),
                     max(a02 + a12 + a22 + a23, a03 + a13 + a23 + a33))
            b00 = abs(i00) * m00
            b01 = abs(i01) * e01
            b02 = abs(i02) * e01
            b03 = abs(i03) * e01
            b11 = abs(i11) * e11
            b12 = abs(i12) * e11
            b13 = abs(i13) * e11
            b22 = abs(i22) * e11
            b23 = abs(i23) * e11
            b33 = abs(i33) * e11
            n1i = max(max(b00 + b01 + b02 + b03, b01 + b11 + b12 + b13),
                      max(b02 + b12 + b22 + b23, b03 + b13 + b23 + b33))
            if not n1 * n1i <= cond_max:
                use_shepard = True
    if use_shepard:
        _shepard3(S, n, m00, X00, Y00, Z00)
        _copy_out(S, n, N, dNx, dNy, dNz, a, o)
        return 1 if shape == MLS else 0
    # grad M: the sums above plus the x-dependence of p_j, d p_jk / d x_k = -1/h
    X01 -= ih * m00
    X11 -= 2.0 * ih * m01
    X12 -= ih * m02
    X13 -= ih * m03
    Y02 -= ih * m00
    Y12 -= ih * m01
    Y22 -= 2.0 * ih * m02
    Y23 -= ih * m03
    Z03 -= ih * m00
    Z13 -= ih * m01
    Z23 -= ih * m02
    Z33 -= 2.0 * ih * m03
    # c = M^-1 p(0), the first column of M^-1; its gradient -M^-1 (grad M) c
    k0, k1, k2, k3 = i00, i01, i02, i03
    t0, t1, t2, t3 = _sym4(X00, X01, X02, X03, X11, X12, X13, X22, X23, X33, k0, k1, k2, k3)
    gx0, gx1, gx2, gx3 = _sym4(i00, i01, i02, i03, i11, i12, i13, i22, i23, i33,
                               -t0, -t1, -t2, -t3)
    t0, t1, t2, t3 = _sym4(Y00, Y01, Y02, Y03, Y11, Y12, Y13, Y22, Y23, Y33, k0, k1, k2, k3)
    gy0, gy1, gy2, gy3 = _sym4(i00, i01, i02, i03, i11, i12, i13, i22, i23, i33,
                               -t0, -t1, -t2, -t3)
    t0, t1, t2, t3 = _sym4(Z00, Z01, Z02, Z03, Z11, Z12, Z13, Z22, Z23, Z33, k0, k1, k2, k3)
    gz0, gz1, gz2, gz3 = _sym4(i00, i01, i02, i03, i11, i12, i13, i22, i23, i33,
                               -t0, -t1, -t2, -t3)
    gx0 -= k1 * ih      # the x-dependence of p_j in c . p_j
    gy0 -= k2 * ih
    gz0 -= k3 * ih
    g2 = 0.0
    for p in range(n):      # (14)/(15) and their gradients, in place
        w = S[3, p]
        px = S[4, p]
        py = S[5, p]
        pz = S[6, p]
        cp = k0 + k1 * px + k2 * py + k3 * pz
        gx = (gx0 + gx1 * px + gx2 * py + gx3 * pz) * w + cp * S[0, p]
        gy = (gy0 + gy1 * px + gy2 * py + gy3 * pz) * w + cp * S[1, p]
        gz = (gz0 + gz1 * px + gz2 * py + gz3 * pz) * w + cp * S[2, p]
        S[3, p] = cp * w
        S[0, p] = gx
        S[1, p] = gy
        S[2, p] = gz
    for p in range(n):      # the largest |grad N_j|^2: a loop of its own vectorises
        t = S[0, p] * S[0, p] + S[1, p] * S[1, p] + S[2, p] * S[2, p]
        g2 = t if t > g2 else g2
    if not g2 * h * h <= grad_max * grad_max:
        # the gradients amplify: the Shepard functions of the same weights
        # (the kernel again from the offsets and factors the rows still hold)
        kernel_row(kid, S, n, h)
        _shepard3(S, n, m00, X00, Y00, Z00)
        _copy_out(S, n, N, dNx, dNy, dNz, a, o)
        return 1
    _copy_out(S, n, N, dNx, dNy, dNz, a, o)
    return 0


@numba.njit(cache=True)
def row_buffers3(indptr, nnz, gradients):
    """``N`` along the CSR and the three gradient arrays: along the CSR
    too, or one scratch row as long as the longest row (values alone); and
    the (8, longest row) scratch of :func:`row3`."""
    N = np.empty(nnz)
    m = 1
    for q in range(indptr.shape[0] - 1):
        m = max(m, indptr[q + 1] - indptr[q])
    S = np.empty((8, m))
    if gradients:
        return N, np.empty(nnz), np.empty(nnz), np.empty(nnz), S
    return N, np.empty(m), np.empty(m), np.empty(m), S


@numba.njit(cache=True, fastmath=True)
def _shape_functions3(xq, xs, vol, indptr, indices, h, kid, shape, weight,
                      cond_max, grad_max, gradients):
    nq = xq.shape[0]
    N, dNx, dNy, dNz, S = row_buffers3(indptr, indices.shape[0], gradients)
    fallback = np.zeros(nq, dtype=np.int8)
    ih = 1.0 / h
    for q in range(nq):
        a = indptr[q]
        b = indptr[q + 1]
        if b == a:
            continue
        fallback[q] = row3(xq[q, 0], xq[q, 1], xq[q, 2], xs, vol, indices, a, b, h, ih,
                            kid, shape, weight, cond_max, grad_max, N, dNx, dNy, dNz,
                            0 if gradients else a, S)
    return N, dNx, dNy, dNz, fallback


def shape_functions3(xq, xs, vol, indptr, indices, h, kernel_id, shape="mls",
                     weight="rkpm", cond_max=1e6, gradients=True,
                     grad_max=math.inf) -> ShapeFunctions:
    """Evaluate N_j(x_q), grad N_j(x_q) of 3D nodes ``xs`` (n, 3) with
    volumes ``vol`` at the points ``xq`` (m, 3) on the CSR neighbour
    structure (:func:`gsph.neighbors3d.neighbor_lists3`); the arguments
    are those of :func:`gsph.shape.shape_functions`.  Serial."""
    N, dNx, dNy, dNz, fb = _shape_functions3(
        np.ascontiguousarray(xq, dtype=np.float64),
        np.ascontiguousarray(xs, dtype=np.float64),
        np.ascontiguousarray(vol, dtype=np.float64), indptr, indices,
        float(h), int(kernel_id), SHAPES[shape] if isinstance(shape, str)
        else int(shape), WEIGHTS[weight] if isinstance(weight, str)
        else int(weight), float(cond_max), float(grad_max), bool(gradients))
    return ShapeFunctions(indptr, indices, N, (dNx, dNy, dNz) if gradients else None, fb)
