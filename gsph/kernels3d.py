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
