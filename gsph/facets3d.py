"""Mirror facets of 3D walls made of flat faces (a closed triangle mesh,
its coplanar neighbouring triangles merged into one facet), for the
boundary nodes (ghosts) of :mod:`gsph.boundary`: the 3D form of
:mod:`gsph.facets`.

Each facet's plane is moved into the fluid to the edge of the particles'
cells (the nearest particle's distance less half the spacing of the
lattice's planes parallel to it, 0 where those planes are dense).  The
tank is convex at every edge the ghosts serve, so a point behind the walls
is mirrored once (:meth:`MeshFacets.keep`):

- behind both planes of an edge where two facets meet at 90 degrees in
  the fluid (a tank's foot), through both (the edge's pair), as the box
  tanks of :mod:`gsph.walls3d` have (behind three such facets, a box's
  corner, through all three); of two such chains (a vertex), the one the
  point lies deeper behind in all;
- elsewhere across the plane it lies deepest behind: next to an edge that
  gives the fluid 120 degrees or more, the two facets' reflections split
  where the point lies as deep behind both (the edge's bisector; the
  reflection across either facet reaches it).  Other edges, and concave
  ones (over 180 degrees), are refused (:attr:`MeshFacets.unsupported`).

A facet no particle comes near (a tank's lid above the water) mirrors
nothing.
"""
from __future__ import annotations

import itertools

import numba
import numpy as np

#: edges where the fluid's angle is at least this are served by single reflections
MIN_EDGE = 2.0 * np.pi / 3.0


def lattice_plane_spacing(normal, dx: float) -> float:
    """The spacing of the cubic lattice's point planes parallel to a facet
    of unit ``normal``: dx / |(p, q, r)| for a normal along the small
    integers (p, q, r), 0 where the planes are dense."""
    a = np.abs(np.asarray(normal, dtype=float))
    for p, q, r in itertools.product(range(5), repeat=3):
        if (p, q, r) == (0, 0, 0) or np.gcd.reduce([p, q, r]) != 1:
            continue
        v = np.array([p, q, r]) / np.sqrt(p * p + q * q + r * r)
        if np.all(np.abs(a - v) < 1e-9):
            return dx / np.sqrt(p * p + q * q + r * r)
    return 0.0


@numba.njit(cache=True)
def closest_on_triangle(px, py, pz, t):
    """The point of the triangle ``t`` (3 x 3) nearest to (px, py, pz),
    relative to its first vertex (Ericson 2005, 5.1.5)."""
    ax, ay, az = t[0, 0], t[0, 1], t[0, 2]
    abx, aby, abz = t[1, 0] - ax, t[1, 1] - ay, t[1, 2] - az
    acx, acy, acz = t[2, 0] - ax, t[2, 1] - ay, t[2, 2] - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return 0.0, 0.0, 0.0
    bpx, bpy, bpz = apx - abx, apy - aby, apz - abz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return abx, aby, abz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        s = d1 / (d1 - d3)
        qx, qy, qz = s * abx, s * aby, s * abz
    else:
        cpx, cpy, cpz = apx - acx, apy - acy, apz - acz
        d5 = abx * cpx + aby * cpy + abz * cpz
        d6 = acx * cpx + acy * cpy + acz * cpz
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = acx, acy, acz
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            s = d2 / (d2 - d6)
            qx, qy, qz = s * acx, s * acy, s * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx = abx + s * (acx - abx)
            qy = aby + s * (acy - aby)
            qz = abz + s * (acz - abz)
        else:
            den = 1.0 / (va + vb + vc)
            v, w = vb * den, vc * den
            qx = abx * v + acx * w
            qy = aby * v + acy * w
            qz = abz * v + acz * w
    return qx, qy, qz


@numba.njit(cache=True)
def closest_points(x, tri):
    """The point of each triangle ``tri[k]`` nearest to ``x[k]`` (rows paired)."""
    out = np.empty_like(x)
    for k in range(x.shape[0]):
        qx, qy, qz = closest_on_triangle(x[k, 0], x[k, 1], x[k, 2], tri[k])
        out[k, 0] = tri[k, 0, 0] + qx
        out[k, 1] = tri[k, 0, 1] + qy
        out[k, 2] = tri[k, 0, 2] + qz
    return out


