"""Kernels W(x - x_j, h) and their gradients with respect to the evaluation
point x, in 2D.  All have support radius 2h (a square of half-side 2h for the
tensor product).

- ``cubic``: cubic spline (18),
  ``W = 10/(7 pi h^2) {1 - 3/2 s^2 + 3/4 s^3 (s<1); 1/4 (2-s)^3 (1<=s<2)}``.
- ``cubic_tensor``: tensor product (19) of the 1D cubic spline
  (``alpha = 2/3``): ``W = W1(x^1 - x_j^1) W1(x^2 - x_j^2)``.
- ``wendland2``: Wendland C2, ``W = 7/(4 pi h^2) (1 - q/2)^4 (2q + 1)``.

Kernels are selected by integer id inside compiled loops; :data:`KERNELS`
maps option names to ids.
"""
from __future__ import annotations

import math

import numba
import numpy as np

CUBIC, CUBIC_TENSOR, WENDLAND2 = 0, 1, 2
KERNELS = {"cubic": CUBIC, "cubic_tensor": CUBIC_TENSOR, "wendland2": WENDLAND2}
#: True where the support is the square |dx|,|dy| < 2h instead of the disc.
BOX_SUPPORT = {CUBIC: False, CUBIC_TENSOR: True, WENDLAND2: False}
SUPPORT = 2.0  # support radius in units of h


@numba.njit(inline="always", cache=True)
def _cubic_1d(u, h):
    """1D cubic spline value and derivative d/du at signed distance u."""
    s = abs(u) / h
    sig = 2.0 / (3.0 * h)
    if s < 1.0:
        w = sig * (1.0 - 1.5 * s * s + 0.75 * s * s * s)
        dw = sig / h * (-3.0 * s + 2.25 * s * s)
    elif s < 2.0:
        t = 2.0 - s
        w = sig * 0.25 * t * t * t
        dw = -sig / h * 0.75 * t * t
    else:
        return 0.0, 0.0
    if u < 0.0:
        dw = -dw
    return w, dw


@numba.njit(inline="always", cache=True)
def radial(kid, q, h, sig):
    """The radial kernels' ``(W, dW/dr)`` at ``q = r/h < 2``, ``sig`` the
    normalisation of the dimension (:func:`kernel`, :func:`gsph.kernels3d.kernel3`)."""
    if kid == CUBIC:
        if q < 1.0:
            w = sig * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
            dwdr = sig / h * (-3.0 * q + 2.25 * q * q)
        else:
            t = 2.0 - q
            w = sig * 0.25 * t * t * t
            dwdr = -sig / h * 0.75 * t * t
    else:  # WENDLAND2
        t = 1.0 - 0.5 * q
        t3 = t * t * t
        w = sig * t3 * t * (2.0 * q + 1.0)
        dwdr = -5.0 * q * sig * t3 / h
    return w, dwdr


@numba.njit(inline="always", cache=True)
def kernel(kid, dx, dy, h):
    """Return ``(W, dW/dx, dW/dy)`` at ``(dx, dy) = x - x_j``."""
    if kid == CUBIC_TENSOR:
        wx, dwx = _cubic_1d(dx, h)
        wy, dwy = _cubic_1d(dy, h)
        return wx * wy, dwx * wy, wx * dwy
    r = math.sqrt(dx * dx + dy * dy)
    q = r / h
    if q >= 2.0:
        return 0.0, 0.0, 0.0
    sig = (10.0 / (7.0 * math.pi * h * h) if kid == CUBIC
           else 7.0 / (4.0 * math.pi * h * h))      # WENDLAND2
    w, dwdr = radial(kid, q, h, sig)
    if r > 1e-300:
        return w, dwdr * dx / r, dwdr * dy / r
    return w, 0.0, 0.0


@numba.njit(cache=True)
def kernel_values(kid, dx, dy, h):
    """Vectorised :func:`kernel` for tests: arrays of W, dW/dx, dW/dy."""
    n = dx.shape[0]
    w = np.empty(n)
    gx = np.empty(n)
    gy = np.empty(n)
    for i in range(n):
        w[i], gx[i], gy[i] = kernel(kid, dx[i], dy[i], h)
    return w, gx, gy
