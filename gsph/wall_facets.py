"""Lennard-Jones walls computed from a mesh of flat facets (``-gsph_wall_model facets``).

The paper's walls are rows of particles at a spacing ``ds``, each pushing
a fluid particle within ``r0`` by (111)-(113) along its normal.  Here the
walls are the facets themselves, triangles of a closed mesh in 3D (an STL
tank, an obstacle) or segments in 2D, and each facet pushes by the sum of
(113) over a continuum of its particles, in closed form
(:mod:`gsph.facet_integrals`): the walls need no particles, the force has no
corrugation, and facets that share an edge add up exactly to their union.
The switch (112) is each facet's.

A cell list of the facets finds the facets within reach of a particle:
cells of the larger of ``r0`` and the support, each facet listed in every
cell within that reach of its plane and box, the cells kept sorted by key
(no grid over the whole domain).  Each contact's reaction lies at the
particle's nearest point of the facet (the wall loads,
:mod:`gsph.wall_loads`).  The facets do not move, have no friction and are
not periodic (:func:`check`).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .facet_integrals import segment_integral, triangle_integral
from .facets3d import closest_points as closest_on_triangles
from .output import write_facets_vtk
from .wallset import SurfaceWalls


def check(case, opts: dict) -> str | None:
    """Why the facets cannot serve this case, or None."""
    if case.wall_facets is None or not len(usable(*case.wall_facets, case.dim)[0]):
        return ("it gives no wall facets (the tanks of dam_break, lobovsky, hydrostatic, "
                "standing_wave and hydrostatic_3d, dam_break_3d and the meshes of "
                "gsph.case_api do)")
    if opts["wall_friction"] > 0.0:
        return f"-gsph_wall_friction {opts['wall_friction']:g} needs wall particles"
    if any(b is not None for b in case.periodic):
        return "periodic sides need wall particles (their images)"
    if case.wall_velocity is not None and np.any(case.wall_velocity):
        return "moving walls need wall particles"
    return None


def usable(vertices, normals, dim: int):
    """The facets with a length (2D) or an area (3D) and a normal: a
    mesh's degenerate triangles (zero normals in trimesh) push nothing."""
    v = np.asarray(vertices, dtype=float).reshape(-1, dim, dim)
    n = np.asarray(normals, dtype=float).reshape(-1, dim)
    size = np.ptp(v.reshape(-1, dim), axis=0).max() if len(v) else 0.0
    edge = v[:, 1] - v[:, 0]
    measure = (np.linalg.norm(edge, axis=1) if dim == 2 else
               np.linalg.norm(np.cross(edge, v[:, 2] - v[:, 0]), axis=1))
    keep = (np.linalg.norm(n, axis=1) > 0.0) & (measure > 1e-12 * size ** (dim - 1))
    return v[keep], n[keep]


def frames(vertices, normals):
    """Per facet its origin, unit normal into the fluid, in-plane axes and
    extent: 3D triangles (m, 3, 3) give the vertices in the axes ``(e1,
    e2 = n x e1)``, counter-clockwise (m, 3, 2); 2D segments (m, 2, 2) their
    lengths (m, 1, 1)."""
    v = np.asarray(vertices, dtype=float)
    n = np.asarray(normals, dtype=float)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    m, d = len(v), v.shape[-1]
    o = v[:, 0].copy()
    if d == 2:
        t = v[:, 1] - v[:, 0]
        L = np.linalg.norm(t, axis=1)
        e = (t / L[:, None])[:, None, :]
        return o, n, e, L.reshape(m, 1, 1)
    e1 = v[:, 1] - v[:, 0]
    e1 = e1 - (e1 * n).sum(1)[:, None] * n
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(n, e1)
    q = np.stack([np.einsum("mkc,mc->mk", v - o[:, None], e) for e in (e1, e2)], axis=2)
    area = ((q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1])
            - (q[:, 1, 1] - q[:, 0, 1]) * (q[:, 2, 0] - q[:, 0, 0]))
    cw = area < 0.0
    q[cw] = q[cw][:, [0, 2, 1]]
    return o, n, np.stack([e1, e2], axis=1), q


def _cells_near(v, n, reach, lo, cell, dims):
    """The cells (k, dim) within ``reach`` of the plane of facet ``v``
    (normal ``n``) and of its box: by columns along the normal's largest
    axis, each column's range along it where the plane passes within
    ``reach`` (a tilted facet lists its slab of cells, not its box)."""
    d = len(n)
    k = int(np.argmax(np.abs(n)))
    rest = [c for c in range(d) if c != k]
    a = np.maximum(np.floor((v.min(0) - reach - lo) / cell).astype(np.int64), 0)
    b = np.minimum(np.floor((v.max(0) + reach - lo) / cell).astype(np.int64), dims - 1)
    cols = np.stack(np.meshgrid(*[np.arange(a[c], b[c] + 1) for c in rest], indexing="ij"),
                    axis=-1).reshape(-1, d - 1)
    # the plane's height along k at each column's corners,
    # x_k = v0_k - sum_c n_c (x_c - v0_c) / n_k
    heights = []
    for corner in np.ndindex(*([2] * (d - 1))):
        xc = lo[rest] + (cols + np.array(corner)) * cell
        heights.append(v[0, k] - ((xc - v[0, rest]) * n[rest]).sum(1) / n[k])
    heights = np.array(heights)
    slack = reach / abs(n[k])
    k0 = np.maximum(np.floor((heights.min(0) - slack - lo[k]) / cell).astype(np.int64), a[k])
    k1 = np.minimum(np.floor((heights.max(0) + slack - lo[k]) / cell).astype(np.int64), b[k])
    count = np.maximum(k1 - k0 + 1, 0)
    which = np.repeat(np.arange(len(cols)), count)
    start = np.cumsum(count) - count
    out = np.empty((len(which), d), dtype=np.int64)
    out[:, rest] = cols[which]
    out[:, k] = k0[which] + (np.arange(len(which)) - start[which])
    return out


