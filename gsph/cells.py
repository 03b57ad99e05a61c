"""Geometry of the initial fluid region for the quadrature variants
(gsph/quadrature.py): the grid aligned with the particle lattice, the cells
it occupies, their dual cloud of stress points (48)-(51) and the Voronoi
areas of the particles and the cloud clipped to the cells (52)-(53).

The *fluid region* of the initial configuration is the union of the square
cells of side ``dx`` (the case's spacing) centred on the particles, on a grid
aligned with the initial lattice (:func:`lattice_origin`); its area is
``n dx^2 = sum_i V_i`` for the cases' lattices (``M_i = rho_i dx^2``).
"""
from __future__ import annotations

import math

import numba
import numpy as np


def lattice_origin(x0: np.ndarray, dx: float) -> np.ndarray:
    """Origin of the square grid of spacing ``dx`` whose cell centres are
    the initial lattice points: the circular mean of the lattice phase
    ``x/dx mod 1`` per direction, minus half a cell.  For the cases'
    lattices every particle sits at the centre of a cell."""
    if len(x0) == 0:
        return np.zeros(2)
    ang = 2.0 * np.pi * (np.asarray(x0) / dx)
    phase = np.arctan2(np.sin(ang).mean(0), np.cos(ang).mean(0)) / (2.0 * np.pi)
    return dx * (phase - 0.5)


def occupied_cells(x, origin, cell) -> np.ndarray:
    """Sorted unique integer cells ``(ix, iy)`` holding at least one point."""
    c = np.floor((np.asarray(x) - origin) / cell).astype(np.int64)
    return np.unique(c, axis=0) if len(c) else np.zeros((0, 2), np.int64)


_CORNERS = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)


def dual_cloud(cells: np.ndarray, origin, dx: float):
    """The dual cloud of the fluid cells ``cells`` (48)-(51): one point per
    corner of the cells (the particle lattice staggered by (dx/2, dx/2)),
    weighing the fluid part of the corner's dual cell ``[c -+ dx/2]^2``, i.e.
    ``dx^2/4`` per adjacent fluid cell, and placed at the centroid of that
    part: interior corners stay at the corner, corners on the boundary of
    the fluid region move inside it (by dx/4 from a straight edge).  The
    midpoint rule of the dual cells clipped to the fluid region: ``sum W =``
    the area of the fluid cells, linear fields integrate exactly.  Returns
    ``(positions, areas, corners)`` (corners: the unshifted positions)."""
    corners = (cells[:, None, :] + _CORNERS[None]).reshape(-1, 2)
    # centre of the quarter of each cell next to each of its corners
    quarter = (cells[:, None, :] + 0.25 + 0.5 * _CORNERS[None]).reshape(-1, 2)
    uniq, inv, count = np.unique(corners, axis=0, return_inverse=True,
                                 return_counts=True)
    inv = inv.reshape(-1)
    centre = np.zeros((len(uniq), 2))
    np.add.at(centre, inv, quarter)
    centre /= count[:, None]
    return (origin + dx * centre, count * (0.25 * dx * dx),
            origin + dx * uniq.astype(float))


@numba.njit(cache=True)
def _clip_half_plane(px, py, n, axis, value, keep_below, ox, oy):
    """Sutherland-Hodgman: the part of polygon (px, py)[:n] with
    coordinate ``axis`` <= value (keep_below) or >= value; into (ox, oy)."""
    m = 0
    for a in range(n):
        b = (a + 1) % n
        ca = px[a] if axis == 0 else py[a]
        cb = px[b] if axis == 0 else py[b]
        ina = ca <= value if keep_below else ca >= value
        inb = cb <= value if keep_below else cb >= value
        if ina:
            ox[m] = px[a]
            oy[m] = py[a]
            m += 1
        if ina != inb:
            t = (value - ca) / (cb - ca)
            ox[m] = px[a] + t * (px[b] - px[a])
            oy[m] = py[a] + t * (py[b] - py[a])
            m += 1
    return m


