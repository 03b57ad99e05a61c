"""Boundary (wall) particles: rows of points spaced a fraction (paper: one
third) of the fluid spacing, each with a unit normal pointing into the fluid
(method.md section 7).  They are not part of the fluid calculation."""
from __future__ import annotations

import numpy as np


def wall_polyline(points, spacing: float, normals_side: float = 1.0):
    """Wall particles along a polyline ``points`` (k x 2).

    Normals are the segment normals rotated +90 degrees from the segment
    direction times ``normals_side`` (so a polyline walked with the fluid on
    its left has ``normals_side=1``); interior vertices get the normalised
    mean of the two adjacent normals.  Returns (positions, normals)."""
    pts = np.asarray(points, dtype=float)
    xs, ns = [], []
    seg_normals = []
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        L = np.linalg.norm(d)
        t = d / L
        nrm = normals_side * np.array([-t[1], t[0]])
        seg_normals.append(nrm)
        m = max(1, int(round(L / spacing)))
        s = np.arange(m) / m             # excludes the segment end
        xs.append(a + s[:, None] * d)
        ns.append(np.repeat(nrm[None, :], m, axis=0))
    for i in range(1, len(seg_normals)):   # vertices between segments
        nv = seg_normals[i - 1] + seg_normals[i]
        nv /= np.linalg.norm(nv)
        ns[i][0] = nv
    # last vertex
    xs.append(pts[-1][None, :])
    ns.append(seg_normals[-1][None, :])
    return np.concatenate(xs), np.concatenate(ns)


def tank(length: float, height: float, spacing: float):
    """Open-top rectangular tank: left wall x=0, bottom y=0, right wall
    x=length, each up to ``height``; normals point inwards."""
    return wall_polyline([(0.0, height), (0.0, 0.0), (length, 0.0),
                          (length, height)], spacing, normals_side=1.0)


def tank_mirror_nodes(length: float, height: float, dx: float, inset: float,
                      reach: float):
    """Boundary nodes beyond the three walls of :func:`tank`: a lattice of
    spacing dx continuing the fluid's, behind the *integration boundary* of
    the fluid (the edge of the particles' cells, ``inset`` inside each wall),
    ``reach`` deep plus one row; with their mirror points (the reflection
    across that boundary; through its corner for the corner nodes) and their
    wall normals (two for corner nodes, else one and a zero).  Returns
    (nodes, mirrors, normals (n x 2 x 2))."""
    rows = int(np.ceil(reach / dx)) + 1
    depth = dx * (np.arange(rows) + 0.5)          # behind the boundary line
    lo, hi = inset, length - inset                # boundary lines x = lo, hi; y = lo
    along_x = np.arange(lo + 0.5 * dx, hi - 0.5 * dx + 1e-9 * dx, dx)
    along_y = np.arange(lo + 0.5 * dx, height + 1e-9 * dx, dx)
    nodes, mirrors, normals = [], [], []
    zero = np.zeros(2)

    def add(pts, mir, n1, n2=zero):
        nodes.append(pts)
        mirrors.append(mir)
        normals.append(np.repeat(np.stack([n1, n2])[None], len(pts), axis=0))

    X, D = np.meshgrid(along_x, depth, indexing="ij")
    b = np.column_stack([X.ravel(), lo - D.ravel()])                  # bottom
    add(b, np.column_stack([b[:, 0], 2 * lo - b[:, 1]]), np.array([0.0, 1.0]))
    Y, D = np.meshgrid(along_y, depth, indexing="ij")
    lft = np.column_stack([lo - D.ravel(), Y.ravel()])                # left
    add(lft, np.column_stack([2 * lo - lft[:, 0], lft[:, 1]]), np.array([1.0, 0.0]))
    rgt = np.column_stack([hi + D.ravel(), Y.ravel()])                # right
    add(rgt, np.column_stack([2 * hi - rgt[:, 0], rgt[:, 1]]), np.array([-1.0, 0.0]))
    D1, D2 = np.meshgrid(depth, depth, indexing="ij")
    cl = np.column_stack([lo - D1.ravel(), lo - D2.ravel()])          # corners
    add(cl, 2 * lo - cl, np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    cr = np.column_stack([hi + D1.ravel(), lo - D2.ravel()])
    add(cr, np.column_stack([2 * hi - cr[:, 0], 2 * lo - cr[:, 1]]),
        np.array([-1.0, 0.0]), np.array([0.0, 1.0]))
    return np.concatenate(nodes), np.concatenate(mirrors), np.concatenate(normals)


def tank_mirror_planes(length: float, height: float, inset: float) -> list:
    """The mirror lines of :func:`tank_mirror_nodes` (left, bottom, right:
    the fluid's integration boundary ``inset`` inside each wall) as
    (point, normal into the fluid, extent along the tangent); the corners
    are the pairs (0, 1) and (2, 1)."""
    return [((inset, 0.0), (1.0, 0.0), (0.0, height)),
            ((0.0, inset), (0.0, 1.0), (-length, 0.0)),
            ((length - inset, 0.0), (-1.0, 0.0), (-height, 0.0))]


def tank_boundary_nodes(length: float, height: float, dx: float, gap: float,
                        hdx: float) -> dict:
    """Everything a tank case hands to :class:`gsph.case.CaseSetup` for
    ``-gsph_wall_nodes``: the boundary nodes and mirror points of
    :func:`tank_mirror_nodes`, their normals, the mirror lines of
    :func:`tank_mirror_planes` and their corners, for fluid whose first
    particles sit ``gap`` from the walls (the integration boundary is then
    ``gap - dx/2`` inside each wall) and a kernel support of ``2 hdx dx``."""
    inset = gap - 0.5 * dx
    nodes, mirrors, normals = tank_mirror_nodes(length, height, dx, inset, 2.0 * hdx * dx)
    return {"fixed_position": nodes, "fixed_mirror": mirrors, "fixed_normals": normals,
            "mirror_planes": tank_mirror_planes(length, height, inset),
            "mirror_corners": [(0, 1), (2, 1)]}
