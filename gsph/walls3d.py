"""Boundary (wall) particles of 3D cases: the faces of a box on a lattice.

The 2D walls (:mod:`gsph.walls`) are rows of points a fraction (paper:
one third) of the fluid spacing apart along polylines.  In 3D the same
spacing holds in both directions of each face: the points of a lattice of
the box's surface, each face's ``round(extent / spacing)`` intervals
(method.md section 7).  A point's normal is the normalised sum of the
inward normals of the faces it lies on, so edge and corner points push
along the bisector, as the 2D polyline's vertices do.

:func:`box_tank_boundary_nodes` is :func:`gsph.walls.tank_boundary_nodes`
for the box: the boundary nodes behind its five walls, their mirror
points, the mirror planes and the edges and corners where two or three of
them meet (:mod:`gsph.boundary`).
"""
from __future__ import annotations

import numpy as np


def _divisions(extent: float, spacing: float) -> int:
    return max(1, int(round(extent / spacing)))


def box_tank(length: float, width: float, height: float, spacing: float):
    """Open-top box ``[0, length] x [0, width] x [0, height]``: the bottom
    ``z = 0`` and the four side walls up to ``height``, normals into the
    box.  Returns (positions (n, 3), normals (n, 3))."""
    m = [_divisions(e, spacing) for e in (length, width, height)]
    axes = [np.linspace(0.0, e, k + 1) for e, k in zip((length, width, height), m)]
    # the surface's lattice points only (the box's whole lattice is
    # (m+1)^3 points: 11 million at 100k fluid particles): the bottom
    # plane, then the ring of the side walls at each height above it
    I, J = (a.ravel() for a in np.meshgrid(np.arange(m[0] + 1), np.arange(m[1] + 1),
                                            indexing="ij"))
    ring = (I == 0) | (I == m[0]) | (J == 0) | (J == m[1])
    up = np.arange(1, m[2] + 1)
    I = np.concatenate([I, np.tile(I[ring], len(up))])
    J = np.concatenate([J, np.tile(J[ring], len(up))])
    K = np.concatenate([np.zeros((m[0] + 1) * (m[1] + 1), dtype=int),
                        np.repeat(up, int(ring.sum()))])
    n = np.column_stack([(I == 0).astype(float) - (I == m[0]),
                         (J == 0).astype(float) - (J == m[1]), (K == 0).astype(float)])
    x = np.column_stack([axes[0][I], axes[1][J], axes[2][K]])
    return x, n / np.linalg.norm(n, axis=1)[:, None]


def box_tank_planes(length: float, width: float, height: float) -> list:
    """The five walls of :func:`box_tank` as planes (gsph.wall_planes):
    (point, normal into the box, the ranges of the two other coordinates)."""
    L, W, H = length, width, height
    return [((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), ((0.0, W), (0.0, H))),
            ((L, 0.0, 0.0), (-1.0, 0.0, 0.0), ((0.0, W), (0.0, H))),
            ((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), ((0.0, L), (0.0, H))),
            ((0.0, W, 0.0), (0.0, -1.0, 0.0), ((0.0, L), (0.0, H))),
            ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), ((0.0, L), (0.0, W)))]


def box_tank_facets(length: float, width: float, height: float):
    """The five walls of :func:`box_tank` as triangles (gsph.wall_facets):
    (vertices (10, 3, 3), normals into the box (10, 3)), two per wall."""
    from .wall_planes import triangles
    planes = box_tank_planes(length, width, height)
    return triangles(planes), np.repeat([p[1] for p in planes], 2, axis=0).astype(float)


def wall_model(opts: dict, default: str) -> str:
    """``-gsph_wall_model``, or with ``case`` the case's ``default``."""
    return default if opts["wall_model"] == "case" else opts["wall_model"]


def box_tank_wall_count(opts: dict, length: float, width: float, height: float,
                        spacing: float, default: str) -> int:
    """The wall particles of :func:`box_tank_walls`, without building them."""
    return (box_tank_count(length, width, height, spacing)
            if wall_model(opts, default) == "particles" else 0)


def box_tank_walls(opts: dict, length: float, width: float, height: float,
                   spacing: float, default: str) -> dict:
    """The walls a box tank case hands to :class:`gsph.case.CaseSetup`:
    its planes, and its wall particles (:func:`box_tank`) unless
    :func:`wall_model` is ``planes`` or ``facets``; ``opts["wall_model"]``
    is set to the model used."""
    model = opts["wall_model"] = wall_model(opts, default)
    out = {"wall_planes": box_tank_planes(length, width, height),
           "wall_facets": box_tank_facets(length, width, height)}
    if model == "particles":
        out["wall_position"], out["wall_normal"] = box_tank(length, width, height, spacing)
    else:
        out["wall_position"], out["wall_normal"] = np.zeros((0, 3)), np.zeros((0, 3))
    return out


def box_tank_count(length: float, width: float, height: float, spacing: float) -> int:
    """The number of points of :func:`box_tank`, without building them."""
    a, b, c = (_divisions(e, spacing) for e in (length, width, height))
    total = (a + 1) * (b + 1) * (c + 1)
    interior = max(0, a - 1) * max(0, b - 1) * c      # off every face (the top is open)
    return total - interior


def _node_axes(length, width, height, dx, inset, reach):
    """Per coordinate the node rows of :func:`box_tank_mirror_nodes`:
    ``along`` the fluid's lattice continued (up to ``height`` in z), and
    the depths behind the boundary planes."""
    rows = int(np.ceil(reach / dx)) + 1
    depth = dx * (np.arange(rows) + 0.5)
    eps = 1e-9 * dx
    along = [np.arange(inset + 0.5 * dx, e - inset - 0.5 * dx + eps, dx)
             for e in (length, width)]
    along.append(np.arange(inset + 0.5 * dx, height + eps, dx))
    return along, depth