@numba.njit(cache=True)
def _clipped_areas(vptr, vx, vy, mask, lo0, lo1, dx):
    """Area of each convex polygon (vertices vx, vy along CSR vptr, in any
    order) inside the union of the grid cells where ``mask`` is true (cell
    (i, j) = [lo0 + i dx, lo0 + (i+1) dx] x [lo1 + j dx, ...]), and its
    first moments (area x centroid).  Vertices are sorted counter-clockwise
    about their mean, so the signed areas are positive."""
    npoly = vptr.shape[0] - 1
    ncx, ncy = mask.shape
    out = np.zeros(npoly)
    mom = np.zeros((npoly, 2))
    for g in range(npoly):
        a = vptr[g]
        nv = vptr[g + 1] - a
        if nv < 3:
            continue
        cx = vx[a:a + nv].mean()
        cy = vy[a:a + nv].mean()
        ang = np.empty(nv)
        for k in range(nv):
            ang[k] = math.atan2(vy[a + k] - cy, vx[a + k] - cx)
        order = np.argsort(ang)
        size = nv + 8
        px = np.empty(size)
        py = np.empty(size)
        qx = np.empty(size)
        qy = np.empty(size)
        bx0 = bx1 = vx[a]
        by0 = by1 = vy[a]
        for k in range(nv):
            bx0 = min(bx0, vx[a + k])
            bx1 = max(bx1, vx[a + k])
            by0 = min(by0, vy[a + k])
            by1 = max(by1, vy[a + k])
        i0 = max(int(math.floor((bx0 - lo0) / dx)), 0)
        i1 = min(int(math.floor((bx1 - lo0) / dx)), ncx - 1)
        j0 = max(int(math.floor((by0 - lo1) / dx)), 0)
        j1 = min(int(math.floor((by1 - lo1) / dx)), ncy - 1)
        total = 0.0
        sx = 0.0
        sy = 0.0
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                if not mask[i, j]:
                    continue
                for k in range(nv):
                    px[k] = vx[a + order[k]]
                    py[k] = vy[a + order[k]]
                m = nv
                x0 = lo0 + i * dx
                y0 = lo1 + j * dx
                m = _clip_half_plane(px, py, m, 0, x0, False, qx, qy)
                m = _clip_half_plane(qx, qy, m, 0, x0 + dx, True, px, py)
                m = _clip_half_plane(px, py, m, 1, y0, False, qx, qy)
                m = _clip_half_plane(qx, qy, m, 1, y0 + dx, True, px, py)
                # shoelace area and first moments of the clipped polygon
                s = 0.0
                cxs = 0.0
                cys = 0.0
                for k in range(m):
                    kk = (k + 1) % m
                    cr = px[k] * py[kk] - px[kk] * py[k]
                    s += cr
                    cxs += (px[k] + px[kk]) * cr
                    cys += (py[k] + py[kk]) * cr
                if s != 0.0:
                    total += 0.5 * s
                    sx += cxs / 6.0
                    sy += cys / 6.0
        out[g] = total
        mom[g, 0] = sx
        mom[g, 1] = sy
    return out, mom


def voronoi_areas(points: np.ndarray, cells: np.ndarray, origin, dx: float):
    """Area and centroid of the Voronoi cell of every point
    (scipy.spatial.Voronoi) clipped to the union of the grid cells ``cells``
    (52)-(53).  A frame of auxiliary generators three cells out closes the
    cells of the hull."""
    from scipy.spatial import Voronoi

    lo = points.min(0) - 3.0 * dx
    hi = points.max(0) + 3.0 * dx
    nx = int(np.ceil((hi[0] - lo[0]) / dx)) + 1
    ny = int(np.ceil((hi[1] - lo[1]) / dx)) + 1
    fx = np.linspace(lo[0], hi[0], nx)
    fy = np.linspace(lo[1], hi[1], ny)
    frame = np.concatenate([np.column_stack([fx, np.full(nx, lo[1])]),
                            np.column_stack([fx, np.full(nx, hi[1])]),
                            np.column_stack([np.full(ny - 2, lo[0]), fy[1:-1]]),
                            np.column_stack([np.full(ny - 2, hi[0]), fy[1:-1]])])
    vor = Voronoi(np.concatenate([points, frame]), qhull_options="Qbb Qc Qz")
    regions = [vor.regions[r] for r in vor.point_region[:len(points)]]
    if any(-1 in r or not r for r in regions):
        raise RuntimeError("Voronoi diagram: an unbounded cell inside the frame")
    vptr = np.zeros(len(regions) + 1, dtype=np.int64)
    vptr[1:] = np.cumsum([len(r) for r in regions])
    vid = np.concatenate([np.asarray(r, dtype=np.int64) for r in regions])
    verts = vor.vertices[vid]
    c0 = cells.min(0)
    shape = tuple(cells.max(0) - c0 + 1)
    mask = np.zeros(shape, dtype=np.bool_)
    mask[cells[:, 0] - c0[0], cells[:, 1] - c0[1]] = True
    lo_grid = origin + dx * c0
    area, mom = _clipped_areas(vptr, np.ascontiguousarray(verts[:, 0]),
                               np.ascontiguousarray(verts[:, 1]), mask,
                               float(lo_grid[0]), float(lo_grid[1]), float(dx))
    centroid = np.where(area[:, None] > 0.0,
                        mom / np.where(area > 0.0, area, 1.0)[:, None], points)
    return area, centroid
