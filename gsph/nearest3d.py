"""The nearest node within a reach, in 3D: the shift's wall rule.

:class:`NearestNode3` gives each point its nearest node (wall particle)
closer than a reach, or -1, without a pair list: the nodes binned once,
the search visiting cells nearest first, and each point's candidates kept
while it moves less than a skin (the class docstring gives why).  A module of its own beside :mod:`gsph.generated.neighbors3`, whose
job is the neighbour lists; the binning and the bounding box are shared
with it.
"""
from __future__ import annotations

import numba
import numpy as np

from .binning import bounding_box
from .generated.neighbors3 import bin_cells as bin3


@numba.njit(cache=True)
def _near_flags3(start, ncx, ncy, ncz, k):
    """Per cell of the grid grown by ``k`` cells on each side: whether any
    node lies in the block of (2k + 1)^3 cells around it."""
    m = 2 * k + 1
    F = np.zeros((ncx + 2 * k, ncy + 2 * k, ncz + 2 * k), dtype=np.bool_)
    for ix in range(ncx):
        for iy in range(ncy):
            base = (ix * ncy + iy) * ncz
            for iz in range(ncz):
                if start[base + iz + 1] > start[base + iz]:
                    F[ix:ix + m, iy:iy + m, iz:iz + m] = True
    return F


def _block_offsets(cell: float, k: int):
    """The cell offsets of a block of (2k + 1)^3 cells, nearest first, and
    each one's lower bound on the squared distance from a point of the
    centre cell to a point of that cell."""
    r = range(-k, k + 1)
    o = np.array([(a, b, c) for a in r for b in r for c in r], dtype=np.int64)
    lb = ((np.maximum(np.abs(o) - 1, 0) * cell) ** 2).sum(axis=1)
    # of equal bounds the nearer offsets first: the best distance drops sooner
    order = np.lexsort(((o ** 2).sum(axis=1), lb))
    return np.ascontiguousarray(o[order]), np.ascontiguousarray(lb[order])


@numba.njit(cache=True)
def _nearest3(xq, xs_s, lo, cell, ncx, ncy, ncz, start, order, reach, flags, offs, lb, k):
    """For each point, the node nearest to it closer than ``reach`` (of a
    tie, the lowest index), or -1; ``xs_s`` the nodes in cell order, cells
    of at least ``reach / k``.  A point with no node in its block of
    (2k + 1)^3 cells has none within reach (``flags``); otherwise the
    block's cells are visited nearest first, a cell farther than the best
    distance so far skipped, and the visit stops at the first offset whose
    lower bound ``lb`` exceeds it."""
    nq = xq.shape[0]
    out = np.full(nq, -1, dtype=np.int64)
    r2max = reach * reach
    slack = 1e-9 * cell     # a node binned by rounding just outside its cell
    for q in range(nq):
        y0 = xq[q, 0]
        y1 = xq[q, 1]
        y2 = xq[q, 2]
        cx = int(np.floor((y0 - lo[0]) / cell))
        cy = int(np.floor((y1 - lo[1]) / cell))
        cz = int(np.floor((y2 - lo[2]) / cell))
        if (cx < -k or cy < -k or cz < -k or cx >= ncx + k or cy >= ncy + k
                or cz >= ncz + k or not flags[cx + k, cy + k, cz + k]):
            continue
        best = r2max
        kb = -1
        for t in range(offs.shape[0]):
            if lb[t] > best:
                break
            ix = cx + offs[t, 0]
            iy = cy + offs[t, 1]
            iz = cz + offs[t, 2]
            if ix < 0 or iy < 0 or iz < 0 or ix >= ncx or iy >= ncy or iz >= ncz:
                continue
            g = 0.0         # squared distance from the point to the cell's box
            b0 = lo[0] + ix * cell - slack
            b1 = lo[1] + iy * cell - slack
            b2 = lo[2] + iz * cell - slack
            e = cell + 2.0 * slack
            if y0 < b0:
                g += (b0 - y0) * (b0 - y0)
            elif y0 > b0 + e:
                g += (y0 - b0 - e) * (y0 - b0 - e)
            if y1 < b1:
                g += (b1 - y1) * (b1 - y1)
            elif y1 > b1 + e:
                g += (y1 - b1 - e) * (y1 - b1 - e)
            if y2 < b2:
                g += (b2 - y2) * (b2 - y2)
            elif y2 > b2 + e:
                g += (y2 - b2 - e) * (y2 - b2 - e)
            if g > best:
                continue
            c = (ix * ncy + iy) * ncz + iz
            for p in range(start[c], start[c + 1]):
                j = order[p]
                d0 = y0 - xs_s[p, 0]
                d1 = y1 - xs_s[p, 1]
                d2 = y2 - xs_s[p, 2]
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                if r2 < best or (r2 == best and kb >= 0 and j < kb):
                    best = r2
                    kb = j
        out[q] = kb
    return out


