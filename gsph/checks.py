"""The run's checks: a sound state after every step, no particle lost.

:func:`state_problem` is the per-step test (finite, inside the domain box,
rho/rho0 in [0.5, 2]) in one compiled pass, with the diagnosis naming the
worst particles only when it fails.  :func:`particles_problem` compares the
global count, the sums of the ids and of their squares and the total mass
with those of the start plus what entered minus what left (lost or
duplicated particles, by migration, inflow or outflow).
"""
from __future__ import annotations

import numpy as np

from . import integrator


class SimulationDiverged(RuntimeError):
    """The run produced a non-finite or unphysical state (message says why:
    the cause and the worst particles)."""

    def __init__(self, message: str, step: int, time: float):
        super().__init__(message)
        self.step = step
        self.time = time


class NonFiniteState(FloatingPointError):
    """An evaluation was handed NaN or Inf (a stage of the step blew up
    before the step's own check could see it); the stepper reports it as
    :class:`SimulationDiverged`."""


def check_finite(x, v, rho) -> None:
    """:class:`NonFiniteState` naming the first rows, unless every
    position, velocity parameter and density is finite."""
    if np.isfinite(x).all() and np.isfinite(v).all() and np.isfinite(rho).all():
        return
    bad = ~(np.isfinite(x).all(1) & np.isfinite(v).all(1) & np.isfinite(rho))
    raise NonFiniteState(f"an evaluation was handed non-finite positions, "
                         f"velocities or densities in {int(bad.sum())} particles; first "
                         + worst(bad.astype(float), x, "non-finite"))


def state_problem(y, x, v, rho, domain, rho0_p, ids) -> str | None:
    """What is wrong with the state (``y`` the packed state, ``x, v, rho``
    its views), naming the worst particles; None if it is sound."""
    if integrator.state_in_range(y, x, rho, domain, rho0_p):
        return None         # the common case; the diagnosis below otherwise
    if not np.all(np.isfinite(y)):
        bad = ~(np.isfinite(x).all(1) & np.isfinite(v).all(1) & np.isfinite(rho))
        return (f"non-finite position, velocity or density in {int(bad.sum())} "
                f"particles; first " + worst(bad.astype(float), x, "non-finite", ids=ids))
    d = np.asarray(domain).reshape(-1, 2)         # (lo, hi) per coordinate
    outside = np.maximum(d[:, 0] - x, x - d[:, 1]).max(1, initial=-np.inf)
    if outside.max(initial=0.0) > 0.0:
        box = ", ".join(f"{c} in [{lo:.4g}, {hi:.4g}]" for c, (lo, hi) in zip("xyz", d))
        return (f"{int((outside > 0).sum())} particles outside the domain box "
                f"{box}; farthest " + worst(outside, x, "distance", ids=ids))
    ratio = rho / rho0_p         # each particle's own fluid
    dev = np.maximum(0.5 - ratio, ratio - 2.0)
    if dev.max(initial=-1.0) > 0.0:
        return (f"density outside [0.5, 2] rho0 in {int((dev > 0).sum())} "
                f"particles; worst " + worst(np.abs(ratio - 1.0), x, "rho/rho0",
                                             ratio, ids=ids))
    return None


def particles_problem(layout, n_local: int, ids, mass, n_global: int, id_sums,
                      expected_mass: float) -> str | None:
    """Lost or duplicated fluid particles (see module doc), or None."""
    ids = ids.astype(np.int64)
    got = layout.allreduce(np.array([n_local, ids.sum(), (ids * ids).sum()],
                                    dtype=np.int64))
    want = np.array([n_global, *id_sums])
    total = layout.allreduce(float(mass.sum()))
    m0 = expected_mass
    if np.array_equal(got, want) and abs(total - m0) <= 1e-12 * abs(m0):
        return None
    return (f"particles lost or duplicated: {got[0]} fluid particles "
            f"(expected {n_global}), id sums {got[1]}/{got[2]} (expected "
            f"{want[1]}/{want[2]}), mass {total:.12g} kg (expected {m0:.12g} kg)")


def worst(score: np.ndarray, x: np.ndarray, label: str, values=None,
          k: int = 3, ids=None) -> str:
    """'particles (ids) [..] at (x, y), .. (label ..)' for the k largest
    scores (``values`` shown instead of the scores if given; ``ids``: the
    global ids of the rows)."""
    score = np.where(np.isfinite(score), score, np.inf)
    idx = np.argsort(-score, kind="stable")[:k]
    shown = score if values is None else np.asarray(values)
    pos = ", ".join("(" + ", ".join(f"{c:.4g}" for c in x[i]) + ")" for i in idx)
    val = ", ".join(f"{shown[i]:.4g}" for i in idx)
    shown_ids = idx if ids is None else np.asarray(ids)[idx]
    return f"particles (ids) {shown_ids.tolist()} at {pos} ({label} {val})"
