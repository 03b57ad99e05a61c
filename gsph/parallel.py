"""Domain decomposition for ``mpiexec -n P gsph ...``.

Decisions (documented in docs/mpi.md):

- **Subdomains**: a recursive coordinate bisection of the fluid particles
  (gsph/bisection.py): each set is cut across its longest extent at the
  particle quantile of its share of the ranks, until every part is one
  rank.  The parts hold equal counts and stay near cubes, so a rank's halo
  grows with its surface at any P (slabs along one axis get thinner than
  the halo).  The tree is recomputed from the particle counts whenever the
  most loaded rank holds more than ``imbalance`` times the mean, beyond the
  imbalance the last tree left itself (on a lattice).  A fluid
  particle belongs to the rank whose part holds it; after every step the
  particles that left their rank's part are moved with ``DMSwarm.migrate``.
- **Halo particles**: every evaluation, each rank receives copies (position,
  velocity parameters, density, mass, fluid id, PETSc global row) of the
  other ranks' fluid particles within ``halo`` = two kernel supports, along
  every axis, of the bounding box of its own particles.  One support is
  what a node's quadrature points reach, the second what those points'
  shape functions reach, so every quantity of an owned row (force, row-sum
  mass, consistent-mass row, continuity, interpolated velocity) is computed
  on one rank from complete neighbourhoods: the halo's quadrature points are
  evaluated redundantly and no partial sums travel back (one exchange per
  evaluation, not two).
- **Walls**: the wall particles are few (O(N^(1/2)) in 2D) and move only
  by prescription; every rank keeps all of them for the boundary forces,
  and rank 0 owns them in the swarm (and the output).
- **Periodic sides**: the positions are wrapped into the periodic box after
  every step, and the halo test measures the distance across the periodic
  sides of every periodic axis too (a part at one end of the box
  neighbours the one at the other end); each rank's image points
  (gsph/periodic.py) are made from its particles and halo together, as on
  one rank from all particles.
- **Boundary nodes** (``-gsph_wall_nodes noslip|freeslip``): ghost nodes
  (the default layout) are made on each rank from its particles and halo,
  as on one rank from all particles: the images within one support of an
  owned point come from particles within one support of it.  Fixed rows
  (``-gsph_wall_nodes_layout rows``) are, like the walls, all on every rank
  (O(N^(1/2)) too; rank 0 owns them in the swarm).  A row node's parameters
  come from the fluid around its mirror point, which may lie farther from a
  rank's particles than its halo reaches (a node two supports away from
  them still enters its halo's quadrature points); so each mirror point is
  evaluated on the one rank whose fluid is complete around it
  (:meth:`Decomposition.complete_here`) and the values reach every rank by
  one sum per evaluation, each node's value plus zeros (exact).

Everything here is collective on the communicator.
"""
from __future__ import annotations

import numpy as np
from mpi4py import MPI

from .bisection import bisect, near_box, owners


