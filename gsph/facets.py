"""Mirror facets of walls of straight segments at any angle, for the
boundary nodes (ghosts) of :mod:`gsph.boundary`.

The facets are the fluid's integration boundary along each wall segment:
the wall moved into the fluid to the edge of the particles' cells.  A
point behind the walls is mirrored across its nearest facet only
(:meth:`Facets.keep`), so the reflections fill the band behind the walls
once, each a local mirror image of the fluid:

- along a facet, the points whose foot lies on it;
- behind a corner where two facets meet at 90 degrees in the fluid (a
  tank's foot), the reflection through both (the corner's pair), as the
  box tanks of :mod:`gsph.walls` have;
- behind any other corner, the two facets' reflections, split by the
  corner's bisector.  This covers the corner where the fluid's angle is
  120 degrees or more (the reflection across either facet reaches the
  bisector); below it, other than 90 degrees, it leaves a gap, and such a
  corner is refused (:attr:`Facets.unsupported`).
"""
from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient
from shapely.ops import unary_union

#: corners where the fluid's angle is at least this are served by single reflections
MIN_CORNER = 2.0 * np.pi / 3.0


def lattice_line_spacing(normal, dx: float) -> float:
    """The spacing of the square lattice's point lines parallel to a facet
    of unit ``normal``: dx / |(p, q)| for a normal along the small integers
    (p, q), 0 where the lines are dense (the facet meets the lattice at an
    irrational-looking slope)."""
    for p in range(0, 9):
        for q in range(0, 9):
            if p == q == 0 or np.gcd(p, q) != 1:
                continue
            v = np.array([p, q]) / np.hypot(p, q)
            if abs(abs(normal[0]) - v[0]) < 1e-9 and abs(abs(normal[1]) - v[1]) < 1e-9:
                return dx / np.hypot(p, q)
    return 0.0


