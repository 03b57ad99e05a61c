"""The kernels W(x - x_j, h): their ids, supports and the parts that do not
depend on the dimension.  All have support radius 2h (a square or cube of
half-side 2h for the tensor product).

- ``cubic``: cubic spline (18),
  ``W = alpha_d/h^d {1 - 3/2 s^2 + 3/4 s^3 (s<1); 1/4 (2-s)^3 (1<=s<2)}``,
  ``alpha_2 = 10/(7 pi)``, ``alpha_3 = 1/pi``.
- ``cubic_tensor``: tensor product (19) of the 1D cubic spline
  (``alpha = 2/3``): ``W = W1(x^1 - x_j^1) W1(x^2 - x_j^2) ...``.
- ``wendland2``: Wendland C2, ``W = alpha_d/h^d (1 - q/2)^4 (2q + 1)``,
  ``alpha_2 = 7/(4 pi)``, ``alpha_3 = 21/(16 pi)``.

The kernels of each dimension, ``kernel(kid, dx, .., h)`` and its
vectorised and row forms, are in :mod:`gsph.generated.kernels2` and
:mod:`gsph.generated.kernels3`, written from one template
(:mod:`gsph.codegen`).  Kernels are selected by integer id inside compiled
loops; :data:`KERNELS` maps option names to ids.
"""
from __future__ import annotations


import numba

CUBIC, CUBIC_TENSOR, WENDLAND2 = 0, 1, 2
KERNELS = {"cubic": CUBIC, "cubic_tensor": CUBIC_TENSOR, "wendland2": WENDLAND2}
#: True where the support is the square |dx|,|dy| < 2h instead of the disc.
BOX_SUPPORT = {CUBIC: False, CUBIC_TENSOR: True, WENDLAND2: False}
SUPPORT = 2.0  # support radius in units of h


@numba.njit(inline="always", cache=True)
def cubic_1d(u, h):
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
    normalisation of the dimension (the ``kernel`` of
    :mod:`gsph.generated.kernels2` and :mod:`gsph.generated.kernels3`)."""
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