def box_tank_mirror_nodes(length: float, width: float, height: float, dx: float,
                          inset: float, reach: float):
    """Boundary nodes beyond the five walls of :func:`box_tank`: a lattice
    of spacing ``dx`` continuing the fluid's behind the *integration
    boundary* (the planes ``inset`` inside each wall), ``reach`` deep plus
    one row, behind the faces, the eight edges and the four bottom corners;
    with their mirror points (the reflection across each plane a node is
    behind) and those planes' normals into the fluid (x wall, y wall,
    bottom, in that order; zero rows after them).  Returns (nodes, mirrors,
    normals (n, 3, 3))."""
    along, depth = _node_axes(length, width, height, dx, inset, reach)
    lo = np.array([inset, inset, inset])
    hi = np.array([length - inset, width - inset, np.inf])
    # per coordinate: (the node coordinates, the plane behind them or None, normal sign)
    choices = [[(along[k], None, 0.0), (lo[k] - depth, lo[k], 1.0)] for k in range(3)]
    choices[0].append((hi[0] + depth, hi[0], -1.0))
    choices[1].append((hi[1] + depth, hi[1], -1.0))
    nodes, mirrors, normals = [], [], []
    for cx in choices[0]:
        for cy in choices[1]:
            for cz in choices[2]:
                sel = (cx, cy, cz)
                behind = [k for k in range(3) if sel[k][1] is not None]
                if not behind:
                    continue                  # the fluid's own block
                X, Y, Z = np.meshgrid(cx[0], cy[0], cz[0], indexing="ij")
                pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
                mir = pts.copy()
                nrm = np.zeros((len(pts), 3, 3))
                for slot, k in enumerate(behind):
                    mir[:, k] = 2.0 * sel[k][1] - pts[:, k]
                    nrm[:, slot, k] = sel[k][2]
                nodes.append(pts)
                mirrors.append(mir)
                normals.append(nrm)
    return np.concatenate(nodes), np.concatenate(mirrors), np.concatenate(normals)


def box_tank_mirror_planes(length: float, width: float, height: float,
                           inset: float) -> tuple[list, list]:
    """The mirror planes of :func:`box_tank_mirror_nodes` (x = inset,
    x = length - inset, y = inset, y = width - inset, z = inset) as (point,
    normal into the fluid, extent: the (t0, t1) ranges of the two other
    coordinates, in order, over the wall), and the edges (pairs) and
    corners (triples) where they meet."""
    L, W, a = length, width, inset
    planes = [((a, 0.0, 0.0), (1.0, 0.0, 0.0), ((0.0, W), (0.0, height))),
              ((L - a, 0.0, 0.0), (-1.0, 0.0, 0.0), ((0.0, W), (0.0, height))),
              ((0.0, a, 0.0), (0.0, 1.0, 0.0), ((0.0, L), (0.0, height))),
              ((0.0, W - a, 0.0), (0.0, -1.0, 0.0), ((0.0, L), (0.0, height))),
              ((0.0, 0.0, a), (0.0, 0.0, 1.0), ((0.0, L), (0.0, W)))]
    corners = ([(i, j) for i in (0, 1) for j in (2, 3)]          # vertical edges
               + [(i, 4) for i in range(4)]                     # bottom edges
               + [(i, j, 4) for i in (0, 1) for j in (2, 3)])   # bottom corners
    return planes, corners


def box_tank_boundary_nodes(length: float, width: float, height: float, dx: float,
                            gap: float, hdx: float) -> dict:
    """Everything a box tank case hands to :class:`gsph.case.CaseSetup` for
    ``-gsph_wall_nodes``, as :func:`gsph.walls.tank_boundary_nodes`: the
    nodes, mirror points and normals of :func:`box_tank_mirror_nodes` and
    the planes, edges and corners of :func:`box_tank_mirror_planes`, for
    fluid whose first particles sit ``gap`` from the walls (the
    integration boundary ``gap - dx/2`` inside them) and a kernel support
    of ``2 hdx dx``."""
    inset = gap - 0.5 * dx
    nodes, mirrors, normals = box_tank_mirror_nodes(length, width, height, dx, inset,
                                                    2.0 * hdx * dx)
    planes, corners = box_tank_mirror_planes(length, width, height, inset)
    return {"fixed_position": nodes, "fixed_mirror": mirrors, "fixed_normals": normals,
            "mirror_planes": planes, "mirror_corners": corners}


def box_tank_nodes_count(length: float, width: float, height: float, dx: float,
                         gap: float, hdx: float) -> int:
    """The number of nodes of :func:`box_tank_boundary_nodes`, without
    building them."""
    along, depth = _node_axes(length, width, height, dx, gap - 0.5 * dx, 2.0 * hdx * dx)
    (a, b, c), r = (len(t) for t in along), len(depth)
    return (a + 2 * r) * (b + 2 * r) * (c + r) - a * b * c


def lattice3(lo, hi, dx):
    """Cubic lattice of spacing ``dx`` filling the box ``lo``-``hi``, points
    half a spacing from its faces."""
    axes = []
    for a, b in zip(lo, hi):
        k = max(1, int(round((b - a) / dx)))
        axes.append(a + (np.arange(k) + 0.5) * dx)
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def lattice3_count(lo, hi, dx) -> int:
    """The number of points of :func:`lattice3`."""
    n = 1
    for a, b in zip(lo, hi):
        n *= max(1, int(round((b - a) / dx)))
    return n
