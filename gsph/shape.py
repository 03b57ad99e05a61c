"""Shape functions N_j(x) and their gradients at arbitrary evaluation points.

For each evaluation point ``x`` (one CSR row) and each neighbour node ``j``:

- ``sph`` (1): ``N_j = V_j W_j(x)``, ``grad N_j = V_j grad W_j(x)``; not a
  partition of unity (3).
- ``shepard``: ``N_j = w_j / sum_k w_k`` (zero-order consistent).
- ``mls``: linear moving least squares in the scaled basis (15),
  ``p_j = (1, (x_j - x)/h, ...)``, ``M(x) = sum_j w_j p_j p_j^T``
  (8)-(10), ``N_j = p(0)^T M^-1 p_j w_j`` (14)/(15), with weights
  ``w_j = W_j V_j`` (MLS-RKPM, (11)) or ``w_j = W_j`` (classic MLS, (12)).
  Gradients are analytic: ``grad M^-1 = -M^-1 (grad M) M^-1`` plus the
  x-dependence of ``p_j`` and ``w_j``.  They satisfy (16)-(17):
  ``sum N_j = 1``, ``sum grad N_j = 0``, ``sum x_j N_j = x``,
  ``sum x_j (x) grad N_j = I``.

Ill-conditioning (Dilts): where the 1-norm condition number of the moment
matrix in an isotropic scaling (``m00`` and the mean second moment to 1)
exceeds ``cond_max`` (or it is not positive definite), or where the largest
``|grad N_j| h`` exceeds ``grad_max``, the point falls back to Shepard
functions; the per-point flag is returned.  The scaling makes the
condition number independent of h and of the kernel: 1 on a full lattice,
growing as ``(h/t)^2`` at a film ``t`` thick.

The row routine is written once for both dimensions
(``gsph/templates/mls.py.in``, :mod:`gsph.generated.mls2` and ``mls3``);
:func:`shape_functions` takes the dimension from the points.
"""
from __future__ import annotations

import math

import numpy as np

from .generated import mls2, mls3
from .shape_functions import ShapeFunctions

_BY_DIM = {2: mls2.shape_functions, 3: mls3.shape_functions}


def shape_functions(xq, xs, vol, indptr, indices, h, kernel_id, shape="mls",
                    weight="rkpm", cond_max=1e6, gradients=True,
                    grad_max=math.inf) -> ShapeFunctions:
    """Evaluate N_j(x_q), grad N_j(x_q) on the CSR neighbour structure.

    ``xs`` node positions (n, dim), ``vol`` node volumes V_j (used by SPH
    and by the RKPM weights (11)), ``xq`` the points (m, dim).
    ``gradients=False``: the values alone (``grads`` is None; 8 bytes per
    pair and component fewer, for interpolation only).  Serial, no
    communication.
    """
    return _BY_DIM[np.shape(xs)[1]](
        xq, xs, vol, indptr, indices, h, kernel_id, shape, weight, cond_max,
        gradients, grad_max)
