"""Fluid constitutive model (60)-(65): Tait equation of state, hydrostatic
initialisation and the Newtonian stress with the deviatoric rate of
deformation, numpy-level: the initialisation, outputs and mirror
pressures.  The kernels evaluate (64) and (60)-(62) point by point with
the compiled forms of :mod:`gsph.pointwise`; these stay numpy (numpy's
vectorised power rounds otherwise than the compiled one, so calling the
compiled function here would change results).
"""
from __future__ import annotations

import numpy as np


def tait_kappa(rho0: float, c0: float, gamma: float) -> float:
    """kappa = rho0 c0^2 / gamma, so that c0^2 = dp/drho at rho0 (64)."""
    return rho0 * c0 * c0 / gamma


def tait_pressure(rho, rho0, kappa, gamma):
    """Tait EOS (64): p = kappa [(rho/rho0)^gamma - 1]."""
    return kappa * ((np.asarray(rho) / rho0) ** gamma - 1.0)


def hydrostatic_density(z, H, rho0, kappa, gamma, g):
    """Hydrostatic initialisation (65):
    rho = rho0 (1 + rho0 g (H - z)/kappa)^(1/gamma), which with (64) gives
    exactly p = rho0 g (H - z)."""
    return rho0 * (1.0 + rho0 * g * (H - np.asarray(z)) / kappa) ** (1.0 / gamma)


def newtonian_stress(grad_v, p, mu):
    """Newtonian stress (60)-(62) from a velocity gradient ``grad_v[a, b] =
    d v_a / d x_b`` (shape (..., d, d)): sigma = -p I + 2 mu d', with
    d = (L + L^T)/2 and d' = d - tr(d)/dim I."""
    L = np.asarray(grad_v)
    dim = L.shape[-1]
    d = 0.5 * (L + np.swapaxes(L, -1, -2))
    tr = np.trace(d, axis1=-2, axis2=-1)
    eye = np.eye(dim)
    dev = d - (tr / dim)[..., None, None] * eye
    return -np.asarray(p)[..., None, None] * eye + 2.0 * np.asarray(mu)[..., None, None] * dev


def tait_internal_energy(rho, rho0: float, kappa: float, gamma: float):
    """Internal energy per unit mass of the Tait fluid (64),
    ``e(rho) = int_rho0^rho p(r)/r^2 dr``
    ``= kappa [ (rho^(g-1) - rho0^(g-1)) / ((g-1) rho0^g) + 1/rho - 1/rho0 ]``,
    so that ``de/dt = (p/rho^2) drho/dt`` (zero at rho0)."""
    rho = np.asarray(rho, dtype=float)
    g = gamma
    return kappa * ((rho ** (g - 1.0) - rho0 ** (g - 1.0)) / ((g - 1.0) * rho0 ** g)
                    + 1.0 / rho - 1.0 / rho0)


def tait_density(p, rho0: float, kappa: float, gamma: float):
    """The Tait law (64) inverted, ``rho = rho0 (1 + p/kappa)^(1/gamma)``
    (pressures below -kappa give a vanishing density)."""
    return rho0 * np.maximum(1.0 + np.asarray(p, dtype=float) / kappa, 1e-12) ** (1.0 / gamma)
