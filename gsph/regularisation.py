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
:class:`Terms`, which hold what depends on the positions and densities
alone (the diffusion, the shift's direction, the density gradient); the
velocity enters through :meth:`Regularisation.rates`, at the evaluation and
again at the leapfrog's drift, whose velocity parameters are the kicked
ones (the shift scales with their largest interpolated speed).  Both
terms' kernel sums run in one pass over the pairs, compiled for the run's
dimension (``gsph/templates/stabilisers.py.in``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import diffusion, mirror, shifting
from .monitor import timed
from .ops import for_dim


@dataclass
class Terms:
    """The position-and-density parts of one evaluation's terms (owned
    rows; None: that term is off)."""
    drho: np.ndarray | None = None       # delta-SPH D
    direction: np.ndarray | None = None  # u_s / U (gsph.shifting)
    grad_rho: np.ndarray | None = None   # for the transport term
    grad_v: np.ndarray | None = None     # L at the evaluation, its entries row-major


class Regularisation:
    """The ``-gsph_delta`` and ``-gsph_shift`` terms of one run."""

    def __init__(self, cfg, opts: dict, approx, walls, gravity, allreduce):
        self.cfg, self.approx, self.walls, self.gravity = cfg, approx, walls, gravity
        self.delta, self.hydro = opts["delta"], opts["delta_hydrostatic"]
        self.ghosts = opts["delta_ghosts"]
        self.shift, self.surface = opts["shift"], opts["shift_surface"]
        self.allreduce = allreduce
        self.dx = cfg.h / opts["hdx"]
        self.close = opts["shift_close"]
        self.sums = for_dim(cfg.dim).stabilisers    # the pair sums of the run's dimension
        self.w_dx, self.w_close = shifting.kernel_weights(cfg.kernel_id, self.dx, cfg.h,
                                                          cfg.dim)

    @property
    def active(self) -> bool:
        return self.delta > 0 or self.shift > 0

    def periods(self):
        per = self.approx.periodic
        return tuple(per.L) if per is not None else (0.0,) * self.cfg.dim

    def diffusing(self, nodes, boundary):
        """``(rho, rho0, kappa)`` of the columns whose densities enter the
        diffusion and ``G``: the particles, then, with ``-gsph_delta_ghosts``
        and ghost nodes, the ghosts (each its particle's reflection, with the
        density :mod:`gsph.boundary` gives it), so that the sums next to a
        wall run over the mirrored, not a truncated, support."""
        rho, rho0, kappa = nodes.rho, nodes.rho0, nodes.kappa
        groups = boundary.ghost_groups if self.ghosts else None
        if groups and boundary.n:
            src = np.concatenate([idx for idx, _ in groups])
            return (np.concatenate([rho, boundary.rho]), np.concatenate([rho0, rho0[src]]),
                    np.concatenate([kappa, kappa[src]]))
        return rho, rho0, kappa

    def slopes(self, nodes, boundary=None) -> np.ndarray | None:
        """The hydrostatic slopes of the density gradient ``G`` (zeros: the
        plain gradient) at the columns of :meth:`diffusing`, or None when no
        term needs ``G``."""
        if not self.active:
            return None
        rho, rho0, kappa = self.diffusing(nodes, boundary)
        return diffusion.hydrostatic_slopes(rho, rho0, kappa, self.cfg.gamma,
                                            self.hydro and self.delta > 0)

    def ghost_gradients(self, G, boundary):
        """``G`` of the particles followed by the ghost nodes' (each its
        particle's, reflected across the planes it was reflected across: the
        deviation from rest is even about a wall) when the ghosts diffuse."""
        groups = boundary.ghost_groups if self.ghosts else None
        if G is None or not groups or not boundary.n:
            return G
        return np.concatenate([G, mirror.reflect_velocities(
            boundary.planes, boundary.plane_v, "freeslip", groups, G)])

    def gradients(self, sfp, x, nodes, vn, slope, boundary=None):
        """``G`` and ``L`` for the three-pass path, from ``sfp``'s stored
        gradients (None where not needed)."""
        G = L = None
        if self.active:
            rho, rho0, _ = self.diffusing(nodes, boundary)
            xs = x
            if len(rho) > len(x):
                xs, _ = self.approx.with_boundary_nodes(x, nodes.mass / nodes.rho, boundary)
            G = self.sums.density_gradients(sfp, xs, rho, rho0, slope,
                                            self.gravity, self.periods())
        if self.shift > 0:
            L = self.sums.velocity_gradients(sfp, vn, nodes.n_own)
        return G, L

    def terms(self, sfp, x, nodes, boundary, slope, G, L) -> Terms | None:
        """The owned rows' position-and-density parts at this state."""
        if not self.active:
            return None
        with timed("gsph.regularisation"):
            return self._terms(Terms(), sfp, x, nodes, boundary, slope, G, L)

    def _terms(self, out, sfp, x, nodes, boundary, slope, G, L) -> Terms:
        """:meth:`terms`: the diffusion's and the shift's kernel sums in one
        pass over the pairs (``stabiliser_sums`` of the run's dimension)."""
        cfg, nr, g = self.cfg, nodes.n_own, self.gravity
        # the rows' columns beyond the particles are boundary nodes
        xs, vs = self.approx.with_boundary_nodes(x, nodes.mass / nodes.rho, boundary)
        n_d = nr if self.delta > 0 else 0
        n_c = nodes.n if self.shift > 0 else 0
        rho, rho0, _ = self.diffusing(nodes, boundary)
        D, grad_c, grad_close, lam = self.sums.stabiliser_sums(
            sfp, xs, vs, rho, rho0, slope, g, self.ghost_gradients(G, boundary), n_d, n_c,
            cfg.h,
            cfg.kernel_id, self.delta * cfg.h * cfg.c0, self.w_dx, self.w_close,
            self.close, self.periods())
        if n_d:
            out.drho = D
        if n_c:
            near = shifting.near_surface(sfp, lam, nr, self.surface)
            unit = shifting.shifting_velocity(grad_c[:nr], grad_close[:nr], near, 1.0,
                                              cfg.h, self.shift)
            out.direction = shifting.off_walls(unit, x, self.walls, cfg.cutoff)
            # grad rho: G is of the deviation from rest (gsph.diffusion)
            out.grad_rho = G[:nr] + slope[:nr, None] * g[None, :]
            out.grad_v = L[:nr]
        return out

    def rates(self, terms: Terms | None, vhat):
        """What the terms add to the motion velocity, the density rate and
        the acceleration (each None where nothing) for the interpolated
        velocity ``vhat`` of the owned rows: ``u_s = U`` times the
        direction, ``U`` the largest ``|vhat|`` over every rank (the
        direction is positively homogeneous in ``U``: the wall rule and the
        bound ``|u_s| <= U`` commute with the scaling)."""
        if terms is None:
            return None, None, None
        drho, us, acc = terms.drho, None, None
        if terms.direction is not None:
            speed = float(np.sqrt((vhat ** 2).sum(1)).max(initial=0.0))
            us = self.allreduce(speed, "max") * terms.direction
            transport = (terms.grad_rho * us).sum(1)
            drho = transport if drho is None else drho + transport
            acc = shifting.transport_acceleration(terms.grad_v, us)
        return us, drho, acc