@numba.njit(cache=True)
def facet_distances(g, tri, facet_of, n_facets):
    """The distance of each point ``g`` to each facet: the least over the
    facet's triangles (``facet_of[t]`` the facet of triangle ``t``)."""
    out = np.full((g.shape[0], n_facets), np.inf)
    for i in range(g.shape[0]):
        for t in range(tri.shape[0]):
            qx, qy, qz = closest_on_triangle(g[i, 0], g[i, 1], g[i, 2], tri[t])
            rx = g[i, 0] - tri[t, 0, 0] - qx
            ry = g[i, 1] - tri[t, 0, 1] - qy
            rz = g[i, 2] - tri[t, 0, 2] - qz
            d = np.sqrt(rx * rx + ry * ry + rz * rz)
            f = facet_of[t]
            if d < out[i, f]:
                out[i, f] = d
    return out


def _mesh_facets(mesh):
    """The facet of each face (trimesh's coplanar neighbours merged), their count."""
    facet_of = np.full(len(mesh.faces), -1, dtype=np.int64)
    for k, faces in enumerate(mesh.facets):
        facet_of[faces] = k
    rest = np.where(facet_of < 0)[0]
    facet_of[rest] = len(mesh.facets) + np.arange(len(rest))
    return facet_of, len(mesh.facets) + len(rest)


