"""The shape functions of a set of points, in any dimension.

:class:`ShapeFunctions` holds ``N_j(x_q)`` and ``grad N_j(x_q)`` along a
CSR structure (rows: points ``q``, columns: nodes ``j``); the gradient is
a tuple of its ``dim`` components, each an (nnz,) array (with MLS the rows
of the one (dim, nnz) block the MLS row writes, :attr:`ShapeFunctions.dN`),
which the compiled kernels take as ``*sf.grads``.  :mod:`gsph.shape`
evaluates them; :func:`column_filter` and :func:`by_node`,
:func:`pair_pattern` and :func:`csr_rows` are the CSR operations the mass
and pressure matrices and the wall loads share.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .binning import cell_order

#: the shape functions: SPH (1), Shepard, linear MLS (8)-(15)
SPH, SHEPARD, MLS = 0, 1, 2
SHAPES = {"sph": SPH, "shepard": SHEPARD, "mls": MLS}
#: the MLS weights: ``W_j V_j`` (MLS-RKPM, (11)) or ``W_j`` (classic MLS, (12))
WEIGHT_RKPM, WEIGHT_MLS = 0, 1
WEIGHTS = {"rkpm": WEIGHT_RKPM, "mls": WEIGHT_MLS}


@dataclass
class ShapeFunctions:
    """N_j(x_q) and grad N_j(x_q) stored along a CSR structure."""
    indptr: np.ndarray   # (nq+1,) int32
    indices: np.ndarray  # (nnz,) int32, node ids
    N: np.ndarray        # (nnz,)
    grads: tuple | None  # dim arrays (nnz,); None where only the values were kept
    fallback: np.ndarray  # (nq,) int8: 1 where MLS fell back to Shepard
    #: (density, velocity) of the fixed boundary nodes that follow the
    #: particles as columns n.. (None: no fixed nodes)
    fixed: tuple | None = None

    @property
    def n_points(self) -> int:
        return self.indptr.shape[0] - 1

    def _component(self, c: int):
        return None if self.grads is None or len(self.grads) <= c else self.grads[c]

    @property
    def dN(self) -> np.ndarray | None:
        """The gradients as one (dim, nnz) array: the block the MLS row
        wrote, whose rows are ``grads`` (no copy), or their stack where the
        rows were gathered apart (a fluid-column view, a concatenation)."""
        if self.grads is None:
            return None
        base = self.grads[0].base
        if (base is not None and base.ndim == 2 and base.shape[0] == len(self.grads)
                and all(g.base is base for g in self.grads)
                and base.shape[1] == self.grads[0].shape[0]):
            return base
        return np.stack(self.grads)

    @property
    def dNx(self) -> np.ndarray | None:
        return self._component(0)

    @property
    def dNy(self) -> np.ndarray | None:
        return self._component(1)

    @property
    def dNz(self) -> np.ndarray | None:
        return self._component(2)

    def fluid_columns(self, n: int) -> "ShapeFunctions":
        """The same functions restricted to the columns ``j < n`` (the fluid
        particles; columns ``>= n`` are fixed boundary nodes)."""
        if self.indices.size == 0 or int(self.indices.max()) < n:
            return self
        ip, keep = column_filter(self.indptr, self.indices, n)
        grads = None if self.grads is None else tuple(g[keep] for g in self.grads)
        return ShapeFunctions(ip, self.indices[keep], self.N[keep], grads, self.fallback)


def concat_shape(a: ShapeFunctions, b: ShapeFunctions) -> ShapeFunctions:
    """Rows of ``a`` followed by the rows of ``b`` (same columns)."""
    ip = np.concatenate([a.indptr, b.indptr[1:] + a.indptr[-1]]).astype(np.int32)
    return ShapeFunctions(ip, np.concatenate([a.indices, b.indices]),
                          np.concatenate([a.N, b.N]),
                          tuple(np.concatenate([u, w]) for u, w in zip(a.grads, b.grads)),
                          np.concatenate([a.fallback, b.fallback]),
                          a.fixed if a.fixed is not None else b.fixed)


@numba.njit(cache=True)
def column_filter(indptr, indices, n):
    """CSR row pointers and the kept entries for the columns < n."""
    nq = indptr.shape[0] - 1
    out = np.zeros(nq + 1, dtype=indptr.dtype)
    keep = np.zeros(indices.shape[0], dtype=np.bool_)
    for k in range(nq):
        c = 0
        for p in range(indptr[k], indptr[k + 1]):
            if indices[p] < n:
                keep[p] = True
                c += 1
        out[k + 1] = out[k] + c
    return out, keep


def csr_rows(ptr) -> np.ndarray:
    """The row of each entry of a CSR."""
    return np.repeat(np.arange(len(ptr) - 1), np.diff(ptr))


@numba.njit(cache=True)
def by_node(indptr, indices, n_cols):
    """The pairs of a CSR (points x nodes) grouped by node: for node ``c``,
    ``trow[tptr[c]:tptr[c+1]]`` are its points and ``tpos`` the pairs'
    positions in the CSR (a stable counting sort of the columns)."""
    tptr, tpos = cell_order(indices, n_cols)
    row = np.empty(indices.shape[0], dtype=np.int64)
    for k in range(indptr.shape[0] - 1):
        for p in range(indptr[k], indptr[k + 1]):
            row[p] = k
    return tptr, row[tpos], tpos


@numba.njit(cache=True)
def pair_pattern(indptr, indices, n, n_rows):
    """The rows ``0..n_rows-1`` of ``N^T D N``'s pattern over ``n`` nodes
    (node i against every node sharing a point with it): the row starts,
    and :func:`by_node`'s grouping the matrices are filled from."""
    tptr, trow, tpos = by_node(indptr, indices, n)
    marker = np.full(n, -1, dtype=np.int64)
    mptr = np.zeros(n_rows + 1, dtype=np.int32)
    for i in range(n_rows):
        cnt = 0
        for t in range(tptr[i], tptr[i + 1]):
            k = trow[t]
            for p in range(indptr[k], indptr[k + 1]):
                j = indices[p]
                if marker[j] != i:
                    marker[j] = i
                    cnt += 1
        mptr[i + 1] = mptr[i] + cnt
    return mptr, tptr, trow, tpos