class Decomposition:
    """Bisection decomposition with halo exchange (see module doc)."""

    def __init__(self, comm, halo: float, imbalance: float = 1.1):
        self.mpi = comm.tompi4py() if hasattr(comm, "tompi4py") else comm
        self.size = self.mpi.Get_size()
        self.rank = self.mpi.Get_rank()
        self.halo = float(halo)
        self.imbalance = float(imbalance)
        self.tree: list = []     # the bisection (gsph/bisection.py)
        self.best = 1.0          # its largest count over the mean
        self.plan: list[np.ndarray] | None = None     # send indices per rank
        self.boxes: np.ndarray | None = None   # every rank's (lo, hi), (P, 2, dim)
        self.periods = None      # the periodic length per axis (0: none)
        self.counts_recv: np.ndarray | None = None
        self.n_rebalances = 0

    # ------------------------------------------------------------ ownership
    def balance(self, x: np.ndarray) -> None:
        """The bisection of every rank's fluid positions (``x``: this
        rank's), the same tree on every rank."""
        x = np.asarray(x)
        allx = np.concatenate(self.mpi.allgather(x))
        self.tree = bisect(allx, self.size)
        counts = np.bincount(owners(self.tree, allx), minlength=self.size)
        self.best = counts.max() / counts.mean() if len(allx) else 1.0
        self.n_rebalances += 1

    def owner(self, x: np.ndarray) -> np.ndarray:
        """The rank owning each position (by its part)."""
        return owners(self.tree, x)

    def needs_rebalance(self, n_local: int) -> bool:
        """Whether the most loaded rank holds more than ``imbalance`` times
        the mean, beyond the imbalance the last bisection itself left (a
        lattice's cuts fall between layers), which a new one would not
        remove."""
        counts = np.array(self.mpi.allgather(int(n_local)))
        mean = counts.mean() if counts.size else 0.0
        return bool(mean > 0 and counts.max() > self.imbalance * self.best * mean)

    # ------------------------------------------------------------------ halo
    def exchange(self, x: np.ndarray, columns: list[np.ndarray]) -> list[np.ndarray]:
        """The halo of this rank: the other ranks' rows of ``columns`` (arrays
        with one row per local particle) whose positions ``x`` lie within
        ``halo`` of the bounding box of this rank's particles.  Stores the
        plan for :meth:`refresh`.  Returns the received arrays (source rank
        order, then the source's local order)."""
        x = np.asarray(x)
        box = (np.stack([x.min(axis=0), x.max(axis=0)]) if len(x)
               else np.stack([np.full(x.shape[1], np.inf), np.full(x.shape[1], -np.inf)]))
        self.boxes = np.array(self.mpi.allgather(box), dtype=float)
        plan = []
        for q in range(self.size):
            if q == self.rank or not len(x):
                plan.append(np.zeros(0, dtype=np.int64))
                continue
            plan.append(np.flatnonzero(self._within(x, self.boxes[q], self.halo)))
        self.plan = plan
        send = np.array([len(p) for p in plan], dtype=np.int64)
        self.counts_recv = np.array(self.mpi.alltoall(send.tolist()), dtype=np.int64)
        return self.refresh(columns)

    def refresh(self, columns: list[np.ndarray]) -> list[np.ndarray]:
        """Send the rows of ``columns`` along the plan of the last
        :meth:`exchange` (same particles, new values)."""
        cols = [np.asarray(c, dtype=float).reshape(len(c), -1) for c in columns]
        widths = [c.shape[1] for c in cols]
        w = sum(widths)
        idx = np.concatenate(self.plan) if self.plan else np.zeros(0, dtype=np.int64)
        sendbuf = (np.ascontiguousarray(np.concatenate([c[idx] for c in cols], axis=1))
                   if w else np.zeros((len(idx), 0)))
        scount = np.array([len(p) for p in self.plan], dtype=np.int64) * w
        rcount = self.counts_recv * w
        sdisp = np.concatenate([[0], np.cumsum(scount)[:-1]])
        rdisp = np.concatenate([[0], np.cumsum(rcount)[:-1]])
        recv = np.empty(int(rcount.sum()), dtype=float)
        self.mpi.Alltoallv([sendbuf.ravel(), (scount, sdisp), MPI.DOUBLE],
                           [recv, (rcount, rdisp), MPI.DOUBLE])
        recv = recv.reshape(-1, w) if w else recv.reshape(0, 0)
        out, c0 = [], 0
        for c, wd in zip(columns, widths):
            a = recv[:, c0:c0 + wd]
            c0 += wd
            shape = (len(a),) + tuple(np.shape(c)[1:])
            out.append(np.ascontiguousarray(a).reshape(shape))
        return out

    def complete_here(self, xp: np.ndarray, reach: float) -> np.ndarray:
        """Which of the points ``xp`` this rank evaluates: each point goes
        to the lowest rank whose particles' bounding box, widened by ``halo
        - reach``, holds it.  That rank has every fluid particle within
        ``reach`` of the point (its own and its halo reach ``halo`` past
        its box), so its sums there are the serial ones.  A point no rank
        takes has no fluid within ``reach`` at all: rank 0 takes it (an
        empty sum anywhere).  Uses the boxes of the last :meth:`exchange`."""
        w = self.halo - reach
        owner = np.full(len(xp), -1)
        for q in range(self.size - 1, -1, -1):       # the lowest rank wins
            owner[self._within(xp, self.boxes[q], w)] = q
        owner[owner < 0] = 0
        return owner == self.rank

    def _within(self, x: np.ndarray, box, w: float) -> np.ndarray:
        """Which of the positions ``x`` lie within ``w`` of ``box`` = (lo,
        hi) along every axis, across the periodic sides too."""
        return near_box(x, box[0], box[1], w, self.periods)

    # ---------------------------------------------------------------- blocks
    def offset(self, n_local: int) -> int:
        """This rank's first PETSc global row (rows follow the ranks)."""
        return int(self.mpi.exscan(int(n_local)) or 0)


def by_id_blocks(mpi, ids: np.ndarray, arrays: dict[str, np.ndarray], n_total: int):
    """Redistribute rows so that rank r holds the ids of its contiguous block
    ``[r N/P, (r+1) N/P)`` sorted; returns (the block's first id, the ids,
    {name: rows in id order})."""
    size, rank = mpi.Get_size(), mpi.Get_rank()
    bounds = np.array([(r * n_total) // size for r in range(size + 1)])
    ids = np.asarray(ids, dtype=np.int64)
    dest = np.searchsorted(bounds[1:], ids, side="right")
    order = np.argsort(dest, kind="stable")
    scount = np.bincount(dest, minlength=size)
    rcount = np.array(mpi.alltoall(scount.tolist()), dtype=np.int64)
    out = {}
    got_ids = _alltoallv(mpi, ids[order].astype(float)[:, None], scount, rcount)[:, 0]
    got_ids = got_ids.astype(np.int64)
    srt = np.argsort(got_ids, kind="stable")
    for name, a in arrays.items():
        a = np.asarray(a)
        flat = a.reshape(len(a), -1)[order].astype(float)
        r = _alltoallv(mpi, flat, scount, rcount)[srt]
        out[name] = r.reshape((len(r),) + a.shape[1:]).astype(a.dtype)
    return int(bounds[rank]), got_ids[srt], out


def _alltoallv(mpi, rows: np.ndarray, scount, rcount) -> np.ndarray:
    w = rows.shape[1]
    sc = np.asarray(scount, dtype=np.int64) * w
    rc = np.asarray(rcount, dtype=np.int64) * w
    sd = np.concatenate([[0], np.cumsum(sc)[:-1]])
    rd = np.concatenate([[0], np.cumsum(rc)[:-1]])
    recv = np.empty(int(rc.sum()), dtype=float)
    mpi.Alltoallv([np.ascontiguousarray(rows).ravel(), (sc, sd), MPI.DOUBLE],
                  [recv, (rc, rd), MPI.DOUBLE])
    return recv.reshape(-1, w)