def cell_list(vertices, normals, reach: float):
    """The facets by cell: cells of side ``reach``, each facet in every cell
    that comes within ``reach`` of the facet's box and of its plane
    (:func:`_cells_near`).  Returns (origin, cell, dims, sorted cell keys,
    starts, facet indices)."""
    v = np.asarray(vertices, dtype=float)
    n = np.asarray(normals, dtype=float)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    d = v.shape[-1]
    cell = float(reach)
    lo = v.reshape(-1, d).min(0) - 2.0 * cell
    dims = np.floor((v.reshape(-1, d).max(0) + 2.0 * cell - lo) / cell).astype(np.int64) + 1
    keys, ids = [], []
    for k in range(len(v)):
        idx = _cells_near(v[k], n[k], reach, lo, cell, dims)
        key = np.ravel_multi_index(tuple(idx.T), tuple(dims))
        keys.append(key)
        ids.append(np.full(len(key), k, dtype=np.int64))
    keys, ids = np.concatenate(keys), np.concatenate(ids)
    order = np.lexsort((ids, keys))
    keys, ids = keys[order], ids[order]
    ukeys, start = np.unique(keys, return_index=True)
    return (lo, cell, dims.astype(np.int64), ukeys.astype(np.int64),
            np.append(start, len(keys)).astype(np.int64), ids)


@numba.njit(cache=True)
def _cell_of(x, lo, cell, dims, ukeys):
    """The position in ``ukeys`` of the cell of ``x``, or -1 (no facet near)."""
    d = x.shape[0]
    key = 0
    for c in range(d):
        i = int(math.floor((x[c] - lo[c]) / cell))
        if i < 0 or i >= dims[c]:
            return -1
        key = key * dims[c] + i
    p = np.searchsorted(ukeys, key)
    if p < ukeys.shape[0] and ukeys[p] == key:
        return p
    return -1


@numba.njit(cache=True)
def _foot(x, o, e, k):
    """The in-plane coordinates of the foot of ``x`` on facet ``k``'s plane
    (in 2D the second is 0)."""
    d = x.shape[0]
    u = 0.0
    w = 0.0
    for c in range(d):
        u += (x[c] - o[k, c]) * e[k, 0, c]
        if d == 3:
            w += (x[c] - o[k, c]) * e[k, 1, c]
    return u, w


@numba.njit(cache=True)
def facet_forces(xf, vf, mass, lo, cell, dims, ukeys, start, ids, o, nrm, e, ext,
                 r0, A, inv_ds, switch, contacts):
    """The forces (111)-(113) of the facets on the particles ``xf``: each
    facet within ``r0`` above which a particle approaches (112) pushes it
    along the facet's normal by ``M_j A inv_ds * int g dA`` (module doc).
    Returns ``F`` (n, d), the number of contacts and, with ``contacts``,
    the (particle, facet, magnitude) of each (else empty arrays)."""
    n = xf.shape[0]
    d = xf.shape[1]
    F = np.zeros((n, d))
    count = 0
    cap = n if contacts else 0
    cj = np.empty(cap, dtype=np.int64)
    ck = np.empty(cap, dtype=np.int64)
    cm = np.empty(cap)
    for j in range(n):
        p = _cell_of(xf[j], lo, cell, dims, ukeys)
        if p < 0:
            continue
        for s in range(start[p], start[p + 1]):
            k = ids[s]
            z = 0.0
            vn = 0.0
            for c in range(d):
                z += (xf[j, c] - o[k, c]) * nrm[k, c]
                vn += vf[j, c] * nrm[k, c]
            if z >= r0 or z <= 0.0:
                continue
            if switch and vn >= 0.0:                                      # (112)
                continue
            u, w = _foot(xf[j], o, e, k)
            if d == 3:
                I = triangle_integral(u, w, ext[k], z, r0)
            else:
                I = segment_integral(u, ext[k, 0, 0], z, r0)
            if I <= 0.0:
                continue
            mag = mass[j] * A * inv_ds * I
            for c in range(d):
                F[j, c] += mag * nrm[k, c]
            if contacts:
                if count == cap:
                    cap = 2 * cap + 16
                    cj2 = np.empty(cap, dtype=np.int64)
                    ck2 = np.empty(cap, dtype=np.int64)
                    cm2 = np.empty(cap)
                    cj2[:count] = cj[:count]
                    ck2[:count] = ck[:count]
                    cm2[:count] = cm[:count]
                    cj, ck, cm = cj2, ck2, cm2
                cj[count] = j
                ck[count] = k
                cm[count] = mag
            count += 1
    if contacts:
        return F, count, cj[:count], ck[:count], cm[:count]
    return F, count, cj[:0], ck[:0], cm[:0]


