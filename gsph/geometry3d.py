"""Fluid regions and walls in 3D from closed triangle meshes (STL files).

Built on trimesh: it reads STL (and the other mesh formats), merges the
triangles' shared vertices and tells whether a mesh is closed
(watertight) and consistently wound.  Which lattice points lie inside a
mesh is decided here by its winding number (the solid angles of its
triangles summed), vectorised over the points, so no spatial index
package is needed; the wall particles are sampled on the triangles.
"""
from __future__ import annotations

import os

import numpy as np
import trimesh

from .case import GeometryError

#: a domain larger than this (m) is likely in the wrong unit (mm for m)
LARGE_DOMAIN = 100.0


def load(mesh, what: str) -> trimesh.Trimesh:
    """A closed, consistently wound triangle mesh, oriented outwards, from
    a file name (STL, ...) or a :class:`trimesh.Trimesh`; refused in one
    line where it is unreadable, empty or open."""
    if not isinstance(mesh, trimesh.Trimesh):
        path = os.fspath(mesh)
        if not os.path.isfile(path):
            raise GeometryError(f"{what} {path!r}: no such file")
        try:
            mesh = trimesh.load_mesh(path)
        except Exception as exc:      # noqa: BLE001 - any reader's error, one line
            raise GeometryError(f"{what} {path!r}: not a triangle mesh "
                                f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
        if not isinstance(mesh, trimesh.Trimesh):
            raise GeometryError(f"{what} {path!r}: not one triangle mesh")
        what = f"{what} {path!r}"
    if not len(mesh.faces):
        raise GeometryError(f"{what}: has no triangles")
    if not mesh.is_watertight:
        edges = trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)
        raise GeometryError(f"{what}: an open mesh ({len(edges)} edges on one triangle "
                            f"only): a fluid region or tank must be closed")
    if not mesh.is_winding_consistent:
        raise GeometryError(f"{what}: its triangles are not wound consistently")
    if mesh.volume < 0.0:
        mesh = mesh.copy()
        mesh.invert()
    return mesh


def winding_number(mesh: trimesh.Trimesh, points, chunk: int = 2048) -> np.ndarray:
    """The winding number of a closed mesh about each point (1 inside, 0
    outside): the triangles' solid angles (Van Oosterom and Strackee 1983)
    over 4 pi."""
    tri = np.asarray(mesh.triangles, dtype=float)
    pts = np.asarray(points, dtype=float)
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        r = tri[None, :, :, :] - pts[s:s + chunk, None, None, :]      # (n, m, 3, 3)
        a, b, c = r[:, :, 0], r[:, :, 1], r[:, :, 2]
        la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
        num = np.einsum("nmk,nmk->nm", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("nmk,nmk->nm", a, b) * lc
               + np.einsum("nmk,nmk->nm", b, c) * la + np.einsum("nmk,nmk->nm", c, a) * lb)
        out[s:s + chunk] = 2.0 * np.arctan2(num, den).sum(1) / (4.0 * np.pi)
    return out


def _in_triangle(tri, spacing: float) -> np.ndarray:
    """A square grid of ``spacing`` in the triangle's plane, along its
    longest edge, the points strictly inside it."""
    a, b, c = tri
    edges = [(a, b, c), (b, c, a), (c, a, b)]
    p, q, r = max(edges, key=lambda e: np.linalg.norm(e[1] - e[0]))
    e1 = (q - p) / np.linalg.norm(q - p)
    h = (r - p) - ((r - p) @ e1) * e1
    if np.linalg.norm(h) <= 0.0:
        return np.zeros((0, 3))
    e2 = h / np.linalg.norm(h)
    n1 = int(np.linalg.norm(q - p) / spacing) + 1
    n2 = int(np.linalg.norm(h) / spacing) + 1
    i, j = np.meshgrid(np.arange(1, n1), np.arange(1, n2), indexing="ij")
    pts = p + (i.ravel() * spacing)[:, None] * e1 + (j.ravel() * spacing)[:, None] * e2
    # barycentric coordinates in the plane (p, q, r)
    m = np.column_stack([(q - p), (r - p)])
    lam, *_ = np.linalg.lstsq(m, (pts - p).T, rcond=None)
    inside = (lam[0] > 1e-9) & (lam[1] > 1e-9) & (lam.sum(0) < 1.0 - 1e-9)
    return pts[inside]


def wall_particles(mesh: trimesh.Trimesh, spacing: float):
    """Lennard-Jones wall particles (113) on a closed mesh, about
    ``spacing`` apart: along every edge, and inside every triangle on a
    square grid in its plane, with unit normals into the mesh (the fluid
    inside a tank; on an edge or a vertex the mean of its triangles').
    Returns (positions, normals)."""
    xs, ns = [], []
    tris, normals = np.asarray(mesh.triangles), np.asarray(mesh.face_normals)
    for tri, nrm in zip(tris, normals):
        inner = _in_triangle(tri, spacing)
        xs.append(inner)
        ns.append(np.repeat(-nrm[None, :], len(inner), axis=0))
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            k = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
            t = np.arange(k + 1) / k
            xs.append(a + t[:, None] * (b - a))
            ns.append(np.repeat(-nrm[None, :], k + 1, axis=0))
    x, nn = np.concatenate(xs), np.concatenate(ns)
    # a point on an edge or vertex once, its normal the mean of its triangles'
    _, first, inv = np.unique(np.round(x / (1e-6 * spacing)), axis=0, return_index=True,
                              return_inverse=True)
    total = np.zeros((len(first), 3))
    np.add.at(total, inv.ravel(), nn)
    total /= np.linalg.norm(total, axis=1)[:, None]
    order = np.argsort(first)
    return x[first[order]], total[order]


def facets(mesh: trimesh.Trimesh, inward: bool):
    """The mesh's triangles (m, 3, 3) and their unit normals (m, 3) into
    the mesh (a tank holding the fluid, ``inward``) or out of it (an
    obstacle in the fluid), for the Lennard-Jones facets (gsph.wall_facets)."""
    nrm = np.asarray(mesh.face_normals, dtype=float)
    return np.array(mesh.triangles, dtype=float), (-nrm if inward else nrm)


def fill(mesh: trimesh.Trimesh, dx: float, gap: float, level: float, walls) -> np.ndarray:
    """The cubic lattice of spacing dx inside the closed mesh, up to the
    still-water height ``level`` (z), ``gap`` or more from every wall
    particle ``walls``; its first layer ``gap`` above the mesh's lowest
    point and its first columns ``gap`` in from its x and y extents."""
    from scipy.spatial import cKDTree
    lo, hi = mesh.bounds
    o = lo + gap
    top = min(level, hi[2])
    axes = [o[k] + dx * np.arange(int(np.floor(((top if k == 2 else hi[k]) - o[k]) / dx)) + 1)
            for k in range(3)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    x = x[x[:, 2] < top]
    x = x[winding_number(mesh, x) > 0.5]
    if len(walls):
        d, _ = cKDTree(walls).query(x)
        x = x[d >= gap * (1.0 - 1e-9)]
    if not len(x):
        raise GeometryError(f"the tank holds no particle at dx = {dx:.4g} m below "
                            f"z = {level:.4g} m")
    return x


def large_domain_warning(mesh: trimesh.Trimesh) -> str | None:
    """A line warning of a mesh larger than :data:`LARGE_DOMAIN`, or None."""
    size = float(np.max(mesh.extents))
    if size > LARGE_DOMAIN:
        return (f"the mesh spans {size:.4g} m (over {LARGE_DOMAIN:g} m): are its "
                f"coordinates in metres?")
    return None
