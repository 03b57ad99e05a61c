"""The Lennard-Jones wall forces (111)-(113), one compiled kernel for 2D and 3D.

Each fluid particle ``j`` feels from every wall particle ``k`` within the
cut-off ``r0``

- ``F_jk = M_j f1 f2`` (111),
- ``f1 = [(v_j - v_k^B) . n_k < 0]`` (112): only while it approaches the wall
  (``switch``; off, the force also acts on receding particles),
- ``f2 = (A/r) [(r0/r)^4 - (r0/r)^2] n_k`` (113), ``A`` per unit mass
  (m^2/s^2, Monaghan's constant D), so ``F_jk`` is a force;

and, with ``friction``, the tangential part of the penalty (90)-(98) on
``v_j - v^B`` against its nearest wall particle in range.  The wall
particle takes the reaction ``-F_jk`` (and the friction's), which is the
force the fluid puts on the wall (:mod:`gsph.wall_loads`).
"""
from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, fastmath=True)
def wall_forces(indptr, indices, xf, vf, mass, xw, nw, vw, r0, A, switch, friction,
                reactions):
    """The forces (111)-(113) on the fluid particles ``xf`` (CSR rows) from
    the wall particles ``xw`` (columns) within ``r0``, in any dimension
    (the columns of ``xf``).  ``reactions`` is a run-time flag, not a
    default argument: the compiled loops then round as the written-out 2D
    sums of the kernel before it did (bit for bit).  Returns ``F`` (n, dim), the number of pairs
    that pushed and, with ``reactions``, the force on each wall particle
    (else an empty array)."""
    n = indptr.shape[0] - 1
    d = xf.shape[1]
    F = np.zeros((n, d))
    R = np.zeros((xw.shape[0] if reactions else 0, d))
    dx = np.empty(d)
    count = 0
    for j in range(n):
        best = r0          # nearest wall particle in range (for the friction)
        kb = -1
        for p in range(indptr[j], indptr[j + 1]):
            k = indices[p]
            r2 = 0.0
            for c in range(d):
                dx[c] = xf[j, c] - xw[k, c]
                r2 += dx[c] * dx[c]
            r = math.sqrt(r2)
            if r < best:
                best = r
                kb = k
            if r >= r0 or r <= 0.0:
                continue
            if switch:                                                   # (112)
                dvn = 0.0
                for c in range(d - 1, -1, -1):
                    dvn += (vf[j, c] - vw[k, c]) * nw[k, c]
                if dvn >= 0.0:
                    continue
            q2 = (r0 / r) * (r0 / r)
            mag = mass[j] * A / r * (q2 * q2 - q2)                       # (113)
            for c in range(d):
                F[j, c] += mag * nw[k, c]
                if reactions:
                    R[k, c] -= mag * nw[k, c]
            count += 1
        if friction > 0.0 and kb >= 0:
            dn = 0.0
            for c in range(d):
                dn += (vf[j, c] - vw[kb, c]) * nw[kb, c]
            for c in range(d):
                ft = mass[j] * friction * ((vf[j, c] - vw[kb, c]) - dn * nw[kb, c])
                F[j, c] -= ft
                if reactions:
                    R[kb, c] += ft
    return F, count, R
