"""Cell-list neighbour search, O(n), compiled with numba, and the helpers
of lists kept with a skin.

:func:`neighbor_lists` returns, for each evaluation point ``x_q``, the nodes
``x_j`` with ``|x_q - x_j| < cutoff`` (or ``max(|dx|, |dy|) < cutoff`` for the
square support of tensor-product kernels) as a CSR structure
``(indptr, indices)`` of PETSc's integer type (int32), so it can be handed to
a PETSc AIJ matrix without copying.
"""
from __future__ import annotations

import numba
import numpy as np

from .generated import neighbors2, neighbors3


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
    the points' dimension (their columns) runs
    (:func:`gsph.generated.neighbors2.neighbor_lists` or ``neighbors3``, one
    template), so every caller serves both.
    """
    xq = np.ascontiguousarray(xq, dtype=np.float64)
    xs = np.ascontiguousarray(xs, dtype=np.float64)
    return _SEARCHES[xq.shape[1] if xq.ndim == 2 else 2](xq, xs, cutoff, box)


_SEARCHES = {2: neighbors2.neighbor_lists, 3: neighbors3.neighbor_lists}
