"""Cell-list neighbour search in 3D, O(n), compiled with numba.

:func:`neighbor_lists3` is :func:`gsph.neighbors.neighbor_lists` for points
of three coordinates: for each evaluation point ``x_q`` the nodes ``x_j``
with ``|x_q - x_j| < cutoff`` (or ``max(|dx|, |dy|, |dz|) < cutoff`` for
the cube support of tensor-product kernels), as CSR ``(indptr, indices)``
of PETSc's integer type (int32).  The same algorithm: nodes binned into
cells of the cutoff and copied in cell order, each query searching the
3 x 3 x 3 cells around its own, the ``3`` cells of one z-column being one
contiguous range; rows written straight into the CSR arrays, grown when
full.  Cells of half the cutoff searched 5 x 5 x 5 (or a third, 7 x 7 x 7)
test fewer candidates (15.6 or 12.7 cutoff^3 instead of 27) but are no
faster (docs/benchmarks.md).

Separate compiled loops rather than a dimension argument to the 2D ones:
the 2D search is tuned to the last copy (its docstrings give the
measurements), and a loop over a run-time number of coordinates would put
an inner loop, and its bound checks, where the 2D code has two scalar
differences.  The dimension-free parts are shared with
:mod:`gsph.neighbors`: the counting sort by cell (``cell_order``), the
bounding box (``bounding_box``), ``sort_rows`` and ``max_abs_difference``.
"""
from __future__ import annotations

import numba
import numpy as np

from .binning import bounding_box, cell_order

#: First guess of neighbours per point: the 74 of a ball of radius 2.6 dx
#: (h = 1.3 dx) on a cubic lattice, plus a margin.
_GUESS = 80


@numba.njit(cache=True)
def bin3(xs, lo0, lo1, lo2, cell, ncx, ncy, ncz):
    """Counting sort of the nodes by cell ``(cx ncy + cy) ncz + cz``:
    the cell starts (``ncell + 1``) and the nodes in cell order."""
    n = xs.shape[0]
    ncell = ncx * ncy * ncz
    cid = np.empty(n, dtype=np.int64)
    for j in range(n):
        cx = min(max(int((xs[j, 0] - lo0) / cell), 0), ncx - 1)
        cy = min(max(int((xs[j, 1] - lo1) / cell), 0), ncy - 1)
        cz = min(max(int((xs[j, 2] - lo2) / cell), 0), ncz - 1)
        cid[j] = (cx * ncy + cy) * ncz + cz
    return cell_order(cid, ncell)


@numba.njit(cache=True)
def _query3(xq, xs, lo, cell, ncx, ncy, ncz, start, order, cutoff, box):
    """The query, point after point, against the nodes in cell order (see
    :func:`gsph.neighbors._query`, here with R = 1): a row lists its nodes
    in cell order, within a cell by node id."""
    nq = xq.shape[0]
    ns = xs.shape[0]
    c2 = cutoff * cutoff
    lo0, lo1, lo2 = lo[0], lo[1], lo[2]
    xs_s = np.empty((ns, 3))
    for p in range(ns):
        for c in range(3):
            xs_s[p, c] = xs[order[p], c]
    indptr = np.empty(nq + 1, dtype=np.int32)
    indptr[0] = 0
    cap = max(1024, _GUESS * nq)
    indices = np.empty(cap, dtype=np.int32)
    k = 0
    for q in range(nq):
        x0 = xq[q, 0]
        x1 = xq[q, 1]
        x2 = xq[q, 2]
        cx = min(max(int((x0 - lo0) / cell), 0), ncx - 1)
        cy = min(max(int((x1 - lo1) / cell), 0), ncy - 1)
        cz = min(max(int((x2 - lo2) / cell), 0), ncz - 1)
        zlo = max(cz - 1, 0)
        zhi = min(cz + 2, ncz)
        for ix in range(max(cx - 1, 0), min(cx + 2, ncx)):
            for iy in range(max(cy - 1, 0), min(cy + 2, ncy)):
                col = (ix * ncy + iy) * ncz
                p0 = start[col + zlo]
                p1 = start[col + zhi]
                if k + (p1 - p0) > cap:
                    # grown to the rows so far extrapolated to all, plus 10 %
                    cap = max(k + (p1 - p0), (11 * k * nq) // (10 * (q + 1)) + 1024)
                    grown = np.empty(cap, dtype=np.int32)
                    grown[:k] = indices[:k]
                    indices = grown
                # every candidate written, the count advanced only for a
                # neighbour: no branch to mispredict on the one in seven
                # candidates that is
                if box:
                    for p in range(p0, p1):
                        indices[k] = order[p]
                        k += ((abs(x0 - xs_s[p, 0]) < cutoff) & (abs(x1 - xs_s[p, 1]) < cutoff)
                              & (abs(x2 - xs_s[p, 2]) < cutoff))
                else:
                    for p in range(p0, p1):
                        d0 = x0 - xs_s[p, 0]
                        d1 = x1 - xs_s[p, 1]
                        d2 = x2 - xs_s[p, 2]
                        indices[k] = order[p]
                        k += d0 * d0 + d1 * d1 + d2 * d2 < c2
        indptr[q + 1] = k
    if 4 * k < 3 * cap:     # trimmed when more than a quarter is unused
        return indptr, indices[:k].copy()
    return indptr, indices[:k]


def neighbor_lists3(xq: np.ndarray, xs: np.ndarray, cutoff: float,
                    box: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of the 3D nodes ``xs`` (n, 3) within ``cutoff`` of each
    point ``xq`` (m, 3).  Serial (no communication).  Cost O(m + n)."""
    xq = np.ascontiguousarray(xq, dtype=np.float64)
    xs = np.ascontiguousarray(xs, dtype=np.float64)
    if xs.shape[0] == 0 or xq.shape[0] == 0:
        return np.zeros(xq.shape[0] + 1, dtype=np.int32), np.zeros(0, np.int32)
    # the cell grid spans only the nodes near the query points' box (as in 2D:
    # far walls would otherwise make a grid of empty cells, cubed here)
    same = xq is xs
    qmin, qmax = bounding_box(xq)
    if not same:
        near = np.all((xs >= qmin - cutoff) & (xs <= qmax + cutoff), axis=1)
        if not near.all():
            keep = np.flatnonzero(near)
            if keep.size == 0:
                return np.zeros(xq.shape[0] + 1, dtype=np.int32), np.zeros(0, np.int32)
            ip, ind = neighbor_lists3(xq, xs[keep], cutoff, box)
            return ip, keep[ind].astype(np.int32)
    smin, smax = (qmin, qmax) if same else bounding_box(xs)
    lo = smin - 1e-9 * cutoff
    nc = [max(1, int((smax[c] - lo[c]) / cutoff) + 1) for c in range(3)]
    start, order = bin3(xs, lo[0], lo[1], lo[2], cutoff, nc[0], nc[1], nc[2])
    return _query3(xq, xs, lo, cutoff, nc[0], nc[1], nc[2], start, order, cutoff, box)
