"""The boundaries of the projection's pressure equation: which particles
are at the free surface, and the test functions' gradient correction that
keeps the free surface out of the weak divergence.

Walls are filled by the reflections of the particles across the case's
mirror planes (:mod:`gsph.mirror`, the planes of the boundary nodes), as
ghost points with their particles' volumes.  With them:

- the free surface: ``div r / 2 = tr(B_i)/2`` of :mod:`gsph.shifting`
  summed over the particles and the ghosts is below ``threshold`` (1 in
  the bulk and next to a wall, about 0.5 at a surface);
- the outward normal there, ``-grad C/|grad C|`` of the same sums;
- the correction: nodal quadrature does not integrate the gradients of
  the shape functions consistently, ``t_i = sum_k W_k grad N_i(x_k)`` is
  ``int_Gamma N_i n`` over the truncated support (the surface, the walls)
  and, in a disordered cloud, not zero in the bulk either.  The weak
  divergence ``sum_k W_k grad N_i(x_k) . u_k`` then sees a uniform
  translation as a flux.  The test functions take corrected gradients
  ``grad N_i + xi_i N_i`` with ``xi_i = (T_i - t_i)/m_i``, ``m_i = sum_k W_k
  N_i(x_k)``, so that ``sum_k W_k (grad N_i + xi_i N_i)(x_k) = T_i``, the
  walls' part alone: ``T_i = -sum_g W_g grad N_i(x_g)`` over the ghosts
  (the fluid and its reflections together have no wall truncation).  A
  uniform velocity then has no divergence but its flux into the walls
  (Chen et al. 2013, variationally consistent integration, applied to the
  test functions only: the trial gradients keep linear consistency, so a
  fluid at rest keeps its exact hydrostatic pressure).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import mirror, shifting
from .neighbors import neighbor_lists
from .pressure import point_rows


@dataclass
class Boundary:
    """The pressure equation's boundary at one state (owned rows)."""
    surface: np.ndarray     # bool: a free-surface particle (Dirichlet row)
    normal: np.ndarray      # outward unit normal (0 where grad C is 0)
    div_r: np.ndarray       # tr(B)/2 with the ghosts
    xi: np.ndarray          # the test functions' gradient correction


def ghosts(case, x, vol, reach: float):
    """The particles within ``reach`` of the case's mirror planes (and
    corners) reflected across them: positions, volumes and the unit normal
    of the one plane a ghost is reflected across (zero for the corners')."""
    planes = case.mirror_planes
    d = x.shape[1]
    if not planes or not len(x):
        return np.zeros((0, d)), np.zeros(0), np.zeros((0, d))
    groups = mirror.groups(planes, case.mirror_corners, x, reach)
    xg = mirror.reflect_points(planes, groups, x)
    vg = np.concatenate([vol[idx] for idx, _ in groups])
    normals = []
    for idx, chain in groups:
        nrm = np.asarray(planes[chain[0]][1], dtype=float)
        nrm = nrm / np.linalg.norm(nrm) if len(chain) == 1 else np.zeros(d)
        normals.append(np.tile(nrm, (len(idx), 1)))
    return xg, vg, np.concatenate(normals)


class _Pairs:
    """A CSR of neighbour pairs (what :func:`gsph.shifting.concentration_gradient` reads)."""

    def __init__(self, indptr, indices):
        self.indptr, self.indices = indptr, indices


def surface_and_normal(x, vol, xg, vg, cfg, dx: float, threshold: float):
    """Free-surface mask, outward normal and ``div r / 2`` of the
    particles ``x`` with the ghosts ``(xg, vg)`` (module doc)."""
    xs = np.concatenate([x, xg]) if len(xg) else x
    vs = np.concatenate([vol, vg]) if len(xg) else vol
    ip, ind = neighbor_lists(x, xs, cfg.cutoff, cfg.box)
    grad_c, _, lam = shifting.concentration_gradient(_Pairs(ip, ind), xs, vs, len(x),
                                                     cfg.h, cfg.kernel_id, (0.0, 0.0), dx)
    norm = np.sqrt((grad_c ** 2).sum(1))
    normal = np.where(norm[:, None] > 0, -grad_c / np.where(norm > 0, norm, 1.0)[:, None],
                      0.0)
    return lam < threshold, normal, lam


def truncation(sf, W, n: int):
    """``t_i = sum_k W_k grad N_i(x_k)`` and ``m_i = sum_k W_k N_i(x_k)``
    over the points of ``sf`` (stored gradients)."""
    rows = point_rows(sf)
    w = W[rows]
    t = np.column_stack([np.bincount(sf.indices, weights=w * sf.dNx, minlength=n)[:n],
                         np.bincount(sf.indices, weights=w * sf.dNy, minlength=n)[:n]])
    m = np.bincount(sf.indices, weights=w * sf.N, minlength=n)[:n]
    return t, m


def wall_flux(sf_ghosts, vg, ng, n: int) -> np.ndarray:
    """``T_i = -sum_g W_g grad N_i(x_g)`` over the ghosts, each ghost's
    part along its plane's normal ``ng`` (the corners' whole): in a
    disordered cloud the sum has a part along the wall, which would count
    a flow along it as a flux into it."""
    rows = point_rows(sf_ghosts)
    nx, ny = ng[rows, 0], ng[rows, 1]
    plane = (nx != 0) | (ny != 0)
    along = sf_ghosts.dNx * nx + sf_ghosts.dNy * ny
    gx = np.where(plane, along * nx, sf_ghosts.dNx)
    gy = np.where(plane, along * ny, sf_ghosts.dNy)
    w = vg[rows]
    return -np.column_stack([np.bincount(sf_ghosts.indices, weights=w * gx, minlength=n)[:n],
                             np.bincount(sf_ghosts.indices, weights=w * gy, minlength=n)[:n]])


def correction(sf, W, n: int, sf_ghosts=None, vg=None, ng=None):
    """``xi_i = (T_i - t_i)/m_i`` (module doc); ``sf_ghosts``: the
    particles' shape functions at the ghosts of volumes ``vg`` and plane
    normals ``ng`` (None: no walls, T = 0)."""
    t, m = truncation(sf, W, n)
    T = np.zeros_like(t)
    if sf_ghosts is not None and sf_ghosts.n_points:
        T = wall_flux(sf_ghosts, vg, ng, n)
    return (T - t) / np.where(m > 0, m, 1.0)[:, None]


def boundary(approx, case, cfg, x, vol, sf, dx: float, threshold: float) -> Boundary:
    """The boundary of the pressure equation at the particles ``x``
    (volumes ``vol``, nodal quadrature: ``sf`` at the particles)."""
    xg, vg, ng = ghosts(case, x, vol, cfg.cutoff)
    surface, normal, lam = surface_and_normal(x, vol, xg, vg, cfg, dx, threshold)
    sfg = approx.shape_at(xg, x, vol, None, gradients=True) if len(xg) else None
    return Boundary(surface, normal, lam, correction(sf, vol, len(x), sfg, vg, ng))