class MeshFacets:
    """The mirror facets of a closed triangle mesh holding the fluid, for
    fluid particles ``x`` of spacing ``dx`` at ``gap`` or more from its
    walls (module doc)."""

    #: the edges served, for the refusal of the others
    served = f"at 90 degrees or at {np.degrees(MIN_EDGE):.0f} to 180"

    def __init__(self, mesh, x, dx: float, gap: float):
        self.tol = 1e-9 * dx
        face_facet, nf = _mesh_facets(mesh)
        nrm_face = -np.asarray(mesh.face_normals, dtype=float)       # into the fluid
        first = np.array([np.where(face_facet == k)[0][0] for k in range(nf)])
        normals = nrm_face[first]
        tri0 = np.asarray(mesh.triangles, dtype=float)
        d0 = facet_distances(np.ascontiguousarray(x, dtype=float), tri0, face_facet, nf)
        inset = np.zeros(nf)
        used = np.zeros(nf, dtype=bool)
        for k in range(nf):
            near = d0[:, k] < gap + 2.0 * dx
            if near.any():
                used[k] = True
                inset[k] = d0[near, k].min() - 0.5 * lattice_plane_spacing(normals[k], dx)
        keep_faces = used[face_facet]
        renumber = -np.ones(nf, dtype=np.int64)
        renumber[used] = np.arange(int(used.sum()))
        #: the used facets' triangles, each moved with its plane, the facet of
        #: each, the facets' normals into the fluid and a point of each plane
        self.facet_of = np.ascontiguousarray(renumber[face_facet[keep_faces]])
        shift = (inset[:, None] * normals)[face_facet[keep_faces]]
        self.triangles = np.ascontiguousarray(tri0[keep_faces] + shift[:, None, :])
        self.n = normals[used]
        self.point = np.array([self.triangles[self.facet_of == k].reshape(-1, 3).mean(0)
                               for k in range(len(self.n))])
        self.corners, self.unsupported = self._edges(mesh, face_facet, renumber)
        nf = len(self.n)
        #: every chain, each plane and then the corners, numbered as the owner
        #: numbers them, and as rows of up to three planes, -1 padded
        self.chains = [(k,) for k in range(nf)] + list(self.corners)
        self._id = {c: i for i, c in enumerate(self.chains)}
        self._links = np.array([list(c) + [-1] * (3 - len(c)) for c in self.chains],
                               dtype=np.int64).reshape(-1, 3)
        self._corner_links = np.ascontiguousarray(self._links[nf:])
        # per plane the two coordinates other than its normal's largest, and
        # the facet's ranges along them, relative to its point
        self._axes = np.array([[j for j in range(3) if j != int(np.argmax(np.abs(n)))]
                               for n in self.n], dtype=np.int64).reshape(-1, 2)
        self._ext = np.zeros((nf, 2, 2))
        for k in range(nf):
            v = self.triangles[self.facet_of == k].reshape(-1, 3) - self.point[k]
            self._ext[k] = [(v[:, j].min(), v[:, j].max()) for j in self._axes[k]]
        # the rule needs the fluid in front of every facet's plane (a tank
        # convex where the water touches it): the first particle behind one
        depth = np.full(len(x), -np.inf)     # the deepest behind any plane, plane by plane
        for p, nrm in zip(self.point, self.n):
            np.maximum(depth, (p - x) @ nrm, out=depth)
        behind = np.where(depth > 0.5 * dx)[0]
        self.behind = x[behind[0]] if len(behind) else None

    def _edges(self, mesh, face_facet, renumber):
        """The pairs of used facets meeting at 90 degrees and the triples of
        such pairs (the corners' chains), and the edges no ghost serves
        (position, fluid angle in degrees)."""
        pairs, unsupported = set(), []
        adj = np.asarray(mesh.face_adjacency)
        edges = np.asarray(mesh.face_adjacency_edges)
        centroids = np.asarray(mesh.triangles_center)
        nrm_face = -np.asarray(mesh.face_normals, dtype=float)
        for (f1, f2), e in zip(adj, edges):
            a, b = renumber[face_facet[f1]], renumber[face_facet[f2]]
            if a == b or a < 0 or b < 0:
                continue
            n1, n2 = nrm_face[f1], nrm_face[f2]
            between = float(np.degrees(np.arccos(np.clip(n1 @ n2, -1.0, 1.0))))
            convex = (centroids[f2] - centroids[f1]) @ n1 > 0.0
            angle = 180.0 - between if convex else 180.0 + between
            where = np.asarray(mesh.vertices)[e].mean(0)
            if abs(angle - 90.0) < 1e-4:
                pairs.add((min(a, b), max(a, b)))
            elif angle < np.degrees(MIN_EDGE) - 1e-6 or angle > 180.0 + 1e-6:
                unsupported.append((where, angle))
        # three facets meeting pairwise at 90 degrees (a box's corner): the chain of all three
        triples = {tuple(sorted((a, b, c))) for (a, b) in pairs for c in range(len(self.n))
                   if c not in (a, b) and (min(a, c), max(a, c)) in pairs
                   and (min(b, c), max(b, c)) in pairs}
        return sorted(pairs) + sorted(triples), unsupported

    def pushed_out(self, x, least: float) -> np.ndarray:
        """The particles ``x`` nearer than ``least`` to a facet's plane moved
        out along its normal to ``least`` (:meth:`gsph.facets.Facets.pushed_out`;
        every plane bounds the fluid, the tank being convex where served)."""
        x = np.array(x, dtype=float)
        for _ in range(2):                # a second pass for the pushes of neighbours
            for p, n in zip(self.point, self.n):
                d = (x - p) @ n
                near = (d < least) & (d > -least)
                x[near] += (least - d[near])[:, None] * n
        return x

    @property
    def planes(self) -> list:
        """As :class:`gsph.case.CaseSetup` ``mirror_planes``: (point, normal
        into the fluid, the (t0, t1) ranges of the two coordinates other
        than the normal's largest, relative to the point)."""
        return [(tuple(p), tuple(n), tuple((float(t0), float(t1)) for t0, t1 in e))
                for p, n, e in zip(self.point, self.n, self._ext)]

    def groups(self, x, reach: float, weights=None) -> list:
        """:func:`gsph.mirror.groups` of these facets' planes and corners under
        this rule (the same groups, in one compiled pass): the particles
        ``x`` whose reflection across each chain is the one kept there."""
        rows, chain = _kept_reflections(np.ascontiguousarray(x, dtype=float), self.point,
                                        self.n, self._axes, self._ext, self._links,
                                        self._corner_links, reach, self.tol)
        cut = np.searchsorted(chain, np.arange(len(self.chains) + 1))
        out = [(rows[cut[c]:cut[c + 1]], self.chains[c]) for c in range(len(self.chains))]
        if weights is not None:
            weights.extend(np.ones(len(idx)) for idx, _ in out)
        return out

    def __call__(self, g, chains) -> np.ndarray:
        """:meth:`keep`: the object is the case's ``mirror_keep``."""
        return self.keep(g, chains)

    def keep(self, g, chains) -> np.ndarray:
        """1 where a reflection of ``g`` (those of each ``(chain, count)`` of
        ``chains`` in turn) is the one kept there, else 0 (module doc;
        :data:`gsph.case.CaseSetup.mirror_keep`)."""
        if not len(g):
            return np.zeros(0)
        want = np.repeat(np.array([self._id[tuple(c)] for c, _ in chains], dtype=np.int64),
                         [n for _, n in chains])
        return (self.owner(g) == want).astype(float)

    def owner(self, g) -> np.ndarray:
        """The facet (or ``len(facets) + c``, corner chain ``c``) that mirrors
        each point ``g`` behind the walls (-1: in front of every plane)."""
        return _owner(np.ascontiguousarray(g, dtype=float), self.point, self.n,
                      self._corner_links, self.tol)


