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
    walls: "WallPoints | None" = None   # the wall flux's quadrature


@dataclass
class WallPoints:
    """The points of :func:`wall_points` with the particles' functions there."""
    x: np.ndarray           # (m, 2)
    normal: np.ndarray      # into the fluid
    plane: np.ndarray       # the mirror plane of each point
    ds: float               # their spacing along the plane
    sf: object              # the particles' shape functions at them (values)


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


def wall_points(case, x, reach: float, ds: float):
    """Points along the case's mirror planes every ``ds`` within ``reach``
    of a particle, with the planes' unit normals into the fluid and the
    index of each point's plane: the quadrature of the wall flux (2D)."""
    pts, nrms, which = [], [], []
    for index, plane in enumerate(case.mirror_planes):
        p0, nrm, ext = np.asarray(plane[0], float), np.asarray(plane[1], float), plane[2]
        nrm = nrm / np.linalg.norm(nrm)
        tau = np.array([-nrm[1], nrm[0]])
        r = x - p0
        near = np.abs(r @ nrm) < reach
        if not near.any():
            continue
        t = r[near] @ tau
        t0, t1 = t.min() - reach, t.max() + reach
        origin = 0.0
        if ext is not None:
            t0, t1, origin = max(t0, ext[0]), min(t1, ext[1]), ext[0]
        # on a fixed lattice along the plane: the same points whichever
        # particles a rank holds
        k = np.arange(np.floor((t0 - origin) / ds), np.ceil((t1 - origin) / ds))
        s = origin + (k + 0.5) * ds
        s = s[(s > t0) & (s < t1)]
        pts.append(p0 + s[:, None] * tau)
        nrms.append(np.tile(nrm, (len(s), 1)))
        which.append(np.full(len(s), index))
    if not pts:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=int)
    return np.concatenate(pts), np.concatenate(nrms), np.concatenate(which)


def wall_flux(sf_wall, nw, ds: float, n: int) -> np.ndarray:
    """``T_i = int_wall N_i n_out = -sum_s N_i(x_s) n_s ds`` over the wall
    points (``sf_wall``: the particles' functions there, ``nw`` the normals
    into the fluid): along the walls' normals only, so that a flow along a
    wall has no flux into it."""
    rows = point_rows(sf_wall)
    w = -ds * sf_wall.N
    return np.column_stack([np.bincount(sf_wall.indices, weights=w * nw[rows, 0],
                                        minlength=n)[:n],
                            np.bincount(sf_wall.indices, weights=w * nw[rows, 1],
                                        minlength=n)[:n]])


def correction(sf, W, n: int, sf_wall=None, nw=None, ds: float = 0.0):
    """``xi_i = (T_i - t_i)/m_i`` (module doc); ``sf_wall``: the particles'
    shape functions at the wall points of normals ``nw``, spaced ``ds``
    (None: no walls, T = 0)."""
    t, m = truncation(sf, W, n)
    T = np.zeros_like(t)
    if sf_wall is not None and sf_wall.n_points:
        T = wall_flux(sf_wall, nw, ds, n)
    return (T - t) / np.where(m > 0, m, 1.0)[:, None]


def wetted(walls: WallPoints, x, case, dx: float) -> np.ndarray:
    """The length of wetted wall each wall point stands for: ``ds``, or 0
    for a point behind another mirror plane whose extent holds it (a tank's
    side ends at its floor) or with no particle ``x`` within ``1.25 dx``: a
    particle stops within dx of a wall (:func:`off_planes`) and its
    neighbours along the wall are about dx apart, so a wetted point has one
    within ``sqrt(1 + 1/4) dx``; past the last of them the wall is dry and
    ``p`` there an extrapolation (at rest, the particles dx/2 off the wall,
    the wetted wall ends 0.65 dx past the free surface, where ``p`` is
    about ``rho0 g dx/2``).  The point next to another plane also takes the
    piece of wall between it and that plane, ``ds/2 + e`` for its distance
    ``e < ds`` to it, so that the widths tile the wall up to its corners."""
    rows = point_rows(walls.sf)
    d2 = ((x[walls.sf.indices] - walls.x[rows]) ** 2).sum(1)
    nearest = np.full(len(walls.x), np.inf)
    np.minimum.at(nearest, rows, d2)
    width = np.where(nearest <= (1.25 * dx) ** 2, walls.ds, 0.0)
    for index, plane in enumerate(case.mirror_planes):
        p0, nrm = np.asarray(plane[0], float), np.asarray(plane[1], float)
        nrm = nrm / np.linalg.norm(nrm)
        r = walls.x - p0
        e = np.where(walls.plane != index, r @ nrm, np.inf)
        if plane[2] is not None:
            t = r @ np.array([-nrm[1], nrm[0]])
            e[(t < plane[2][0]) | (t > plane[2][1])] = np.inf
        width[e < -1e-9 * dx] = 0.0
        end = (width > 0.0) & (e < walls.ds)
        width[end] = 0.5 * walls.ds + np.maximum(e[end], 0.0)
    return width


def off_planes(u, x, case, reach: float) -> np.ndarray:
    """``u`` without its component into a mirror plane for the particles
    within ``reach`` of it: the pressure equation holds the walls' flux
    weakly, and not at all on its Dirichlet rows."""
    out = np.array(u)
    for plane in case.mirror_planes:
        p0, nrm = np.asarray(plane[0], float), np.asarray(plane[1], float)
        nrm = nrm / np.linalg.norm(nrm)
        un = out @ nrm
        into = ((x - p0) @ nrm < reach) & (un < 0.0)
        if plane[2] is not None:
            t = (x - p0) @ np.array([-nrm[1], nrm[0]])
            into &= (t > plane[2][0] - reach) & (t < plane[2][1] + reach)
        out[into] -= un[into, None] * nrm
    return out


def boundary(approx, case, cfg, x, vol, sf, dx: float, threshold: float,
             correction_max: float = np.inf) -> Boundary:
    """The boundary of the pressure equation at the particles ``x``
    (volumes ``vol``, nodal quadrature: ``sf`` at the particles).  A row
    whose test function needs a correction ``|xi_i| h`` above
    ``correction_max`` counts as free surface too: its support lies mostly
    outside the fluid (a thin layer, a jet, a splash), where the corrected
    operator loses its definiteness."""
    xg, vg, _ = ghosts(case, x, vol, cfg.cutoff)
    surface, normal, lam = surface_and_normal(x, vol, xg, vg, cfg, dx, threshold)
    ds = 0.25 * dx
    xw, nw, kw = wall_points(case, x, cfg.cutoff, ds)
    sfw = approx.shape_at(xw, x, vol, None, gradients=False) if len(xw) else None
    xi = correction(sf, vol, len(x), sfw, nw, ds)
    surface = surface | (np.sqrt((xi ** 2).sum(1)) * cfg.h > correction_max)
    return Boundary(surface, normal, lam, xi,
                    WallPoints(xw, nw, kw, ds, sfw) if sfw is not None else None)
