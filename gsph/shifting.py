"""Particle regularisation: a Fickian shift of the particle positions.

Particles that move with the interpolated velocity (75) follow the flow
exactly, so a strain that lasts (the stagnation points of Taylor-Green, a
spreading front) stretches the particle distribution until the shape
functions degrade.  The shift of Lind et al. (2012), in the delta+-SPH form
of Sun et al. (2017), moves each particle down the gradient of the
particle concentration ``C_i = sum_j V_j W_ij``::

    delta r_i = -A h U dt grad C_i,
    grad C_i = sum_j V_j [1 + R (W_ij / W(dx))^4] grad_i W_ij,

with Sun et al.'s tensile term ``R = -gsph_shift_close``, which weighs
close neighbours more, and ``U`` the largest interpolated speed (over every
rank), so that a
fluid at rest never shifts.  gsph writes it as a shifting velocity
``u_s = -A h U grad C`` added to the velocity the particles move with:
every integrator then takes it without a separate position update, and
``|u_s| <= U`` keeps each step's shift below the step's largest
displacement (a CFL fraction of h).  ``grad C`` is the raw kernel sum, not
an MLS gradient: the MLS gradient of a constant is zero and cannot see
disorder.

Free surfaces: the kernel sum is truncated there and ``grad C`` points
inwards, so a shift would push the particles out.  A particle whose
``div r / dim = tr(B_i)/dim``, ``B_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij``
(the renormalisation matrix, ``I`` in the bulk, disordered or not; Marrone
et al. 2010) is below ``-gsph_shift_surface`` is at the surface; it and
every particle with a surface particle among its neighbours keep only the
anti-clustering part of the shift, ``R ((W_ij/W(dx/2))^4 - 1)`` for the
neighbours closer than dx/2 (zero there), which pushes apart particles that
pair up, and nothing else.

Walls: the Lennard-Jones wall particles carry no volume, so next to them
the sum is truncated too; within the support of a wall particle the shift
loses its component into the wall (:func:`off_walls`).  Boundary nodes take
part in the sums as nodes.

The fields are carried to the shifted positions by the ALE transport terms
(first order, with the MLS gradients): ``drho/dt += grad rho . u_s`` and
``dv/dt += (grad v) u_s``.  The particle masses do not change, so the
mass identity (57) holds exactly.
"""
from __future__ import annotations

import numba
import numpy as np

from .ops import for_dim

#: the anti-clustering part acts on neighbours closer than this times dx
#: (1 dx also pushes apart the neighbours of a flow that compresses the
#: lattice anisotropically, as the elliptical drop's: 25x its semi-axis error)
CLOSE = 0.5


def kernel_weights(kernel_id, dx, h, dim):
    """``W(dx)`` and ``W(CLOSE dx)``, the scales of the tensile term and of
    the anti-clustering part."""
    kernel = for_dim(dim).kernel
    zeros = (0.0,) * (dim - 1)
    return (float(kernel(int(kernel_id), float(dx), *zeros, float(h))[0]),
            float(kernel(int(kernel_id), float(CLOSE * dx), *zeros, float(h))[0]))


def concentration_gradient(sf, xs, vol, n_rows, h, kernel_id, periods, dx, R=0.2):
    """``grad C_i`` with the tensile term ``R``, its anti-clustering part
    and ``div r / dim`` (module doc) for the first ``n_rows`` rows of the
    particle shape functions ``sf`` (its CSR gives the pairs), against the
    nodes ``xs`` of volumes ``vol`` (particles, then boundary nodes);
    ``periods``: the periodic lengths (None or 0: none)."""
    dim = np.shape(xs)[1]
    n = len(xs)
    return for_dim(dim).stabilisers.stabiliser_sums(
        sf, xs, vol, np.zeros(n), np.zeros(n), None, (0.0,) * dim, None, 0, n_rows, h,
        kernel_id, 0.0, *kernel_weights(kernel_id, dx, h, dim), R,
        periods or (0.0,) * dim)[1:]


def velocity_gradients(sf, v, n_rows):
    """``L = grad v`` (31)/(62) at the first ``n_rows`` rows of ``sf``
    (stored gradients), rows ``L_ab = d v_a / d x_b`` row-major."""
    return for_dim(len(sf.grads)).stabilisers.velocity_gradients(sf, v, n_rows)


def transport_acceleration(L, us):
    """The ALE transport of the velocity, ``(grad v) u_s`` per row, for
    ``d = us.shape[1]`` and ``L`` with ``d*d`` columns row-major
    (``L_ab = d v_a / d x_b``)."""
    us = np.asarray(us)
    n, d = us.shape
    L = np.asarray(L)
    if L.shape != (n, d * d):
        raise ValueError(f"L has shape {L.shape}, expected {(n, d * d)}")
    return np.einsum("nab,nb->na", L.reshape(n, d, d), us)


@numba.njit(cache=True)
def _near_surface(indptr, indices, lam, n_rows, surface):
    near = np.zeros(n_rows, dtype=np.bool_)
    for i in range(n_rows):
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j < lam.shape[0] and lam[j] < surface:
                near[i] = True
                break
    return near


def near_surface(sf, lam, n_rows, surface):
    """Rows with a free-surface particle (``lam < surface``) among their
    neighbours, themselves included: there ``grad C`` is mostly the
    truncation of the kernel sum, not disorder."""
    return _near_surface(sf.indptr, sf.indices, lam, int(n_rows), float(surface))


def shifting_velocity(grad_c, grad_close, near, speed, h, strength):
    """``u_s = -A h U grad C`` (module doc); on the rows ``near`` a free
    surface the anti-clustering part alone; its length at most ``U``."""
    return for_dim(np.shape(grad_c)[1]).stabilisers.shifting_velocity(
        grad_c, grad_close, near, speed, strength * h * speed)


def off_walls(us, x, walls, reach):
    """``u_s`` without its component into the wall, along the normal of
    the nearest wall particle within ``reach`` (the support): next to a
    Lennard-Jones wall the kernel sum is truncated, and the shift would push
    the particles into the wall; along it and away from it the shift is free.
    ``walls.nearest_within(x, reach)`` gives the normals and each point's
    nearest wall particle (-1: none within reach)."""
    if not walls.present or not len(us):
        return us
    wn, nearest = walls.nearest_within(np.ascontiguousarray(x[:len(us)]), reach)
    return for_dim(np.shape(us)[1]).stabilisers.project_off_walls(
        nearest, np.ascontiguousarray(wn), np.ascontiguousarray(us))
