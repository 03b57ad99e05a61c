"""Interpolation along shape functions: ``u(x_q) = sum_j N_j(x_q) u_j``
(72)/(75) for a field of any number of components, in any dimension."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, fastmath=True)
def interpolate(indptr, indices, N, u):
    """u(x_q) = sum_j N_j(x_q) u_j for a field u of shape (n, m)."""
    nq = indptr.shape[0] - 1
    m = u.shape[1]
    out = np.zeros((nq, m))
    for q in range(nq):
        for p in range(indptr[q], indptr[q + 1]):
            j = indices[p]
            for c in range(m):
                out[q, c] += N[p] * u[j, c]
    return out