def _wall_edges(geo, scale: float) -> list:
    """The runs of wall edges along the fluid's free region (the walls'
    closed polygons less the obstacles), oriented with the fluid on their
    left: lists of (a, b) per ring, broken where no wall runs (the top)."""
    free = unary_union(geo.containers).difference(unary_union(geo.obstacles))
    lines = geo.solid_lines
    polys = list(getattr(free, "geoms", [free]))
    runs = []
    for poly in polys:
        poly = orient(Polygon(poly.exterior, poly.interiors), 1.0)
        for ring in [poly.exterior, *poly.interiors]:
            pts = np.asarray(ring.coords)[:-1]
            edges = [(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
            mid = shapely.points([(a + b) / 2.0 for a, b in edges])
            on = shapely.distance(lines, mid) < 1e-9 * scale
            # rotate so that a run does not wrap past the start
            start = int(np.argmin(on)) if not on.all() else 0
            edges, on = edges[start:] + edges[:start], np.roll(on, -start)
            run = []
            for (a, b), w in zip(edges, on):
                if w and np.hypot(*(b - a)) > 1e-12 * scale:
                    if run and abs(np.cross(run[-1][1] - run[-1][0], b - a)) < 1e-12 * scale ** 2 \
                            and np.dot(run[-1][1] - run[-1][0], b - a) > 0:
                        run[-1] = (run[-1][0], b)         # collinear: one facet
                    else:
                        run.append((a, b))
                elif run:
                    runs.append((run, False))
                    run = []
            if run:
                runs.append((run, bool(on.all())))
    return runs


class Facets:
    """The mirror facets of a geometry (:class:`gsph.geometry.Geometry2D`)
    for fluid particles ``x`` of spacing ``dx`` at ``gap`` or more from the
    walls (module doc)."""

    #: the corners served, for the refusal of the others
    served = f"at 90 degrees or at {np.degrees(MIN_CORNER):.0f} or more"

    def __init__(self, geo, x, dx: float, gap: float):
        scale = max(np.ptp(np.reshape(geo.bounds(), (2, 2)), axis=0))
        self.tol = 1e-9 * dx
        #: the width of the blend between two facets' reflections at a tie
        self.blend = 0.25 * dx
        a_list, b_list, pairs, self.unsupported = [], [], [], []
        reflex = set()
        for run, closed in _wall_edges(geo, scale):
            lines = []
            for a, b in run:
                t = (b - a) / np.hypot(*(b - a))
                n = np.array([-t[1], t[0]])
                inset = self._inset(x, a, b, n, dx, gap)
                lines.append((a + inset * n, t, n, a, b + inset * n))
            first = len(a_list)
            ends = [[q, b1] for (q, t, n, a0, b1) in lines]
            m = len(lines)
            joints = range(m) if closed else range(m - 1)
            for i in joints:
                j = (i + 1) % m
                qi, ti, ni = lines[i][:3]
                qj, tj, nj = lines[j][:3]
                turn = np.arctan2(np.cross(ti, tj), np.dot(ti, tj))
                angle = np.pi - turn                 # the fluid's angle at the corner
                den = np.cross(ti, tj)
                if abs(den) > 1e-12:
                    s = np.cross(qj - qi, tj) / den
                    v = qi + s * ti
                    ends[i][1], ends[j][0] = v, v
                if angle > np.pi + 1e-9:
                    reflex.add((first + i, first + j))
                    reflex.add((first + j, first + i))
                if abs(angle - 0.5 * np.pi) < 1e-6:
                    pairs.append((first + i, first + j))
                elif angle < MIN_CORNER - 1e-9:
                    self.unsupported.append((np.asarray(run[i][1]), float(np.degrees(angle))))
            for a, b in ends:
                a_list.append(a)
                b_list.append(b)
        self.a = np.array(a_list).reshape(-1, 2)
        self.b = np.array(b_list).reshape(-1, 2)
        d = self.b - self.a
        self.length = np.hypot(d[:, 0], d[:, 1])
        self.t = d / self.length[:, None]
        self.n = np.column_stack([-self.t[:, 1], self.t[:, 0]])
        self.corners = pairs
        #: the facets that meet at a reflex corner (the fluid's angle over 180 degrees)
        self.reflex = reflex

    @staticmethod
    def _inset(x, a, b, n, dx: float, gap: float) -> float:
        """How far inside the wall segment (a, b) the particles' cells end:
        the nearest particle's distance less half the spacing of the
        lattice lines parallel to it (the nearest row's half cell; 0 where
        the lines are dense, the particles' distances then spread evenly)."""
        t = (b - a) / np.hypot(*(b - a))
        r = x - a
        along, dist = r @ t, r @ n
        near = (along > 0.0) & (along < np.hypot(*(b - a))) & (dist > 0.0) \
            & (dist < gap + 2.0 * dx)
        d0 = float(dist[near].min()) if near.any() else gap
        return d0 - 0.5 * lattice_line_spacing(n, dx)

    def pushed_out(self, x, least: float) -> np.ndarray:
        """The particles ``x`` with those nearer than ``least`` to a facet
        (on its fluid side, their foot on it) moved out along its normal to
        ``least``: next to a facet aslant the lattice a particle can sit
        arbitrarily near it, and its reflection with it, whose normal
        velocity then has a gradient v_n / d without bound."""
        x = np.array(x, dtype=float)
        for a, t, n, L in zip(self.a, self.t, self.n, self.length):
            r = x - a
            along, d = r @ t, r @ n
            near = (along >= 0.0) & (along <= L) & (d > -least) & (d < least)
            x[near] += (least - d[near])[:, None] * n
        return x

    @property
    def planes(self) -> list:
        """As :class:`gsph.case.CaseSetup` ``mirror_planes``: (point, normal
        into the fluid, extent along (-n_y, n_x) = -t)."""
        return [(tuple(a), tuple(n), (-float(L), 0.0))
                for a, n, L in zip(self.a, self.n, self.length)]

    def __call__(self, g, chains) -> np.ndarray:
        """:meth:`keep`: the object is the case's ``mirror_keep``."""
        return self.keep(g, chains)

    def keep(self, g, chains) -> np.ndarray:
        """:meth:`keep_group` of the reflections ``g`` of each ``(chain,
        count)`` of ``chains`` in turn (:data:`gsph.case.CaseSetup.mirror_keep`)."""
        out, at = [], 0
        for chain, count in chains:
            out.append(self.keep_group(g[at:at + count], chain))
            at += count
        return np.concatenate(out) if out else np.zeros(0)

    def keep_group(self, g, chain) -> np.ndarray:
        """The weights in [0, 1] of the reflections ``g`` across the facets
        ``chain`` (0: not kept; :func:`gsph.mirror.groups`): a pair corner
        keeps the points whose nearest wall point is its vertex, behind
        both its facets; a facet the points behind it nearer to it than to
        any other facet (at a tie, the vertex region of a convex corner,
        the facet on the point's side of the corner's bisector); next to a
        reflex corner blended with the other facet over :attr:`blend` (the
        lattice puts points on its bisector: the two facets' reflections
        there sum to one, so no point flickers in and out as the particles
        move)."""
        g = np.asarray(g, dtype=float)
        if not len(g):
            return np.zeros(0)
        e, side, u = self._distances(g)
        if len(chain) == 2:
            c = self.corners.index(tuple(chain))
            own = self._owner(e, u)
            behind = (side[:, chain[0]] < 0.0) & (side[:, chain[1]] < 0.0)
            return ((own == len(self.a) + c) & behind).astype(float)
        k = chain[0]
        rows = np.arange(len(g))
        other = e.copy()
        other[:, k] = np.inf
        for pair in self.corners:             # a pair's vertex region is the pair's, sharp
            if k in pair:
                other[:, pair[0] if pair[1] == k else pair[1]] = np.inf
        j = np.argmin(other, axis=1) if e.shape[1] > 1 else np.zeros(len(g), dtype=int)
        e_o = other[rows, j]
        sk, sj = np.abs(side[:, k]), np.abs(side[rows, j])
        # sharp: the nearer facet; at a tie (a convex corner's vertex region)
        # the one farther from the point's line (the corner's bisector)
        w = np.where(e[:, k] < e_o - self.tol, 1.0, 0.0)
        tie = np.abs(e[:, k] - e_o) <= self.tol
        w[tie & ((sk > sj + self.tol) | ((np.abs(sk - sj) <= self.tol) & (k < j)))] = 1.0
        # blended next to a reflex corner, whose bisector the lattice's points lie on
        blend = np.array([(k, jj) in self.reflex for jj in j], dtype=bool)
        w[blend] = np.clip(0.5 + (e_o[blend] - e[blend, k]) / (2.0 * self.blend), 0.0, 1.0)
        w[side[:, k] >= 0.0] = 0.0
        w[(side[rows, j] > 0.0) & (e_o < e[:, k] + self.blend)] = 0.0
        for i, jj in self.corners:            # behind a pair corner's vertex: the pair's
            if k == i:
                w[u[:, k] >= 1.0] = 0.0
            if k == jj:
                w[u[:, k] <= 0.0] = 0.0
        return w

    def _distances(self, g):
        """The distances of the points ``g`` to each facet, their signed
        distances to the facets' lines (> 0 on the fluid's side) and the
        feet's positions along the facets (0 to 1)."""
        rel = g[:, None, :] - self.a[None, :, :]
        u = np.clip((rel * self.t[None]).sum(2) / self.length[None], 0.0, 1.0)
        foot = self.a[None] + (u * self.length[None])[:, :, None] * self.t[None]
        e = np.hypot(*(g[:, None, :] - foot).transpose(2, 0, 1))
        return e, (rel * self.n[None]).sum(2), u

    def _owner(self, e, u) -> np.ndarray:
        """The nearest facet of each point, or ``len(facets) + c`` where its
        nearest wall point is the vertex of pair corner ``c`` (ties to the
        pair, then the lowest index)."""
        f = len(self.a)
        own = np.broadcast_to(np.arange(f), e.shape).copy()
        for c, (i, j) in enumerate(self.corners):
            own[u[:, i] >= 1.0, i] = f + c
            own[u[:, j] <= 0.0, j] = f + c
        near = e <= e.min(1)[:, None] + self.tol
        pair = near & (own >= f)
        pick = np.where(pair.any(1)[:, None], pair, near)
        return np.where(pick, own, np.iinfo(np.int64).max).min(1)
