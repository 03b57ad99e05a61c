"""The stabilising terms added to the rates of one evaluation.

Two options, each off at 0, each documented in its own module:

- ``-gsph_delta``: the delta-SPH density diffusion of :mod:`gsph.diffusion`
  in the continuity equation (70);
- ``-gsph_shift``: the Fickian particle shift of :mod:`gsph.shifting`, as a
  shifting velocity added to the motion velocity, with its ALE transport
  terms in the density rate and the acceleration.

:class:`Regularisation` says which field gradients the evaluation must
compute (the fused nodal pass returns them; the three-pass path takes them
from the stored shape-function gradients) and turns them into
:class:`Terms`.  Both terms depend on the positions, the densities and the
interpolated velocity, not on the velocity parameters, so the leapfrog's
drift reuses them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import diffusion, shifting
from .monitor import timed


@dataclass
class Terms:
    """What the evaluation adds to its owned rows (None: nothing)."""
    move: np.ndarray | None = None    # shifting velocity u_s
    drho: np.ndarray | None = None    # delta-SPH D + grad rho . u_s
    acc: np.ndarray | None = None     # (grad v) u_s


class Regularisation:
    """The ``-gsph_delta`` and ``-gsph_shift`` terms of one run."""

    def __init__(self, cfg, opts: dict, approx, walls, gravity, allreduce):
        self.cfg, self.approx, self.walls, self.gravity = cfg, approx, walls, gravity
        self.delta, self.hydro = opts["delta"], opts["delta_hydrostatic"]
        self.shift, self.surface = opts["shift"], opts["shift_surface"]
        self.allreduce = allreduce
        self.dx = cfg.h / opts["hdx"]
        self.close = opts["shift_close"]

    @property
    def active(self) -> bool:
        return self.delta > 0 or self.shift > 0

    def periods(self):
        per = self.approx.periodic
        return per.L if per is not None else (0.0, 0.0)

    def slopes(self, nodes) -> np.ndarray | None:
        """The hydrostatic slopes of the density gradient ``G`` (zeros: the
        plain gradient), or None when no term needs ``G``."""
        if not self.active:
            return None
        return diffusion.hydrostatic_slopes(nodes.rho, nodes.rho0, nodes.kappa,
                                            self.cfg.gamma, self.hydro and self.delta > 0)

    def gradients(self, sfp, x, nodes, vn, slope):
        """``G`` and ``L`` for the three-pass path, from ``sfp``'s stored
        gradients (None where not needed)."""
        G = L = None
        if self.active:
            G = diffusion.density_gradients(sfp, x, nodes.rho, nodes.rho0, slope,
                                            self.gravity, self.periods())
        if self.shift > 0:
            L = shifting.velocity_gradients(sfp, vn, nodes.n_own)
        return G, L

    def terms(self, sfp, x, nodes, boundary, vhat, slope, G, L) -> Terms:
        """The owned rows' terms at this state."""
        out = Terms()
        if not self.active:
            return out
        cfg, nr, g = self.cfg, nodes.n_own, self.gravity
        with timed("gsph.regularisation"):
            if self.delta > 0:
                out.drho = diffusion.density_diffusion(
                    sfp, x, nodes.rho, nodes.mass / nodes.rho, nodes.rho0, slope, g, G,
                    nr, cfg.h, cfg.kernel_id, self.delta, cfg.c0, self.periods())
            if self.shift > 0:
                xs, vs = self.approx.with_boundary_nodes(x, nodes.mass / nodes.rho,
                                                         boundary)
                grad_c, grad_close, lam = shifting.concentration_gradient(
                    sfp, xs, vs, nodes.n, cfg.h, cfg.kernel_id, self.periods(), self.dx,
                    self.close)
                near = shifting.near_surface(sfp, lam, nr, self.surface)
                speed = float(np.sqrt((vhat[:nr] ** 2).sum(1)).max(initial=0.0))
                speed = self.allreduce(speed, "max")
                us = shifting.shifting_velocity(grad_c[:nr], grad_close[:nr], near, speed,
                                                cfg.h, self.shift)
                us = shifting.off_walls(us, x, self.walls, cfg.cutoff)
                # grad rho: G is of the deviation from rest (gsph.diffusion)
                grad_rho = G[:nr] + slope[:nr, None] * g[None, :]
                transport = (grad_rho * us).sum(1)
                out.drho = transport if out.drho is None else out.drho + transport
                Lr = L[:nr]
                out.acc = np.column_stack([Lr[:, 0] * us[:, 0] + Lr[:, 1] * us[:, 1],
                                           Lr[:, 2] * us[:, 0] + Lr[:, 3] * us[:, 1]])
                out.move = us
        return out
