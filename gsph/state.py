"""The state ``Y = [x, v, rho]`` of the time stepping, defined once.

A rank's block of the state Vec holds its ``n`` particles' positions
(``n * dim``, particle after particle), then their velocity parameters
(``n * dim``), then their densities (``n``).  Everything that reads or
writes the state, its rates or a restart file's packed copy goes through
:func:`split` and :func:`join`; the TS's rates have the same layout.
:func:`field_dm` tells PETSc the same layout: the TS's DM names the three
fields, and its field decomposition gives each one's IS.
"""
from __future__ import annotations

import numpy as np
from petsc4py import PETSc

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


def _section(comm, n: int, dim: int, start: int = 0) -> PETSc.Section:
    """One point per field, holding the field's block of a rank's ``n``
    particles; offsets from ``start`` (0: the local section; the rank's
    first entry: the global one)."""
    sec = PETSc.Section().create(comm=comm)
    sec.setNumFields(len(FIELDS))
    sizes = (dim * n, dim * n, n)
    for f, name in enumerate(FIELDS):
        sec.setFieldName(f, name)
        sec.setFieldComponents(f, dim if f < 2 else 1)
    sec.setChart(0, len(FIELDS))
    for p, size in enumerate(sizes):
        sec.setDof(p, size)
        sec.setFieldDof(p, p, size)
    sec.setUp()
    offset = start
    for p, size in enumerate(sizes):
        sec.setOffset(p, offset)
        sec.setFieldOffset(p, p, offset)
        offset += size
    return sec


def field_dm(Y: PETSc.Vec, dim: int) -> PETSc.DMShell:
    """A DMShell over the state Vec ``Y`` whose sections give its fields
    ``x``, ``v``, ``rho``: ``dm.createFieldDecomposition()`` returns their
    names and ISs (global indices), as a DMSwarm's fields would."""
    comm = Y.getComm()
    n = Y.getLocalSize() // width(dim)
    dm = PETSc.DMShell().create(comm=comm)
    dm.setGlobalVector(Y)
    dm.setSection(_section(PETSc.COMM_SELF, n, dim))
    dm.setGlobalSection(_section(comm, n, dim, Y.getOwnershipRange()[0]))
    return dm
