"""The Lennard-Jones wall forces (111)-(113) and their spreading (94), compiled once for 2D and 3D.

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
:func:`distribute` spreads each particle's force onto the nodes through
its shape functions, ``f_i += F_j N_i(x_j)`` (94)/(98).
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
    default argument, and the switch's sum runs from the last component
    down: compiled so, the loops round as written-out 2D sums do, which keeps
    the 2D runs bit for bit what a 2D-only kernel gives.  Returns ``F`` (n, dim), the number of pairs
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


@numba.njit(cache=True, fastmath=True)
def distribute(indptr, indices, N, F, f, n_fluid):
    """Add F_j N_i(x_j) to f_i for every neighbour i of each point j (94),
    in any dimension (the columns of ``F``).

    Where boundary nodes (columns ``>= n_fluid``) share the row, the share
    they would take is given back to the fluid columns, ``N_i / sum_fluid N``:
    their rows are not unknowns, and the wall force must reach the fluid
    whole (rows without boundary nodes are partitions of unity already)."""
    n = indptr.shape[0] - 1
    d = F.shape[1]
    for j in range(n):
        zero = True
        for c in range(d):
            if F[j, c] != 0.0:
                zero = False
        if zero:
            continue
        a = indptr[j]
        b = indptr[j + 1]
        scale = 1.0
        s = 0.0
        mixed = False
        for p in range(a, b):
            if indices[p] >= n_fluid:
                mixed = True
            else:
                s += N[p]
        if mixed and s != 0.0:
            scale = 1.0 / s
        for p in range(a, b):
            i = indices[p]
            if mixed and i >= n_fluid:
                continue
            for c in range(d):
                f[i, c] += N[p] * scale * F[j, c]


@numba.njit(cache=True, fastmath=True)
def plane_forces(xf, vf, mass, p0, nrm, lo, hi, axes, r0, G0, switch):
    """The forces (111)-(113) of walls that are planes, each the continuum
    of wall particles at areal density ``1/ds^2``: a particle at distance
    ``z < r0`` from plane ``k`` (``p0[k]``, normal into the fluid
    ``nrm[k]``), its foot inside the plane's rectangle (``lo[k] <= x[a] <=
    hi[k]`` for the two in-plane axes ``axes[k]``), feels along the normal
    ``M_j G0 (u - 1)^2 (u + 2) / 3``, ``u = r0/z``, ``G0 = 2 pi A r0 / ds^2``:
    the sum of (113) over the plane's particles, ``(1/ds^2) int g(r) dA``,
    with the switch (112) for a plane at rest.  Returns ``F`` (n, dim), the
    number of contacts, and the normal force of each (particle, plane)
    (n, planes; 0 without contact)."""
    n = xf.shape[0]
    d = xf.shape[1]
    m = p0.shape[0]
    F = np.zeros((n, d))
    mag = np.zeros((n, m))
    count = 0
    for j in range(n):
        for k in range(m):
            z = 0.0
            vn = 0.0
            for c in range(d):
                z += (xf[j, c] - p0[k, c]) * nrm[k, c]
                vn += vf[j, c] * nrm[k, c]
            if z >= r0 or z <= 0.0:
                continue
            inside = True
            for t in range(d - 1):
                a = axes[k, t]
                if xf[j, a] < lo[k, t] or xf[j, a] > hi[k, t]:
                    inside = False
            if not inside or (switch and vn >= 0.0):                      # (112)
                continue
            u = r0 / z
            g = mass[j] * G0 * (u - 1.0) * (u - 1.0) * (u + 2.0) / 3.0
            mag[j, k] = g
            for c in range(d):
                F[j, c] += g * nrm[k, c]
            count += 1
    return F, count, mag
