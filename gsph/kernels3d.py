"""Kernels W(x - x_j, h) and their gradients with respect to the evaluation
point x, in 3D: the kernels of :mod:`gsph.kernels` with the same ids
(:data:`gsph.kernels.KERNELS`) and supports (radius 2h, or a cube of
half-side 2h for the tensor product), with their 3D normalisations.

- ``cubic``: cubic spline (18) with ``alpha = 1/pi`` for d = 3,
  ``W = 1/(pi h^3) {1 - 3/2 s^2 + 3/4 s^3 (s<1); 1/4 (2-s)^3 (1<=s<2)}``.
- ``cubic_tensor``: tensor product (19) of three 1D cubic splines
  (``alpha = 2/3`` each, :func:`gsph.kernels._cubic_1d`).
- ``wendland2``: Wendland C2, the same radial function as in 2D
  (Wendland's psi_{3,1} is positive definite up to d = 3),
  ``W = 21/(16 pi h^3) (1 - q/2)^4 (2q + 1)``.

A function of its own rather than a dimension argument of
:func:`gsph.kernels.kernel`: the 2D kernel is inlined into every 2D
compiled loop, and a third coordinate there would cost those loops a
component they never use (and change their cached, bit-checked code).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .kernels import CUBIC, CUBIC_TENSOR, _cubic_1d, radial


@numba.njit(inline="always", cache=True)
def kernel3(kid, dx, dy, dz, h):
    """Return ``(W, dW/dx, dW/dy, dW/dz)`` at ``(dx, dy, dz) = x - x_j``."""
    if kid == CUBIC_TENSOR:
        wx, dwx = _cubic_1d(dx, h)
        wy, dwy = _cubic_1d(dy, h)
        wz, dwz = _cubic_1d(dz, h)
        return wx * wy * wz, dwx * wy * wz, wx * dwy * wz, wx * wy * dwz
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    q = r / h
    if q >= 2.0:
        return 0.0, 0.0, 0.0, 0.0
    sig = (1.0 / (math.pi * h * h * h) if kid == CUBIC
           else 21.0 / (16.0 * math.pi * h * h * h))      # WENDLAND2
    w, dwdr = radial(kid, q, h, sig)
    if r > 1e-300:
        ir = 1.0 / r
        return w, dwdr * dx * ir, dwdr * dy * ir, dwdr * dz * ir
    return w, 0.0, 0.0, 0.0


@numba.njit(cache=True)
def kernel_values3(kid, dx, dy, dz, h):
    """Vectorised :func:`kernel3` for tests: arrays of W and its gradient."""
    n = dx.shape[0]
    w = np.empty(n)
    gx = np.empty(n)
    gy = np.empty(n)
    gz = np.empty(n)
    for i in range(n):
        w[i], gx[i], gy[i], gz[i] = kernel3(kid, dx[i], dy[i], dz[i], h)
    return w, gx, gy, gz


@numba.njit(inline="always", fastmath=True)
def kernel_row3(kid, S, n, h):
    """The kernel along one row of ``n`` pairs, in a form the compiler
    vectorises.  ``S`` is a (8, >= n) scratch: on entry ``S[4:7, p]`` the
    scaled offsets ``(x_j - x)/h`` and ``S[7, p]`` a factor ``v_p``; on
    return ``S[3, p] = v_p W`` and ``S[0:3, p] = v_p grad W`` (the gradient
    with respect to the evaluation point, as :func:`kernel3`).

    Why not :func:`kernel3` pair by pair: its branches (the piece of the
    spline, the support) keep the loop scalar; written with ``max`` the
    pieces need none, and a loop per kernel keeps the kernel test outside.
    Why one scratch array: with the inputs and outputs in separate arrays
    the compiler could not rule out that they overlap and left the loop
    scalar (8.6 against 3.7 ms over the 1.5M pairs of a 23,040-particle
    3D dam break).  The pieces, in ``q = r/h``: the cubic spline's
    ``(2 - q)^3/4 - (1 - q)^3`` with each bracket clipped at 0 is (18) on
    both pieces; Wendland C2's ``(1 - q/2)`` clipped at 0.  The radial
    gradient ``W'(r) (x - x_j)/r`` is ``c (x_j - x)/h`` with
    ``c = -W'(q)/(h q)``, finite at ``q = 0``."""
    ih = 1.0 / h
    if kid == CUBIC_TENSOR:
        s1 = 2.0 / (3.0 * h)           # (19): three 1D splines, alpha = 2/3
        for p in range(n):
            w0, d0 = _spline_row(S[4, p])
            w1, d1 = _spline_row(S[5, p])
            w2, d2 = _spline_row(S[6, p])
            v = S[7, p] * s1 * s1 * s1
            S[3, p] = v * w0 * w1 * w2
            S[0, p] = v * ih * d0 * w1 * w2
            S[1, p] = v * ih * w0 * d1 * w2
            S[2, p] = v * ih * w0 * w1 * d2
    elif kid == CUBIC:
        sig = 1.0 / (math.pi * h * h * h)
        for p in range(n):
            px = S[4, p]
            py = S[5, p]
            pz = S[6, p]
            q = math.sqrt(px * px + py * py + pz * pz)
            t2 = max(2.0 - q, 0.0)
            t1 = max(1.0 - q, 0.0)
            v = S[7, p] * sig
            c = v * ih * (0.75 * t2 * t2 - 3.0 * t1 * t1) / max(q, 1e-300)
            S[3, p] = v * (0.25 * t2 * t2 * t2 - t1 * t1 * t1)
            S[0, p] = c * px
            S[1, p] = c * py
            S[2, p] = c * pz
    else:  # WENDLAND2
        sig = 21.0 / (16.0 * math.pi * h * h * h)
        for p in range(n):
            px = S[4, p]
            py = S[5, p]
            pz = S[6, p]
            q = math.sqrt(px * px + py * py + pz * pz)
            t = max(1.0 - 0.5 * q, 0.0)
            t3 = t * t * t
            v = S[7, p] * sig
            c = v * ih * 5.0 * t3
            S[3, p] = v * t3 * t * (2.0 * q + 1.0)
            S[0, p] = c * px
            S[1, p] = c * py
            S[2, p] = c * pz


@numba.njit(inline="always", fastmath=True)
def _spline_row(u):
    """The 1D cubic spline of :func:`gsph.kernels._cubic_1d` at the scaled
    offset ``u = (x_j - x)/h``, without its ``2/(3h)``: ``(w, h dw/dx)``."""
    s = abs(u)
    t2 = max(2.0 - s, 0.0)
    t1 = max(1.0 - s, 0.0)
    return (0.25 * t2 * t2 * t2 - t1 * t1 * t1,
            u * (0.75 * t2 * t2 - 3.0 * t1 * t1) / max(s, 1e-300))
