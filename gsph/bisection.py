"""Recursive coordinate bisection of a particle set into P parts.

The decomposition of ``mpiexec -n P`` runs (gsph/parallel.py) and the
offline partition benchmark (benchmarks/bench_partition.py) both use these
functions, so the benchmark measures the partitions the runs make.

A set meant for P parts is cut by a plane normal to the axis of its
longest extent, at the particle quantile ``floor(P/2)/P`` (on a lattice, at
the plane between layers nearest to it); each side is cut again for its
share of the parts, until every part is one rank.  The parts hold equal
counts (to a lattice layer) and their boxes stay near cubes, so the halo a
part needs grows with its surface, not with the domain's: slabs along one
axis get thinner than the halo once P is large, cubes never do.

The tree is a list of nodes ``(axis, cut, below, above)``: the particles
with ``x[axis] < cut`` go to ``below``, the others to ``above``; a child
``c < 0`` is the leaf of rank ``-c - 1``.  An empty tree is one part.
"""
from __future__ import annotations

import numpy as np


def bisect(x: np.ndarray, parts: int) -> list[tuple[int, float, int, int]]:
    """The bisection tree of the positions ``x`` (n, dim) into ``parts``
    parts.  Deterministic: the same ``x`` gives the same tree on every
    rank."""
    x = np.asarray(x, dtype=float)
    tree: list = []

    def split(idx: np.ndarray, first: int, p: int) -> int:
        if p == 1:
            return -(first + 1)
        below_parts = p // 2
        pts = x[idx]
        n = len(idx)
        if n:
            axis = int(np.argmax(pts.max(axis=0) - pts.min(axis=0)))
            s = np.sort(pts[:, axis], kind="stable")
            k = (n * below_parts) // p
            if 0 < k < n and s[k - 1] == s[k]:   # a lattice plane: the nearer side
                start = int(np.searchsorted(s, s[k], side="left"))
                past = int(np.searchsorted(s, s[k], side="right"))
                k = start if k - start <= past - k else past
            if k <= 0:
                cut = s[0]
            elif k >= n:
                cut = np.nextafter(s[-1], np.inf)
            else:      # midway between the two particles at the quantile
                cut = 0.5 * (s[k - 1] + s[k])
            up = pts[:, axis] >= cut
        else:
            axis, cut, up = 0, 0.0, np.zeros(0, dtype=bool)
        node = len(tree)
        tree.append(None)
        below = split(idx[~up], first, below_parts)
        above = split(idx[up], first + below_parts, p - below_parts)
        tree[node] = (axis, float(cut), below, above)
        return node

    split(np.arange(len(x)), 0, int(parts))
    return tree


def owners(tree, x: np.ndarray) -> np.ndarray:
    """The part of each position ``x`` (n, dim) in ``tree``."""
    x = np.asarray(x)
    out = np.zeros(len(x), dtype=np.int64)
    if not tree:
        return out
    stack = [(0, np.arange(len(x)))]
    while stack:
        node, idx = stack.pop()
        axis, cut, below, above = tree[node]
        up = x[idx, axis] >= cut
        for child, sub in ((below, idx[~up]), (above, idx[up])):
            if child < 0:
                out[sub] = -child - 1
            else:
                stack.append((child, sub))
    return out


def near_box(x: np.ndarray, lo, hi, w: float, periods=None) -> np.ndarray:
    """Which positions ``x`` (n, dim) lie within ``w``, along every axis, of
    the box ``[lo, hi]``, across periodic sides too (``periods[d] > 0``: the
    periodic length along d).  An empty box (some ``lo > hi``) is near
    nothing."""
    x = np.asarray(x)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if np.any(lo > hi):
        return np.zeros(len(x), dtype=bool)
    near = np.ones(len(x), dtype=bool)
    for d in range(x.shape[1]):
        xs = x[:, d]
        ok = (xs >= lo[d] - w) & (xs <= hi[d] + w)
        L = 0.0 if periods is None else float(periods[d])
        if L > 0:
            for s in (-L, L):
                ok |= (xs + s >= lo[d] - w) & (xs + s <= hi[d] + w)
        near &= ok
    return near


def boxes(x: np.ndarray, part: np.ndarray, parts: int) -> tuple[np.ndarray, np.ndarray]:
    """Each part's bounding box (lo, hi), each (parts, dim); +inf/-inf for
    a part with no particles."""
    x = np.asarray(x)
    dim = x.shape[1]
    lo = np.full((parts, dim), np.inf)
    hi = np.full((parts, dim), -np.inf)
    for d in range(dim):
        np.minimum.at(lo[:, d], part, x[:, d])
        np.maximum.at(hi[:, d], part, x[:, d])
    return lo, hi
