"""Boundary (wall) particles of 3D cases: the faces of a box on a lattice.

The 2D walls (:mod:`gsph.walls`) are rows of points a fraction (paper:
one third) of the fluid spacing apart along polylines.  In 3D the same
spacing holds in both directions of each face: the points of a lattice of
the box's surface, each face's ``round(extent / spacing)`` intervals
(method.md section 7).  A point's normal is the normalised sum of the
inward normals of the faces it lies on, so edge and corner points push
along the bisector, as the 2D polyline's vertices do.
"""
from __future__ import annotations

import numpy as np


def _divisions(extent: float, spacing: float) -> int:
    return max(1, int(round(extent / spacing)))


def box_tank(length: float, width: float, height: float, spacing: float):
    """Open-top box ``[0, length] x [0, width] x [0, height]``: the bottom
    ``z = 0`` and the four side walls up to ``height``, normals into the
    box.  Returns (positions (n, 3), normals (n, 3))."""
    m = [_divisions(e, spacing) for e in (length, width, height)]
    axes = [np.linspace(0.0, e, k + 1) for e, k in zip((length, width, height), m)]
    I, J, K = np.meshgrid(*(np.arange(k + 1) for k in m), indexing="ij")
    I, J, K = I.ravel(), J.ravel(), K.ravel()
    normal = np.zeros((len(I), 3))
    normal[:, 0] = (I == 0).astype(float) - (I == m[0])
    normal[:, 1] = (J == 0).astype(float) - (J == m[1])
    normal[:, 2] = (K == 0).astype(float)
    on = np.any(normal != 0.0, axis=1)
    x = np.column_stack([axes[0][I[on]], axes[1][J[on]], axes[2][K[on]]])
    n = normal[on]
    return x, n / np.linalg.norm(n, axis=1)[:, None]


def box_tank_count(length: float, width: float, height: float, spacing: float) -> int:
    """The number of points of :func:`box_tank`, without building them."""
    a, b, c = (_divisions(e, spacing) for e in (length, width, height))
    total = (a + 1) * (b + 1) * (c + 1)
    interior = max(0, a - 1) * max(0, b - 1) * c      # off every face (the top is open)
    return total - interior


def lattice3(lo, hi, dx):
    """Cubic lattice of spacing ``dx`` filling the box ``lo``-``hi``, points
    half a spacing from its faces."""
    axes = []
    for a, b in zip(lo, hi):
        k = max(1, int(round((b - a) / dx)))
        axes.append(a + (np.arange(k) + 0.5) * dx)
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def lattice3_count(lo, hi, dx) -> int:
    """The number of points of :func:`lattice3`."""
    n = 1
    for a, b in zip(lo, hi):
        n *= max(1, int(round((b - a) / dx)))
    return n