@numba.njit(cache=True)
def _candidates3(xq, xs, xs_s, lo, cell, ncx, ncy, ncz, start, order, nearest, reach,
                 skin, k):
    """For each point, the nodes within ``min(d, reach) + 2 skin`` of it,
    ``d`` the distance to its nearest node (``nearest``, -1: none within
    reach), as CSR with each row by node id: the nodes that can be the
    point's nearest after it moved less than ``skin`` (``xs_s``: the nodes
    in cell order, read in that order)."""
    nq = xq.shape[0]
    indptr = np.zeros(nq + 1, dtype=np.int64)
    cap = max(1024, 8 * nq)
    indices = np.empty(cap, dtype=np.int32)
    n = 0
    for q in range(nq):
        y0 = xq[q, 0]
        y1 = xq[q, 1]
        y2 = xq[q, 2]
        j = nearest[q]
        d = reach
        if j >= 0:
            d0 = y0 - xs[j, 0]
            d1 = y1 - xs[j, 1]
            d2 = y2 - xs[j, 2]
            d = min(d, np.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
        b2 = (d + 2.0 * skin) ** 2
        cx = int(np.floor((y0 - lo[0]) / cell))
        cy = int(np.floor((y1 - lo[1]) / cell))
        cz = int(np.floor((y2 - lo[2]) / cell))
        row = n
        for ix in range(max(cx - k, 0), min(cx + k + 1, ncx)):
            for iy in range(max(cy - k, 0), min(cy + k + 1, ncy)):
                base = (ix * ncy + iy) * ncz
                z0 = max(cz - k, 0)
                z1 = min(cz + k + 1, ncz)
                if z0 >= z1:
                    continue
                p0 = start[base + z0]
                p1 = start[base + z1]
                if n + (p1 - p0) > cap:
                    cap = 2 * (n + (p1 - p0))
                    grown = np.empty(cap, dtype=np.int32)
                    grown[:n] = indices[:n]
                    indices = grown
                for p in range(p0, p1):     # written always, kept if within
                    d0 = y0 - xs_s[p, 0]
                    d1 = y1 - xs_s[p, 1]
                    d2 = y2 - xs_s[p, 2]
                    indices[n] = order[p]
                    n += d0 * d0 + d1 * d1 + d2 * d2 < b2
        indices[row:n].sort()
        indptr[q + 1] = n
    return indptr, indices[:n].copy()


@numba.njit(cache=True)
def _nearest_among3(xq, xs, indptr, indices, reach):
    """Each point's nearest node closer than ``reach`` among its candidates
    (rows by node id: of a tie, the lowest index), or -1."""
    nq = xq.shape[0]
    out = np.full(nq, -1, dtype=np.int64)
    r2max = reach * reach
    for q in range(nq):
        best = r2max
        kb = -1
        for p in range(indptr[q], indptr[q + 1]):
            j = indices[p]
            d0 = xq[q, 0] - xs[j, 0]
            d1 = xq[q, 1] - xs[j, 1]
            d2 = xq[q, 2] - xs[j, 2]
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            if r2 < best:
                best = r2
                kb = j
        out[q] = kb
    return out


class NearestNode3:
    """The nodes ``xs`` binned once in cells of ``(reach + 2 skin) / 2``;
    :meth:`query` gives each point's nearest node closer than ``reach``
    (-1: none) without storing its pairs within reach (a wall of particles
    at dx/3 on a plane has some 400 within a 2.6 dx support: 1.4 KiB a
    fluid particle as a list).

    Why cells of about half the reach, visited nearest first: with cells of
    ``reach`` a point beside a wall tested the ~550 wall particles of its 27
    cells; with half cells the nearest found in the first cells bounds the
    distance, and the cells beyond it are skipped; smaller cells still
    have more cells to test than they save (docs/benchmarks.md).

    Why candidates with a skin: the points move little from one query to
    the next.  A search keeps, per point, the nodes within ``min(d, reach)
    + 2 skin`` (``d`` its nearest distance), about 20; while the point has
    moved less than ``skin`` since, its nearest now is among them (it is within
    ``d + delta`` of the point now, so within ``d + 2 delta`` of where the
    point was), and a query tests only those.  The same nearest, exactly,
    as a search afresh.  Each point's candidates are its own: a point that
    has moved ``skin`` since its were found is searched afresh alone (the
    front's fast particles every few steps, the rest rarely); all are when
    the points are others (their number changed)."""

    def __init__(self, xs: np.ndarray, reach: float, skin: float | None = None):
        self.xs = np.ascontiguousarray(xs, dtype=np.float64)
        self.reach = float(reach)
        self.skin = 0.1 * self.reach if skin is None else float(skin)
        self.k = 2     # cells of (reach + 2 skin) / k, blocks of (2k + 1)^3 cells
        self.cell = (self.reach + 2.0 * self.skin) / self.k
        if len(self.xs):
            smin, smax = bounding_box(self.xs)
        else:
            smin = smax = np.zeros(3)
        self.lo = smin - 1e-9 * reach
        self.nc = [max(1, int((smax[c] - self.lo[c]) / self.cell) + 1) for c in range(3)]
        self.start, self.order = bin3(self.xs, self.lo[0], self.lo[1], self.lo[2],
                                       self.cell, *self.nc)
        # in cell order: a cell's nodes are read from one contiguous range
        self.xs_s = np.ascontiguousarray(self.xs[self.order])
        self.flags = _near_flags3(self.start, *self.nc, self.k)
        self.offs, self.lb = _block_offsets(self.cell, self.k)
        self.kept = None    # (each point where its candidates were found, the rows)
        self.searched = 0   # points searched afresh, over all queries

    def search(self, xq: np.ndarray) -> np.ndarray:
        """The nearest by a search afresh (no candidates kept)."""
        xq = np.ascontiguousarray(xq, dtype=np.float64)
        if not len(self.xs) or not len(xq):
            return np.full(len(xq), -1, dtype=np.int64)
        return _nearest3(xq, self.xs_s, self.lo, self.cell, *self.nc, self.start,
                         self.order, self.reach, self.flags, self.offs, self.lb, self.k)

    def query(self, xq: np.ndarray) -> np.ndarray:
        xq = np.ascontiguousarray(xq, dtype=np.float64)
        if not len(self.xs) or not len(xq):
            return np.full(len(xq), -1, dtype=np.int64)
        kept = self.kept
        if kept is None or kept[0].shape != xq.shape:
            ip, ind = self._candidates(xq)
            self.kept = (np.array(xq), ip, ind)
        else:
            stale = _stale3(xq, kept[0], self.skin)
            if stale.size:      # those points' candidates anew
                sub = np.ascontiguousarray(xq[stale])
                sp, si = self._candidates(sub)
                kept[0][stale] = sub
                self.kept = (kept[0], *_replace_rows(kept[1], kept[2], stale, sp, si))
        return _nearest_among3(xq, self.xs, self.kept[1], self.kept[2], self.reach)

    def _candidates(self, xq):
        self.searched += len(xq)
        return _candidates3(xq, self.xs, self.xs_s, self.lo, self.cell, *self.nc,
                            self.start, self.order, self.search(xq), self.reach,
                            self.skin, self.k)


@numba.njit(cache=True)
def _stale3(xq, x0, skin):
    """The points that moved ``skin`` or more since ``x0``."""
    n = 0
    out = np.empty(xq.shape[0], dtype=np.int64)
    s2 = skin * skin
    for q in range(xq.shape[0]):
        d0 = xq[q, 0] - x0[q, 0]
        d1 = xq[q, 1] - x0[q, 1]
        d2 = xq[q, 2] - x0[q, 2]
        out[n] = q
        n += not d0 * d0 + d1 * d1 + d2 * d2 < s2      # NaN too
    return out[:n]


@numba.njit(cache=True)
def _replace_rows(ip, ind, rows, sp, si):
    """The CSR ``(ip, ind)`` with the rows ``rows`` (increasing) replaced by
    the rows of ``(sp, si)``."""
    nq = ip.shape[0] - 1
    nnz = ip[nq]
    for r in range(rows.size):
        nnz += (sp[r + 1] - sp[r]) - (ip[rows[r] + 1] - ip[rows[r]])
    out_p = np.empty(nq + 1, dtype=ip.dtype)
    out_i = np.empty(nnz, dtype=ind.dtype)
    out_p[0] = 0
    n = 0
    r = 0
    for q in range(nq):
        if r < rows.size and rows[r] == q:
            a, b = sp[r], sp[r + 1]
            for p in range(a, b):
                out_i[n] = si[p]
                n += 1
            r += 1
        else:
            for p in range(ip[q], ip[q + 1]):
                out_i[n] = ind[p]
                n += 1
        out_p[q + 1] = n
    return out_p, out_i
