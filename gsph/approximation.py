"""The approximation: shape functions of the nodes at any points.

The nodes are the fluid particles (columns 0..n-1, volumes M/rho) followed
by the boundary nodes, if any (columns n..).  Periodic directions are taken
by image points whose columns map back to their particle
(:mod:`gsph.periodic`).  :meth:`Approximation.shape_at` evaluates SPH,
Shepard or linear MLS functions (1)/(14)/(15) with the switch to a constant
basis (:mod:`gsph.shape`); :meth:`Approximation.nodal_pass` is the one-pass
nodal evaluation of :mod:`gsph.generated.nodal2` (``nodal3`` in 3D), both
taken from the run's dimension's :mod:`gsph.ops`.
"""
from __future__ import annotations

import numpy as np

from .monitor import timed
from .neighbors import neighbor_lists
from .ops import for_dim
from .periodic import Periodic
from .shape_functions import ShapeFunctions


class Approximation:
    """Shape functions of one run (kernel, basis, periodicity)."""

    def __init__(self, cfg, opts: dict, periodic: Periodic | None):
        self.cfg = cfg
        self.shape, self.weight = opts["shape"], opts["weight"]
        self.cond_max = opts["mls_cond_max"]
        self.grad_max = opts["mls_grad_max"]
        self.periodic = periodic
        ops = for_dim(cfg.dim)
        self._shape_functions = ops.shape_functions
        self._nodal_pass = ops.nodal_pass

    def wrap(self, x) -> np.ndarray:
        """Positions in the periodic box (``x`` itself without periodicity)."""
        return x if self.periodic is None else self.periodic.wrap(x)

    @staticmethod
    def with_boundary_nodes(x, vol, boundary):
        """Positions and volumes of the nodes: the particles, then the
        boundary nodes' (if ``boundary`` has any)."""
        if boundary is not None and boundary.n:
            return np.concatenate([x, boundary.x]), np.concatenate([vol, boundary.vol])
        return x, vol

    def shape_at(self, xq, x, vol, boundary=None, gradients: bool = True) -> ShapeFunctions:
        """Shape functions of the particles (positions ``x``, volumes
        ``vol``) and of ``boundary``'s nodes at the points ``xq``;
        ``gradients=False``: the values alone."""
        c = self.cfg
        xs, vs = self.with_boundary_nodes(x, vol, boundary)
        src = None
        if self.periodic is not None:
            xq = self.periodic.wrap(xq)
            xs, src = self.periodic.extend(self.periodic.wrap(xs))
            vs = vs[src]
        with timed("gsph.neighbors"):
            ip, ind = neighbor_lists(xq, xs, c.cutoff, c.box)
        with timed("gsph.shape"):
            sf = self._shape_functions(xq, xs, vs, ip, ind, c.h, c.kernel_id,
                                       self.shape, self.weight, self.cond_max, gradients,
                                       grad_max=self.grad_max)
        if src is not None:
            sf.indices = Periodic.remap(sf.indices, src)
        if boundary is not None and boundary.n:
            sf.fixed = (boundary.rho, boundary.v)
        return sf

    def nodal_pass(self, x, vol, boundary, vn, rho, materials, gravity,
                   gradients: bool, slope=None, grad_v: bool = False, diffusing=None):
        """:func:`gsph.generated.nodal2.nodal_pass` (or ``nodal3``) at the particles ``x`` against the
        nodes: shape functions, stresses, forces, row sums and rates in one
        pass (no periodic images: their columns are remapped afterwards);
        ``diffusing``: the densities of ``G``'s columns
        (:meth:`gsph.regularisation.Regularisation.diffusing`)."""
        c = self.cfg
        xs, vs = self.with_boundary_nodes(x, vol, boundary)
        with timed("gsph.neighbors"):
            ip, ind = neighbor_lists(x, xs, c.cutoff, c.box)
        r0q, kq, muq = materials
        with timed("gsph.nodal"):
            out = self._nodal_pass(xs, vs, ip, ind, c.h, c.kernel_id, self.shape,
                                   self.weight, self.cond_max, vn, rho, r0q, kq, c.gamma,
                                   muq, gravity, c.zeta_per_rho, c.p_back,
                                   gradients=gradients, slope=slope, grad_v=grad_v,
                                   grad_max=self.grad_max, diffusing=diffusing)
        if boundary.n:
            out[0].fixed = (boundary.rho, boundary.v)
        return out
