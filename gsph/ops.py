"""The compiled operations of each dimension, chosen once per run.

Every kernel of the method is written once, as a template that
:mod:`gsph.codegen` writes out for 2D and for 3D (``gsph/generated``); the
MLS rows too (:mod:`gsph.shape`).
A run takes the operations of its dimension from
:data:`OPS` once (``for_dim(cfg.dim)``); the modules that use them pass
gradients as ``*sf.grads`` and gravity as ``*g`` and never ask for the
dimension themselves.
"""
from __future__ import annotations

from types import SimpleNamespace

from .generated import (dissipation2, dissipation3, forces2, forces3, kernels2, kernels3,
                        mls2, mls3, nodal2, nodal3, stabilisers2, stabilisers3)


def _ops(dim, kernels, forces, nodal, mls, stabilisers, dissipation, quadratures, schemes,
         wall_cells):
    return SimpleNamespace(
        dim=dim,
        quadratures=quadratures,                    # the -gsph_quadrature variants
        schemes=schemes,                            # the -gsph_scheme choices
        kernel=kernels.kernel,                      # (18), (19), Wendland C2
        kernel_values=kernels.kernel_values,
        galerkin_forces=forces.galerkin_forces,     # (67), (68), (56) at points
        galerkin_forces_materials=forces.galerkin_forces_materials,
        particle_rates=forces.particle_rates,       # (75), (70)
        xsph_velocity=forces.xsph_velocity,         # (84)
        nodal_pass=nodal.nodal_pass,                # all of the above, one pass
        shape_functions=mls.shape_functions,        # (1), Shepard, (8)-(15)
        stabilisers=stabilisers,                    # delta-SPH and the shift's sums
        dissipation=dissipation,                    # the Riemann pair dissipation
        # the nearest wall particle of the shift's wall rule by a cell search
        # (3D walls are many) rather than from pair lists
        wall_cells=wall_cells)


OPS = {2: _ops(2, kernels2, forces2, nodal2, mls2, stabilisers2, dissipation2,
               ("nodal", "background", "attached", "stress_points", "nodal_stress"),
               ("pc", "leapfrog", "projection"), False),
       # the background cells, stress points and the projection are 2D only
       3: _ops(3, kernels3, forces3, nodal3, mls3, stabilisers3, dissipation3, ("nodal",),
               ("pc", "leapfrog"), True)}


def for_dim(dim: int) -> SimpleNamespace:
    """The operations of a ``dim``-dimensional run."""
    return OPS[dim]