@numba.njit(cache=True, inline="always")
def _owner_of(gx, gy, gz, point, n, chains, tol, depth):
    """The owner (:meth:`MeshFacets.owner`) of one point, ``depth`` scratch."""
    nf = point.shape[0]
    best, own = 0.0, -1
    for k in range(nf):
        depth[k] = -((gx - point[k, 0]) * n[k, 0] + (gy - point[k, 1]) * n[k, 1]
                     + (gz - point[k, 2]) * n[k, 2])
        if depth[k] > best:
            best, own = depth[k], k
    top = 0.0
    for c in range(chains.shape[0]):
        score = 0.0
        behind = True
        for m in range(3):
            k = chains[c, m]
            if k >= 0:
                if depth[k] <= 0.0:
                    behind = False
                score += depth[k]
        if behind and score > top + tol:
            top, own = score, nf + c
    return own


@numba.njit(cache=True)
def _owner(g, point, n, chains, tol):
    """:meth:`MeshFacets.owner`: the plane each point lies deepest behind,
    or the chain (up to three planes, -1 padded) it lies behind in all,
    deepest in their sum."""
    out = np.empty(g.shape[0], dtype=np.int64)
    depth = np.empty(point.shape[0])
    for i in range(g.shape[0]):
        out[i] = _owner_of(g[i, 0], g[i, 1], g[i, 2], point, n, chains, tol, depth)
    return out


@numba.njit(cache=True, inline="always")
def _near_chain(near, links, c, i) -> bool:
    """Whether particle ``i`` is near every plane of chain ``links[c]``."""
    for j in range(3):
        if links[c, j] >= 0 and not near[i, links[c, j]]:
            return False
    return True


@numba.njit(cache=True)
def _kept_reflections(x, point, n, axes, ext, links, chains, reach, tol):
    """:meth:`MeshFacets.groups`: for each chain ``links[c]`` (a plane, then
    the corners), the particles within ``reach`` of each of its planes and of
    their extents (as :func:`gsph.mirror.groups`) whose reflection through
    the chain its owner is; (rows, chain) pairs, chain-major."""
    nf = point.shape[0]
    near = np.zeros((x.shape[0], nf), dtype=np.bool_)
    for i in range(x.shape[0]):
        for k in range(nf):
            d = ((x[i, 0] - point[k, 0]) * n[k, 0] + (x[i, 1] - point[k, 1]) * n[k, 1]
                 + (x[i, 2] - point[k, 2]) * n[k, 2])
            ok = -reach < d < reach
            for a in range(2):
                t = x[i, axes[k, a]] - point[k, axes[k, a]]
                ok = ok and ext[k, a, 0] - reach < t < ext[k, a, 1] + reach
            near[i, k] = ok
    # the candidates first (near every plane of the chain), so the rows are
    # as many as the particles next to the walls, not particles x chains
    total = 0
    for c in range(links.shape[0]):
        for i in range(x.shape[0]):
            total += _near_chain(near, links, c, i)
    rows = np.empty(total, dtype=np.int64)
    chain = np.empty(total, dtype=np.int64)
    depth = np.empty(nf)
    m = 0
    for c in range(links.shape[0]):
        want = c               # the owner's numbering: the planes, then the corners
        for i in range(x.shape[0]):
            if not _near_chain(near, links, c, i):
                continue
            gx, gy, gz = x[i, 0], x[i, 1], x[i, 2]
            for j in range(3):
                k = links[c, j]
                if k >= 0:
                    d = 2.0 * ((x[i, 0] - point[k, 0]) * n[k, 0] + (x[i, 1] - point[k, 1])
                               * n[k, 1] + (x[i, 2] - point[k, 2]) * n[k, 2])
                    gx -= d * n[k, 0]
                    gy -= d * n[k, 1]
                    gz -= d * n[k, 2]
            if _owner_of(gx, gy, gz, point, n, chains, tol, depth) == want:
                rows[m] = i
                chain[m] = c
                m += 1
    return rows[:m], chain[:m]