@numba.njit(cache=True)
def _inside(u, w, q, k, tol):
    """Whether the in-plane point (u, w) lies in triangle ``q[k]``
    (counter-clockwise), within ``tol``."""
    for a in range(3):
        b = (a + 1) % 3
        ex = q[k, b, 0] - q[k, a, 0]
        ey = q[k, b, 1] - q[k, a, 1]
        # the signed distance to the edge's line, inside positive
        if (ex * (w - q[k, a, 1]) - ey * (u - q[k, a, 0])) < -tol * math.sqrt(ex * ex + ey * ey):
            return False
    return True


@numba.njit(cache=True)
def nearest_facets(xf, lo, cell, dims, ukeys, start, ids, o, nrm, e, ext, reach, tol):
    """Per particle the nearest facet closer than ``reach`` above which it
    stands (its foot on the facet), or -1."""
    n = xf.shape[0]
    d = xf.shape[1]
    out = np.full(n, -1, dtype=np.int64)
    for j in range(n):
        p = _cell_of(xf[j], lo, cell, dims, ukeys)
        if p < 0:
            continue
        best = reach
        for s in range(start[p], start[p + 1]):
            k = ids[s]
            z = 0.0
            for c in range(d):
                z += (xf[j, c] - o[k, c]) * nrm[k, c]
            if z <= 0.0 or z >= best:
                continue
            u, w = _foot(xf[j], o, e, k)
            if d == 3:
                ok = _inside(u, w, ext, k, tol)
            else:
                ok = -tol <= u <= ext[k, 0, 0] + tol
            if ok:
                best = z
                out[j] = k
    return out


def closest_points(x, vertices):
    """The point of each facet ``vertices[k]`` nearest to ``x[k]`` (rows
    paired): a segment's clamped foot in 2D, a triangle's (Ericson 2005,
    5.1.5) in 3D."""
    x, v = np.asarray(x, float), np.asarray(vertices, float)
    if x.shape[1] == 2:
        a, b = v[:, 0], v[:, 1]
        t = np.clip(((x - a) * (b - a)).sum(1) / ((b - a) ** 2).sum(1), 0.0, 1.0)
        return a + t[:, None] * (b - a)
    return closest_on_triangles(np.ascontiguousarray(x), np.ascontiguousarray(v))


class FacetWalls(SurfaceWalls):
    """Walls that are facets (:class:`gsph.wallset.SurfaceWalls`)."""

    model = "facets"              # -gsph_wall_model (summary.json, the walls' file)

    def __init__(self, case, cfg, opts: dict):
        super().__init__(case, cfg, opts)
        d = self.dim
        verts, normals = usable(*case.wall_facets, d)
        self.vertices = np.ascontiguousarray(verts)
        self.o, self.nrm, self.e, self.ext = (np.ascontiguousarray(a) for a in
                                              frames(self.vertices, normals))
        self.reach = max(cfg.r0, cfg.cutoff)
        self.grid = cell_list(self.vertices, self.nrm, self.reach)
        self.inv_ds = 1.0 / self.ds ** (d - 1)
        #: no planes of their own: the loads take the case's (gsph.sensors)
        self.planes: list = []
        self.centroids = self.vertices.mean(axis=1)

    def _forces(self, x, v, mass, contacts: bool):
        return facet_forces(np.ascontiguousarray(x, dtype=float),
                            np.ascontiguousarray(v, dtype=float),
                            np.ascontiguousarray(mass, dtype=float), *self.grid,
                            self.o, self.nrm, self.e, self.ext, self.r0, self.A,
                            self.inv_ds, self.switch, contacts)

    def _pushes(self, x, v, mass):
        return self._forces(x, v, mass, False)[:2]

    def nearest_within(self, x, reach: float):
        """The facets' normals and, per point of ``x``, the nearest facet
        closer than ``reach`` above which it stands (-1: none)."""
        idx = nearest_facets(np.ascontiguousarray(x, dtype=float), *self.grid, self.o,
                             self.nrm, self.e, self.ext, min(reach, self.reach),
                             1e-9 * self.reach)
        return self.nrm, idx

    def contact_loads(self, x, vmove, mass):
        """The contacts' loads on the fluid: the particles' nearest points
        of their facets, the forces and the facets' indices."""
        _, _, j, k, mag = self._forces(x, vmove, mass, True)
        foot = closest_points(np.asarray(x)[j], self.vertices[k])
        return foot, mag[:, None] * self.nrm[k], k

    def vtk(self, path: str) -> None:
        """The facets for ParaView (:func:`gsph.output.write_facets_vtk`)."""
        write_facets_vtk(path, self.vertices)
