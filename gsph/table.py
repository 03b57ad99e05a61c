"""The fluid particles' own arrays, one row per particle of this rank.

The state Vec holds x, v, rho; everything else that belongs to a fluid
particle lives here: its global id, physical mass, fluid id (and through
:class:`Materials` its rho0, Tait constant and viscosity), the mass KSP's
guess, and the integrator history (the predictor-corrector's rates, the last
evaluation's acceleration and motion velocity).  Inflow/outflow resizing,
migration and restart all move rows with the same three operations:
:meth:`FluidTable.take`, :meth:`FluidTable.append` and the packed history
(:func:`pack_history` / :func:`unpack_history`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import fluid, state


class Materials:
    """The fluids of a case (one or several): per fluid rho0, mu and the
    Tait constant kappa (64), looked up per particle by fluid id."""

    def __init__(self, materials: list[dict], c0: float, gamma: float):
        self.names = [m["name"] for m in materials]
        self.rho0 = np.array([m["rho0"] for m in materials], dtype=float)
        self.mu = np.array([m["mu"] for m in materials], dtype=float)
        self.kappa = fluid.tait_kappa(self.rho0, c0, gamma)

    def __len__(self) -> int:
        return len(self.rho0)

    def lookup(self, fid: np.ndarray):
        """(rho0, kappa, mu) of each particle of fluid ids ``fid``."""
        return self.rho0[fid], self.kappa[fid], self.mu[fid]


class FluidTable:
    """Per-particle arrays of this rank's fluid rows (see module doc)."""

    def __init__(self, materials: Materials, ids, mass, fid, dim: int = 2):
        self.materials = materials
        self.dim = dim
        self.ids = np.asarray(ids)
        self.mass = np.asarray(mass, dtype=float)
        self.set_fluid(fid)
        self.ksp_guess = np.zeros((len(self.mass), dim))      # the mass KSP's guess

    def __len__(self) -> int:
        return len(self.mass)

    def set_fluid(self, fid) -> None:
        """Fluid ids and the materials that follow from them."""
        self.fluid_id = np.asarray(fid, dtype=int)
        self.rho0_p, self.kappa_p, self.mu_p = self.materials.lookup(self.fluid_id)

    def take(self, rows) -> None:
        """Keep the rows ``rows`` (mask or index array), in that order."""
        self.ids = self.ids[rows]
        self.mass = np.ascontiguousarray(self.mass[rows])
        self.set_fluid(self.fluid_id[rows])
        self.ksp_guess = np.ascontiguousarray(self.ksp_guess[rows])

    def append(self, ids, mass, fid) -> None:
        """New rows after the old ones (no history: KSP guess 0)."""
        cat = lambda a, b: np.ascontiguousarray(np.concatenate([a, b]))  # noqa: E731
        self.ids = cat(self.ids.astype(np.int64), np.asarray(ids, dtype=np.int64))
        self.mass = cat(self.mass, np.asarray(mass, dtype=float))
        self.set_fluid(cat(self.fluid_id, np.asarray(fid, dtype=int)))
        self.ksp_guess = cat(self.ksp_guess, np.zeros((len(ids), self.dim)))


# The packed history: one row per particle, the columns rate_x (dim),
# rate_v (dim), rate_rho, acceleration (dim), move_velocity (dim), ksp_guess
# (dim): 5 dim + 1, 11 in 2D (the swarm's "history" field).


def pack_history(rates: np.ndarray | None, n: int, acceleration, move_velocity,
                 ksp_guess, dim: int = 2) -> np.ndarray:
    """(n, 5 dim + 1): the predictor-corrector's rates [x, v, rho] (zeros
    without them), the last acceleration and motion velocity, the KSP guess."""
    r = rates if rates is not None else np.zeros(state.width(dim) * n)
    return np.column_stack([*state.split(r, dim, n), acceleration, move_velocity,
                            ksp_guess])


def unpack_history(h: np.ndarray, dim: int = 2):
    """The inverse of :func:`pack_history`: (rates packed as the state Vec,
    acceleration, move velocity, KSP guess)."""
    h = h.reshape(len(h), -1)
    d = dim
    rates = state.join(h[:, 0:d], h[:, d:2 * d], h[:, 2 * d])
    a = state.width(d)
    return (rates, np.ascontiguousarray(h[:, a:a + d]),
            np.ascontiguousarray(h[:, a + d:a + 2 * d]),
            np.ascontiguousarray(h[:, a + 2 * d:a + 3 * d]))


@dataclass
class InitialFluid:
    """This rank's fluid rows at the start of a run."""
    ids: np.ndarray          # global ids
    rows: np.ndarray         # this rank's rows of the source arrays
    n_global: int
    position: np.ndarray
    density: np.ndarray
    mass: np.ndarray         # the physical masses (the restart file's on restart)
    source_mass: np.ndarray  # the source's masses (the swarm's volumes)
    fluid: np.ndarray


def initial_fluid(case, restart_from, layout, dim: int = 2) -> InitialFluid:
    """The fluid's initial arrays: the case's, or (inflow/outflow: its count
    changed during the run) the restart file's; this rank's rows of them."""
    nf0 = len(case.fluid_position)
    src = (case.fluid_position, case.fluid_density, case.fluid_mass)
    fid = (np.zeros(nf0, dtype=int) if case.fluid_id is None
           else np.asarray(case.fluid_id, dtype=int))
    x_all = np.asarray(case.fluid_position if restart_from is None
                       else restart_from.fluid["position"], dtype=float).reshape(-1, dim)
    rows = ids = layout.initial_rows(x_all)
    n_global = nf0
    if restart_from is not None and case.open:
        rf = restart_from.fluid
        ids = np.asarray(rf["id"], dtype=np.int64).ravel()
        rows = np.arange(len(ids))
        n_global = len(ids)
        fid = np.asarray(rf.get("fluid", np.zeros(len(ids))), dtype=int).ravel()
        src = (rf["position"], rf["density"], rf["mass"])
    mass = (src[2] if restart_from is None else restart_from.fluid["mass"])
    return InitialFluid(ids, rows, n_global,
                        np.asarray(src[0], dtype=float).reshape(-1, dim)[rows],
                        np.asarray(src[1], dtype=float).ravel()[rows],
                        np.asarray(mass, dtype=float).ravel()[rows].copy(),
                        np.asarray(src[2], dtype=float).ravel()[rows], fid[rows])
