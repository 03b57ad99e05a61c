"""Particles in a PETSc DMSwarm.

Fields (per particle, block size in brackets):

==================  ===  ======================================================
``position``        dim  x_j
``nodal_velocity``  dim  the velocity parameters v_j (the unknowns)
``velocity``        dim  the interpolated velocity v^_j = sum_i N_i(x_j) v_i (75)
``density``         1    rho_j
``mass``            1    physical mass M_j (constant)
``volume``          1    V_j = M_j / rho_j
``pressure``        1    p_j from the Tait EOS (64)
``normal``          dim  unit wall normal (wall particles; zero for fluid)
``fluid``           1    fluid id (material table index)
``kind``            1    0 fluid, 1 wall, 2 fixed (mirror) boundary node
``mls_fallback``    1    1 where the particle's linear MLS functions fell
                         back to Shepard (the switch of gsph.shape)
``id``              1    stable global id
``history``   5 dim + 1  integrator history carried by migration (on
                         several ranks only): predictor-corrector rates
                         (x, v, rho), last acceleration, motion velocity,
                         mass-KSP guess
==================  ===  ======================================================

The swarm is the owner of the particle state between time steps; during a
step the integrator works on a packed PETSc Vec of the fluid unknowns and
writes back in its post-step.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np
from petsc4py import PETSc

from .compat import restore_field, swarm_field

FLUID, WALL, FIXED = 0, 1, 2

#: name -> (block size, 'dim' or 'history' (5 dim + 1), PETSc dtype)
FIELDS = {
    "position": ("dim", PETSc.RealType),
    "nodal_velocity": ("dim", PETSc.RealType),
    "velocity": ("dim", PETSc.RealType),
    "density": (1, PETSc.RealType),
    "mass": (1, PETSc.RealType),
    "volume": (1, PETSc.RealType),
    "pressure": (1, PETSc.RealType),
    "normal": ("dim", PETSc.RealType),
    "fluid": (1, PETSc.IntType),
    "kind": (1, PETSc.IntType),
    "mls_fallback": (1, PETSc.IntType),
    "id": (1, PETSc.IntType),
    "history": ("history", PETSc.RealType),
}


class Particles:
    """A DMSwarm holding fluid and wall particles.  Collective on ``comm``."""

    def __init__(self, dim: int, comm=PETSc.COMM_WORLD):
        self.dim = dim
        self.comm = comm
        self.swarm = PETSc.DMSwarm().create(comm=comm)
        self.swarm.setDimension(dim)
        self.swarm.setType(PETSc.DMSwarm.Type.BASIC)
        #: the registered fields: ``history`` only where particles migrate
        self.field_names = [name for name in FIELDS
                            if name != "history" or comm.getSize() > 1]
        for name in self.field_names:
            self.swarm.registerField(name, self.block_size(name), dtype=FIELDS[name][1])
        self.swarm.finalizeFieldRegister()
        self.swarm.setLocalSizes(0, 0)

    def block_size(self, name: str) -> int:
        bs = FIELDS[name][0]
        return {"dim": self.dim, "history": 5 * self.dim + 1}.get(bs, bs)

    def names(self) -> list[str]:
        return list(self.field_names)

    @property
    def n_local(self) -> int:
        return self.swarm.getLocalSize()

    @contextmanager
    def fields(self, *names: str):
        """Context manager giving (n, bs) views of fields; restores them."""
        got = []
        try:
            views = []
            for name in names:
                views.append(swarm_field(self.swarm, name, self.block_size(name)))
                got.append(name)
            yield views if len(views) > 1 else views[0]
        finally:
            for name in reversed(got):
                restore_field(self.swarm, name)

    def get(self, name: str) -> np.ndarray:
        """A copy of one field, shape (n,) for scalars or (n, bs)."""
        with self.fields(name) as v:
            out = np.array(v)
        return out[:, 0] if out.shape[1] == 1 else out

    def set(self, name: str, values, where=None) -> None:
        with self.fields(name) as v:
            vals = np.asarray(values)
            if vals.ndim == 1 and v.shape[1] == 1:
                vals = vals[:, None]
            if where is None:
                v[...] = vals
            else:
                v[where] = vals

    def fill(self, data: dict[str, np.ndarray]) -> None:
        """Resize the swarm to len(data['position']) and set the given
        fields (others are zero); ids are 0..n-1 unless given."""
        n = len(data["position"])
        self.swarm.setLocalSizes(n, 0)
        for name in self.field_names:
            if name in data:
                self.set(name, data[name])
            elif name == "id":
                self.set("id", np.arange(n))
            else:
                self.set(name, 0)

    def destroy(self) -> None:
        self.swarm.destroy()


def run_swarm(comm, case, dim: int, fpos, fden, fmass, table, n_wall_swarm: int,
              boundary, n_fixed_swarm: int | None = None) -> Particles:
    """The swarm of a run: this rank's fluid rows first, then its walls
    and boundary nodes (rank 0 holds them all: ``n_wall_swarm``,
    ``n_fixed_swarm``, default all); global ids: fluid 0..nf-1 (the case's
    order), walls, boundary nodes."""
    nd = boundary.n if n_fixed_swarm is None else n_fixed_swarm
    nf, nws = len(fpos), n_wall_swarm
    nf0, nw = len(case.fluid_position), len(case.wall_position)
    ws = slice(0, nws)
    rho0 = case.rho0
    p = Particles(dim, comm=comm)
    xd = np.ascontiguousarray(case.fixed_position, dtype=float).reshape(-1, dim)[:nd]
    zf = np.zeros((nf + nws, dim))
    p.fill({"position": np.concatenate([fpos, np.asarray(case.wall_position, float)
                                        .reshape(-1, dim)[ws], xd]),
            "kind": np.concatenate([np.full(nf, FLUID), np.full(nws, WALL), np.full(nd, FIXED)]),
            "density": np.concatenate([fden, np.full(nws, rho0), boundary.rho[:nd]]),
            "mass": np.concatenate([fmass, np.zeros(nws), rho0 * boundary.vol[:nd]]),
            "volume": np.concatenate([fmass / fden, np.zeros(nws), boundary.vol[:nd]]),
            "normal": np.concatenate([np.zeros((nf, dim)), np.asarray(
                case.wall_normal, float).reshape(-1, dim)[ws], np.zeros((nd, dim))]),
            "fluid": np.concatenate([table.fluid_id, np.full(nws + nd, -1)]),
            "mls_fallback": np.zeros(nf + nws + nd, dtype=int),
            "velocity": np.concatenate([zf, boundary.v[:nd]]),
            "nodal_velocity": np.concatenate([zf, boundary.v[:nd]]),
            "id": np.concatenate([table.ids, nf0 + np.arange(nws), nf0 + nw + np.arange(nd)])})
    return p
