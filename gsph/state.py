"""The state ``Y = [x, v, rho]`` of the time stepping, defined once.

A rank's block of the state Vec holds its ``n`` particles' positions
(``n * dim``, particle after particle), then their velocity parameters
(``n * dim``), then their densities (``n``).  Everything that reads or
writes the state, its rates or a restart file's packed copy goes through
:func:`split` and :func:`join`; the TS's rates have the same layout.
"""
from __future__ import annotations

import numpy as np

FIELDS = ("x", "v", "rho")


def width(dim: int) -> int:
    """Entries per particle: ``dim`` positions, ``dim`` velocities, a density."""
    return 2 * dim + 1


def count(a, dim: int) -> int:
    """The particles of a packed array ``a``."""
    return len(a) // width(dim)


def split(a, dim: int, n: int | None = None):
    """Views ``(x (n, dim), v (n, dim), rho (n,))`` of a packed array (a
    writable array gives writable views)."""
    n = count(a, dim) if n is None else n
    d = dim * n
    return a[:d].reshape(n, dim), a[d:2 * d].reshape(n, dim), a[2 * d:2 * d + n]


def join(x, v, rho) -> np.ndarray:
    """The packed array of ``x``, ``v`` and ``rho``."""
    return np.concatenate([np.ravel(x), np.ravel(v), np.ravel(rho)])


def rows_of(a, dim: int, rows, n: int | None = None) -> np.ndarray:
    """The packed array of the particles ``rows`` of a packed array."""
    x, v, rho = split(np.asarray(a, dtype=float), dim, n)
    return join(x[rows], v[rows], rho[rows])
