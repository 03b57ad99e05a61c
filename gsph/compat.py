"""petsc4py version differences, in one place."""
from __future__ import annotations

import numpy as np
from petsc4py import PETSc

PETSC_VERSION = PETSc.Sys.getVersion()


def swarm_field(swarm: PETSc.DMSwarm, name: str, bs: int) -> np.ndarray:
    """``getField`` returns a flat (n*bs,) array in 3.18 and (n, bs) later:
    always give (n, bs) (a view; restore with :func:`restore_field`)."""
    arr = swarm.getField(name)
    return np.asarray(arr).reshape(-1, bs)


def restore_field(swarm: PETSc.DMSwarm, name: str) -> None:
    swarm.restoreField(name)
