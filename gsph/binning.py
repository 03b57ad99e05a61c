"""The parts of the cell-list searches that do not depend on the
dimension: the counting sort of nodes by cell, and the bounding box."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def cell_order(cid, ncell):
    """Counting sort of the nodes by their cell ids ``cid``: the cell starts
    (``ncell + 1``) and the nodes in cell order (any dimension)."""
    n = cid.shape[0]
    counts = np.zeros(ncell + 1, dtype=np.int64)
    for j in range(n):
        counts[cid[j] + 1] += 1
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
def bounding_box(x):
    """Component-wise min and max of the points ``x`` (n, d) in one pass
    (numpy's ``min(axis=0)`` and ``max(axis=0)`` make a pass per component
    and a temporary each)."""
    d = x.shape[1]
    lo = x[0].copy()
    hi = x[0].copy()
    nan = np.zeros(d, dtype=np.bool_)
    for i in range(x.shape[0]):
        for c in range(d):
            v = x[i, c]
            if v < lo[c]:
                lo[c] = v
            elif v > hi[c]:
                hi[c] = v
            elif v != v:
                nan[c] = True
    for c in range(d):      # as numpy: a NaN makes its component NaN
        if nan[c]:
            lo[c] = np.nan
            hi[c] = np.nan
    return lo, hi
