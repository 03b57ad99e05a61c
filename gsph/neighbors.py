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


@numba.njit(cache=True)
def _bin(xs, lo0, lo1, cell, ncx, ncy):
    n = xs.shape[0]
    ncell = ncx * ncy
    counts = np.zeros(ncell + 1, dtype=np.int64)
    cid = np.empty(n, dtype=np.int64)
    for j in range(n):
        cx = int((xs[j, 0] - lo0) / cell)
        cy = int((xs[j, 1] - lo1) / cell)
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        c = cx * ncy + cy
        cid[j] = c
        counts[c + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for j in range(n):
        c = cid[j]
        order[fill[c]] = j
        fill[c] += 1
    return counts, order


@numba.njit(cache=True)
def _query(xq, xs, lo0, lo1, cell, ncx, ncy, start, order, cutoff, box):
    nq = xq.shape[0]
    c2 = cutoff * cutoff
    indptr = np.zeros(nq + 1, dtype=np.int32)
    # pass 1: count; pass 2: fill (no per-point allocation)
    for rep in range(2):
        if rep == 1:
            for q in range(nq):
                indptr[q + 1] += indptr[q]
            indices = np.empty(indptr[nq], dtype=np.int32)
        else:
            indices = np.empty(0, dtype=np.int32)
        for q in range(nq):
            x0 = xq[q, 0]
            x1 = xq[q, 1]
            cx = int(np.floor((x0 - lo0) / cell))
            cy = int(np.floor((x1 - lo1) / cell))
            k = indptr[q]
            cnt = 0
            for ix in range(max(cx - 1, 0), min(cx + 2, ncx)):
                for iy in range(max(cy - 1, 0), min(cy + 2, ncy)):
                    c = ix * ncy + iy
                    for p in range(start[c], start[c + 1]):
                        j = order[p]
                        d0 = x0 - xs[j, 0]
                        d1 = x1 - xs[j, 1]
                        if box:
                            inside = abs(d0) < cutoff and abs(d1) < cutoff
                        else:
                            inside = d0 * d0 + d1 * d1 < c2
                        if inside:
                            if rep == 1:
                                indices[k + cnt] = j
                            cnt += 1
            if rep == 0:
                indptr[q + 1] = cnt
    return indptr, indices


def neighbor_lists(xq: np.ndarray, xs: np.ndarray, cutoff: float,
                   box: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of the nodes ``xs`` within ``cutoff`` of each point ``xq``.

    Serial (no communication).  Cost O(len(xq) + len(xs)).
    """
    xq = np.ascontiguousarray(xq, dtype=np.float64)
    xs = np.ascontiguousarray(xs, dtype=np.float64)
    if xs.shape[0] == 0 or xq.shape[0] == 0:
        return np.zeros(xq.shape[0] + 1, dtype=np.int32), np.zeros(0, np.int32)
    lo = xs.min(axis=0) - 1e-9 * cutoff
    hi = xs.max(axis=0)
    ncx = max(1, int((hi[0] - lo[0]) / cutoff) + 1)
    ncy = max(1, int((hi[1] - lo[1]) / cutoff) + 1)
    start, order = _bin(xs, lo[0], lo[1], cutoff, ncx, ncy)
    return _query(xq, xs, lo[0], lo[1], cutoff, ncx, ncy, start, order,
                  cutoff, box)
