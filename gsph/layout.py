"""Where the rows live: this rank's particles first, their halo after.

One code path for one rank and several: on one rank the layout is the one
with an empty halo, and every collective below is the value itself.  On
several ranks (``mpiexec -n P``) a :class:`gsph.parallel.Decomposition`
bisects the fluid into near-cubic parts and brings the halo particles within two
kernel supports (see gsph/parallel.py for why two).  This is the only module that asks how
many ranks there are.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from petsc4py import PETSc

from .monitor import timed
from .parallel import Decomposition


@dataclass
class NodeSet:
    """The particles an evaluation sees: this rank's ``n_own`` rows, then
    the halo particles.  Per-particle arrays of all of them; ``columns`` are the
    global rows of the consistent-mass Mat (None on one rank: local = global)."""
    x: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    mass: np.ndarray
    rho0: np.ndarray
    kappa: np.ndarray
    mu: np.ndarray
    n_own: int
    columns: np.ndarray | None
    n_global: int

    @property
    def n(self) -> int:
        return len(self.rho)


class Layout:
    """Rows of the particles over the ranks of ``comm`` (module doc)."""

    def __init__(self, comm, halo: float, imbalance: float):
        self.comm = comm
        self.size, self.rank = comm.getSize(), comm.getRank()
        self.dd = (Decomposition(comm, halo=halo, imbalance=imbalance)
                   if self.size > 1 else None)
        self.mpi = self.dd.mpi if self.dd is not None else None
        self.rows = None             # the owned particles' global rows
        self.plan_valid = False      # the halo of the last exchange still applies
        self.n_migrations = 0

    def set_periodic(self, periodic) -> None:
        """Ghosts across the periodic sides (gsph/parallel.py)."""
        if self.dd is not None and periodic is not None:
            self.dd.periods = np.array(periodic.L, dtype=float)

    @property
    def parallel(self) -> bool:
        return self.dd is not None

    @property
    def solver_comm(self):
        """The communicator of the TS, the mass KSP and the Mats."""
        return self.comm if self.dd is not None else PETSc.COMM_SELF

    # ----------------------------------------------------------- ownership
    def initial_rows(self, x_all: np.ndarray) -> np.ndarray:
        """This rank's rows of the initial fluid (all of them on one rank)."""
        if self.dd is None:
            return np.arange(len(x_all))
        self.dd.balance(x_all if self.rank == 0 else x_all[:0])
        return np.flatnonzero(self.dd.owner(x_all) == self.rank)

    def needs_relayout(self, x: np.ndarray, n_local: int) -> tuple[bool, bool]:
        """(some particle left its part or a part is too full, rebalance)."""
        if self.dd is None:
            return False, False
        leave = int(np.any(self.dd.owner(x) != self.rank))
        rebalance = self.dd.needs_rebalance(n_local)
        return bool(self.allreduce(leave, "max") or rebalance), rebalance

    def state_vec(self, n: int, width: int) -> PETSc.Vec:
        """The TS state of ``n`` local particles, ``width`` entries each
        (an MPI Vec on several ranks, each rank's block its own particles)."""
        if self.dd is None:
            return PETSc.Vec().createSeq(width * n, comm=PETSc.COMM_SELF)
        self.rows = self.dd.offset(n) + np.arange(n)
        return PETSc.Vec().createMPI((width * n, PETSc.DECIDE), comm=self.comm)

    # ---------------------------------------------------------- collectives
    def allreduce(self, value, op: str = "sum"):
        """A sum/max/min over the ranks (the value itself on one rank)."""
        if self.dd is None:
            return value
        from mpi4py import MPI
        o = {"sum": MPI.SUM, "max": MPI.MAX, "min": MPI.MIN}[op]
        if isinstance(value, np.ndarray):
            out = np.empty_like(value)
            self.mpi.Allreduce(np.ascontiguousarray(value), out, op=o)
            return out
        return self.mpi.allreduce(value, op=o)

    def complete_here(self, xp: np.ndarray, reach: float) -> np.ndarray | None:
        """The points ``xp`` (a mask) this rank evaluates from complete
        fluid neighbourhoods of radius ``reach``, each point on one rank
        (:meth:`gsph.parallel.Decomposition.complete_here`); None on one
        rank: all of them."""
        return None if self.dd is None else self.dd.complete_here(xp, reach)

    def first_message(self, msg: str | None) -> str | None:
        """The first rank's non-empty message (every rank gets it)."""
        if self.dd is None:
            return msg
        found = [m for m in self.mpi.allgather(msg) if m]
        return found[0] if found else None

    def by_id(self, ids: np.ndarray, a: np.ndarray) -> np.ndarray:
        """One row per local particle (global ids ``ids``) -> every rank's
        rows by global id (the array itself on one rank)."""
        if self.dd is None:
            return a
        allids = np.concatenate(self.mpi.allgather(ids))
        rows = np.concatenate(self.mpi.allgather(np.asarray(a)))
        return rows[np.argsort(allids, kind="stable")]

    def gather_to_root(self, fields: dict) -> dict | None:
        """Every rank's rows of ``fields`` on rank 0 (None elsewhere)."""
        if self.dd is None:
            return fields
        parts = self.mpi.gather(fields, root=0)
        if self.rank != 0:
            return None
        return {k: np.concatenate([p[k] for p in parts]) for k in fields}

    def id_sums(self, ids: np.ndarray, n_global: int) -> np.ndarray:
        """The sums of the fluid ids and of their squares at the start."""
        if self.dd is None:
            ids = ids.astype(np.int64)
            return np.array([ids.sum(), (ids * ids).sum()], dtype=np.int64)
        N = n_global
        return np.array([N * (N - 1) // 2, (N - 1) * N * (2 * N - 1) // 6], dtype=np.int64)

    # ----------------------------------------------------------------- halo
    def extend(self, x, v, rho, table, n_global: int) -> NodeSet:
        """This rank's particles and their halo (a new exchange)."""
        if self.dd is None:
            return NodeSet(x, v, rho, table.mass, table.rho0_p, table.kappa_p,
                           table.mu_p, len(rho), None, n_global)
        with timed("gsph.halo"):
            gx, gv, gr, gm, gf, gg = self.dd.exchange(
                x, [x, v, rho, table.mass, table.fluid_id, self.rows])
        self._halo = (gm, gf.astype(int), gg.astype(np.int64))
        self._ext_state = (np.ascontiguousarray(np.concatenate([x, gx])),
                           np.ascontiguousarray(np.concatenate([rho, gr])))
        self.plan_valid = True
        return self._with_halo(v, gv, table, n_global)

    def _with_halo(self, v, gv, table, n_global: int) -> NodeSet:
        """The node set of the last exchange, velocity parameters ``v`` and
        the halo's ``gv``."""
        xe, re = self._ext_state
        gm, gf, gg = self._halo
        r0, kap, mu = table.materials.lookup(np.concatenate([table.fluid_id, gf]))
        return NodeSet(xe, np.ascontiguousarray(np.concatenate([v, gv])), re,
                       np.concatenate([table.mass, gm]), r0, kap, mu, len(v),
                       np.concatenate([self.rows, gg]), n_global)

    def with_velocity(self, x, v, rho, table, n_global: int) -> tuple[NodeSet, bool]:
        """The node set of the last exchange with new velocity parameters
        ``v`` (the leapfrog's drift: the halo's new v along the same plan);
        a new exchange if the plan no longer applies.  Returns it and
        whether the halo is new (its shape functions then too)."""
        if self.dd is None:
            return self.extend(x, v, rho, table, n_global), False
        if not self.plan_valid:
            return self.extend(x, v, rho, table, n_global), True
        (gv,) = self.dd.refresh([v])
        return self._with_halo(v, gv, table, n_global), False

    def with_halo(self, a: np.ndarray) -> np.ndarray:
        """One row per owned particle -> the rows of the last exchange's
        node set (the owned, then the halo's along the same plan)."""
        if self.dd is None:
            return a
        (ga,) = self.dd.refresh([a])
        return np.ascontiguousarray(np.concatenate([a, ga]))

    def invalidate(self) -> None:
        """The halo of the last exchange no longer serves the drift."""
        self.plan_valid = False

    # ------------------------------------------------------------ migration
    def migrate(self, particles, x, rebalance: bool, n: int) -> None:
        """Send each fluid row of the swarm to the rank of its part
        (``x``: the fluid rows' positions; the walls stay)."""
        if rebalance:
            self.dd.balance(x)
        sw = particles.swarm
        dest = np.full(particles.n_local, self.rank, dtype=np.int32)
        dest[:n] = self.dd.owner(x)
        rk = sw.getField("DMSwarm_rank")
        rk[:] = dest
        sw.restoreField("DMSwarm_rank")
        sw.migrate(remove_sent_points=True)
        self.plan_valid = False
        self.n_migrations += 1

    def summary(self) -> dict:
        if self.dd is None:
            return {}
        return {"migrations": self.n_migrations, "rebalances": self.dd.n_rebalances}
