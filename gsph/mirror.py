"""Reflections across the mirror lines and planes of boundary nodes.

A case's mirror planes are ``(point, normal into the fluid, extent along the
plane[, velocity along itself])``; its corners are tuples of the planes
(two or three, orthogonal) that meet at an edge or corner.  The particles
near them are reflected for the boundary nodes' ghosts and for the mirror
quadrature of :mod:`gsph.boundary`.
"""
from __future__ import annotations

import numpy as np


def groups(planes, corners, x, reach: float, keep=None, weights=None) -> list:
    """The particles within ``reach`` of each plane, and of every edge or
    corner, as (rows, planes) pairs: each group is reflected across its
    planes in turn.  A plane's extent bounds it along the tangent
    ``(-n_y, n_x)`` in 2D, along the two coordinates other than its
    normal's largest component in 3D (:func:`along`).  ``keep(g, chains)``,
    given, weighs the reflections ``g`` of all groups, stacked, whose
    ``(chain, count)`` pairs ``chains`` lists in order (walls of any angle:
    each point behind them mirrored once, :meth:`gsph.facets.Facets.keep`);
    those of weight 0 are left out, the others' weights appended to the
    list ``weights`` (one array a group).  A rule with a ``groups(x, reach,
    weights)`` method of its own (:meth:`gsph.facets3d.MeshFacets.groups`)
    gives the same groups itself."""
    fast = getattr(keep, "groups", None)      # a rule that groups in one pass of its own
    if fast is not None:
        return fast(x, reach, weights)
    near = []
    for plane in planes:
        p0, nrm, ext = plane[:3]
        p0, nrm = np.asarray(p0, float), np.asarray(nrm, float)
        dk = (x - p0) @ nrm
        m = (dk < reach) & (dk > -reach)
        if ext is not None:
            for t, (t0, t1) in zip(along(x - p0, nrm), extents(ext, x.shape[1])):
                m &= (t > t0 - reach) & (t < t1 + reach)
        near.append(m)
    out = [(np.where(m)[0], (k,)) for k, m in enumerate(near)]
    for corner in corners:
        m = near[corner[0]]
        for k in corner[1:]:
            m = m & near[k]
        out.append((np.where(m)[0], tuple(corner)))
    if keep is not None:
        w_all = np.asarray(keep(reflect_points(planes, out, x),
                                [(chain, len(idx)) for idx, chain in out]), dtype=float)
        kept, at = [], 0
        for idx, chain in out:
            w = w_all[at:at + len(idx)]
            at += len(idx)
            kept.append((idx[w > 0.0], chain))
            if weights is not None:
                weights.append(w[w > 0.0])
        out = kept
    return out


def reflect_points(planes, groups_, x) -> np.ndarray:
    """The rows of each group reflected across its planes in turn (the
    distance to each orthogonal plane is the point's own)."""
    out = []
    for idx, chain in groups_:
        x0 = np.asarray(x[idx], dtype=float)
        g = x0
        for k in chain:
            p0, nrm = (np.asarray(c, float) for c in planes[k][:2])
            g = g - 2.0 * ((x0 - p0) @ nrm)[:, None] * nrm
        out.append(g)
    return _stacked(out, x.shape[1])


def reflect_velocities(planes, plane_v, mode: str, groups_, v) -> np.ndarray:
    """Velocity parameters at the rows of each group reflected across its
    planes: free slip, the normal component reversed per plane; no slip,
    ``2 v_w - v`` per plane (``v_w`` the plane's velocity, 0 if none): odd
    behind one wall at rest, even behind an edge.  Across a moving wall
    first, so that the walls at rest next to it stay impermeable up to it
    (the cavity's lid corners: ``v - 2 v_w``, as its fixed rows have)."""
    def at_rest(k):
        return plane_v[k] is None or not np.any(plane_v[k])

    out = []
    for idx, chain in groups_:
        g = np.asarray(v[idx], dtype=float)
        for k in sorted(chain, key=at_rest):
            if mode == "freeslip":
                nrm = np.asarray(planes[k][1], float)
                g = g - 2.0 * (g @ nrm)[:, None] * nrm
            elif plane_v[k] is not None:
                g = 2.0 * plane_v[k] - g
            else:
                g = -g
        out.append(g)
    return _stacked(out, v.shape[1])


def _stacked(parts, d: int) -> np.ndarray:
    return np.ascontiguousarray(np.concatenate(parts)) if parts else np.zeros((0, d))


def along(r, nrm):
    """The coordinates of ``r`` (points relative to a plane's point) along
    the plane: ``r.(-n_y, n_x)`` in 2D; in 3D the two coordinates other
    than the normal's largest component, in order (a plane of normal x:
    y and z; of normal z: x and y)."""
    if len(nrm) == 2:
        return [r @ np.array([-nrm[1], nrm[0]])]
    k = int(np.argmax(np.abs(nrm)))
    return [r[:, j] for j in range(3) if j != k]


def extents(ext, d: int):
    """A plane's extent as a list of (t0, t1) ranges: one in 2D, two in 3D."""
    return [ext] if d == 2 else list(ext)
