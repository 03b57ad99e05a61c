"""Cell-list neighbour search, O(n), compiled with numba.

:func:`neighbor_lists` returns, for each evaluation point ``x_q``, the nodes
``x_j`` with ``|x_q - x_j| < cutoff`` (or ``max(|dx|, |dy|) < cutoff`` for the
square support of tensor-product kernels) as a CSR structure
``(indptr, indices)`` of PETSc's integer type (int32), so it can be handed to
a PETSc AIJ matrix without copying.
"""
from __future__ import annotations

import numba
import numpy as np

from .binning import bounding_box, cell_order
from .neighbors3d import neighbor_lists3


@numba.njit(cache=True)
def _bin(xs, lo0, lo1, cell, ncx, ncy):
    n = xs.shape[0]
    ncell = ncx * ncy
    cid = np.empty(n, dtype=np.int64)
    for j in range(n):
        cx = int((xs[j, 0] - lo0) / cell)
        cy = int((xs[j, 1] - lo1) / cell)
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        cid[j] = cx * ncy + cy
    return cell_order(cid, ncell)


@numba.njit(cache=True)
def _query(xq, xs, lo0, lo1, cell, ncx, ncy, start, order, cutoff, box, R):
    """The neighbour query, one point after the other, against the nodes
    copied in cell order (contiguous): the ``2R+1`` cells of one column of
    the search square are consecutive, so each column is one range.  Row q
    lists its nodes in cell order (within a cell by node id), as the
    binning of the nodes gives them.  The rows go straight into the CSR
    arrays, grown when full (and copied to their size at the end only if
    more than a quarter is unused): no per-query bound buffer (it was
    sized by the (2R+1)^2 cell counts, about three times the neighbours)
    and no binning of the query points.  The first guess, 24 per point,
    holds the 21 of h = 1.3 dx with the round supports; the copy that trims
    a guess more than a quarter too large took 6 % of the search at 1.5e5
    points with an eighth."""
    nq = xq.shape[0]
    ns = xs.shape[0]
    c2 = cutoff * cutoff
    xs_s = np.empty((ns, 2))
    for p in range(ns):
        xs_s[p, 0] = xs[order[p], 0]
        xs_s[p, 1] = xs[order[p], 1]
    indptr = np.empty(nq + 1, dtype=np.int32)
    indptr[0] = 0
    cap = max(1024, 24 * nq)
    indices = np.empty(cap, dtype=np.int32)
    k = 0
    for q in range(nq):
        x0 = xq[q, 0]
        x1 = xq[q, 1]
        # the query's cell, as _bin computes it
        cx = int((x0 - lo0) / cell)
        cy = int((x1 - lo1) / cell)
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        ylo = max(cy - R, 0)
        yhi = min(cy + R + 1, ncy)
        for ix in range(max(cx - R, 0), min(cx + R + 1, ncx)):
            p0 = start[ix * ncy + ylo]
            p1 = start[ix * ncy + yhi]
            if k + (p1 - p0) > cap:
                # grown to the rows so far extrapolated to all, plus 10 %
                cap = max(k + (p1 - p0), (11 * k * nq) // (10 * (q + 1)) + 1024)
                grown = np.empty(cap, dtype=np.int32)
                grown[:k] = indices[:k]
                indices = grown
            # every candidate written, the count advanced only for a
            # neighbour: no branch to mispredict (as in gsph.neighbors3d)
            if box:
                for p in range(p0, p1):
                    indices[k] = order[p]
                    k += (abs(x0 - xs_s[p, 0]) < cutoff) & (abs(x1 - xs_s[p, 1]) < cutoff)
            else:
                for p in range(p0, p1):
                    d0 = x0 - xs_s[p, 0]
                    d1 = x1 - xs_s[p, 1]
                    indices[k] = order[p]
                    k += d0 * d0 + d1 * d1 < c2
        indptr[q + 1] = k
    if 4 * k < 3 * cap:     # trimmed when more than a quarter is unused
        return indptr, indices[:k].copy()
    return indptr, indices[:k]


@numba.njit(cache=True)
def max_abs_difference(a, b) -> float:
    """``max |a - b|`` over the entries of two (n, dim) arrays, 0 for none and
    NaN if any is (as ``np.max(np.abs(a - b), initial=0.0)``, without the
    two temporaries): how far the points moved since a list with a skin was
    built."""
    m = 0.0
    for i in range(a.shape[0]):
        for c in range(a.shape[1]):
            d = abs(a[i, c] - b[i, c])
            if d > m:
                m = d
            elif d != d:
                return np.nan
    return m


@numba.njit(cache=True)
def sort_rows(indptr, indices):
    """Sort the column indices of every CSR row in place."""
    for q in range(indptr.shape[0] - 1):
        a, b = indptr[q], indptr[q + 1]
        if b - a > 1:
            indices[a:b] = np.sort(indices[a:b])


def neighbor_lists(xq: np.ndarray, xs: np.ndarray, cutoff: float,
                   box: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of the nodes ``xs`` within ``cutoff`` of each point ``xq``.

    Serial (no communication).  Cost O(len(xq) + len(xs)).  The search of
    the points' dimension (their columns) runs: :func:`neighbor_lists2`, or
    :func:`gsph.neighbors3d.neighbor_lists3`, so every caller serves both.
    """
    xq = np.ascontiguousarray(xq, dtype=np.float64)
    xs = np.ascontiguousarray(xs, dtype=np.float64)
    return _SEARCHES[xq.shape[1] if xq.ndim == 2 else 2](xq, xs, cutoff, box)


def neighbor_lists2(xq: np.ndarray, xs: np.ndarray, cutoff: float,
                    box: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """:func:`neighbor_lists` of 2D points (contiguous float64 arrays)."""
    if xs.shape[0] == 0 or xq.shape[0] == 0:
        return np.zeros(xq.shape[0] + 1, dtype=np.int32), np.zeros(0, np.int32)
    # only the nodes within the cutoff of the query points' box can be
    # neighbours: the cell grid spans those alone (the walls of a whole
    # tank against the fluid in a corner, or against one rank's slab,
    # would otherwise make a grid of millions of empty cells)
    same = xq is xs     # the particles' own lists: every node is near
    qmin, qmax = bounding_box(xq)
    qlo = qmin - cutoff
    qhi = qmax + cutoff
    near = None if same else ((xs[:, 0] >= qlo[0]) & (xs[:, 0] <= qhi[0]) &
                              (xs[:, 1] >= qlo[1]) & (xs[:, 1] <= qhi[1]))
    if not same and not near.all():
        keep = np.flatnonzero(near)
        if keep.size == 0:
            return np.zeros(xq.shape[0] + 1, dtype=np.int32), np.zeros(0, np.int32)
        ip, ind = neighbor_lists(xq, xs[keep], cutoff, box)
        return ip, keep[ind].astype(np.int32)
    # cells of the cutoff searched 3 x 3 (R = 2, cells of half the cutoff
    # searched 5 x 5, tests fewer candidates but costs more cell visits)
    R = 1
    cell = cutoff / R
    smin, smax = (qmin, qmax) if same else bounding_box(xs)
    lo = smin - 1e-9 * cutoff
    hi = smax
    ncx = max(1, int((hi[0] - lo[0]) / cell) + 1)
    ncy = max(1, int((hi[1] - lo[1]) / cell) + 1)
    start, order = _bin(xs, lo[0], lo[1], cell, ncx, ncy)
    return _query(xq, xs, lo[0], lo[1], cell, ncx, ncy, start, order,
                  cutoff, box, R)


_SEARCHES = {2: neighbor_lists2, 3: neighbor_lists3}
