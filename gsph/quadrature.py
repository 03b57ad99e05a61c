"""Quadrature of the weak form (method.md section 4): points + weights.

Every integral is a sum over quadrature points ``k`` with weights ``W_k``:
``m_ij = sum_k rho_k N_i(x_k) N_j(x_k) W_k`` (42),
``f_i^int = -sum_k sigma_k grad N_i(x_k) W_k`` (43)/(67),
``f_i^ext = sum_k N_i(x_k) b_k W_k`` (44)/(68).
A variant supplies the points, their weights and densities and the shape
functions there; the mass matrix and the forces use the same code for all.

Hooks (all optional, called by :class:`gsph.simulation.Simulation`):
``setup(sim)`` once after the particles exist; ``pre_step(sim, t, dt)``
before and ``post_step(sim, t, dt)`` after every time step (a variant whose
points move advances them here); ``state() -> dict[str, ndarray]`` and
``load_state(dict)`` for the checkpoint/restart files.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .shape import ShapeFunctions


@dataclass
class QuadraturePoints:
    shape: ShapeFunctions    # N_i(x_k), grad N_i(x_k) (rows k, columns i)
    weights: np.ndarray      # W_k
    density: np.ndarray      # rho_k


class NodalQuadrature:
    """Nodal integration (41)-(44): the points are the particles and
    ``W_k = V_k = M_k / rho_k``; the particle shape functions are reused."""

    name = "nodal"

    def points(self, sim, x, rho, shape_particles: ShapeFunctions) -> QuadraturePoints:
        return QuadraturePoints(shape_particles, sim.mass / rho, np.asarray(rho))


QUADRATURES = {"nodal": NodalQuadrature}


def make_quadrature(name: str):
    try:
        return QUADRATURES[name]()
    except KeyError:
        raise ValueError(f"-gsph_quadrature {name!r}: unknown; valid choices: "
                         + ", ".join(QUADRATURES)) from None
