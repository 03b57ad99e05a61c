"""The walls of boundary particles and their Lennard-Jones forces (111)-(113).

Every rank keeps all wall particles (they are few, O(N^(1/2)) in 2D, and
move only by prescription: a gate's walls at ``x_w0 + v_w t``).  The force
on a fluid particle is spread onto the nodes through its shape functions
(94) unless ``-gsph_wall_distribute 0``.
"""
from __future__ import annotations

import numpy as np

from .lennard_jones import distribute, wall_forces
from .monitor import timed
from .neighbors import max_abs_difference, neighbor_lists, sort_rows
from .nearest3d import NearestNode3
from .ops import for_dim


class SurfaceWalls:
    """Walls computed from their surfaces (:mod:`gsph.wall_planes`,
    :mod:`gsph.wall_facets`): the interface of :class:`WallSet` with no wall
    particles (``n = 0``, ``present`` True), at rest, without friction or
    periodic images.  A subclass gives ``_pushes(x, v, mass)``, the forces
    (111)-(113) on the particles and the number of contacts."""

    present = True

    def __init__(self, case, cfg, opts: dict):
        d = self.dim = cfg.dim
        self.r0, self.A = cfg.r0, cfg.wall_A
        self.ds = case.dx * opts["wall_spacing_ratio"]
        self.switch, self.friction = opts["wall_switch"], 0.0
        self.distribute = opts["wall_distribute"]
        self.x = np.zeros((0, d))
        self.normal = np.zeros((0, d))
        self.v = np.zeros((0, d))
        self.x0 = self.x
        self.n, self.moving, self.periodic = 0, False, None

    def at(self, t: float) -> None:
        """Walls at rest."""

    def reset_pairs(self) -> None:
        """No pair lists to drop."""

    def add_forces(self, x, vmove, mass, n_own: int, sfp, f) -> int:
        """As :meth:`WallSet.add_forces`, from the surfaces."""
        with timed("gsph.walls"):
            Fb, contacts = self._pushes(x, vmove, mass)
            if self.distribute:                                                   # (94)
                distribute(sfp.indptr, sfp.indices, sfp.N, Fb, f, len(x))
            else:
                f[:len(x)] += Fb
        return contacts


class WallSet:
    """Wall particles: positions, normals into the fluid, velocities."""

    model = "particles"           # -gsph_wall_model (gsph.wall_planes: "planes")

    def __init__(self, case, cfg, opts: dict, periodic):
        self.x = np.ascontiguousarray(case.wall_position, dtype=float)
        if periodic is not None and len(self.x):
            self.x = periodic.wrap(self.x)
        self.n = len(self.x)
        self.normal = np.ascontiguousarray(case.wall_normal, dtype=float)
        self.v = (np.zeros_like(self.x) if case.wall_velocity is None else
                  np.ascontiguousarray(case.wall_velocity, dtype=float).reshape(self.x.shape))
        self.x0 = self.x.copy()
        self.moving = bool(np.any(self.v))
        self.periodic = periodic
        self.r0, self.A = cfg.r0, cfg.wall_A
        self.switch, self.friction = opts["wall_switch"], opts["wall_friction"]
        self.distribute = opts["wall_distribute"]
        self._cache = {}          # reach -> (x at build, indptr, indices, skin)
        self._nearest = {}        # reach -> NearestNode3 (3D walls at rest)
        self._ops = for_dim(cfg.dim)
        self.planes: list = []      # (the walls as planes: gsph.wall_planes)

    @property
    def present(self) -> bool:
        """Whether the case has walls of this model."""
        return self.n > 0

    def at(self, t: float) -> None:
        """Moving walls to their positions at time ``t``."""
        if self.moving:
            self.x = np.ascontiguousarray(self.x0 + t * self.v)

    def reset_pairs(self) -> None:
        """Another particle set: the cached pair lists no longer apply."""
        self._cache = {}

    def pairs_within(self, x, reach: float):
        """Wall positions, normals and the candidate pairs (rows: ``x``,
        columns: wall particles) within ``reach`` (the shift's wall rule,
        gsph.shifting): with walls at rest a list with a skin of reach/2,
        reused until a particle moved more than the skin."""
        wx, wn = self.x, self.normal
        if self.periodic is not None:
            wx, src = self.periodic.extend(wx, reach)
            wn = wn[src]
        if self.moving or self.periodic is not None:
            ip, ind = neighbor_lists(x, wx, reach)
            sort_rows(ip, ind)      # the nearest wall particle of a tie: the first
            return wx, np.ascontiguousarray(wn), ip, ind
        ip, ind = self._cached(x, wx, reach)
        return wx, np.ascontiguousarray(wn), ip, ind

    def nearest_within(self, x, reach: float):
        """The wall normals and, per point of ``x``, the nearest wall
        particle closer than ``reach`` (of a tie the first; -1: none): the
        shift's wall rule (gsph.shifting).  From the pair lists of
        :meth:`pairs_within` (periodic images included, the normals then
        those of the images), or, for the many walls of 3D at rest, by a
        cell search without pair lists."""
        if not self._ops.wall_cells or self.periodic is not None:
            wx, wn, ip, ind = self.pairs_within(x, reach)
            return wn, self._ops.stabilisers.nearest_of_rows(ip, ind, x, wx, float(reach))
        if self.moving:     # binned afresh each time: kept candidates would be lost
            return self.normal, NearestNode3(self.x, reach).search(x)
        if reach not in self._nearest:
            self._nearest[reach] = NearestNode3(self.x, reach)
        return self.normal, self._nearest[reach].query(x)

    def add_forces(self, x, vmove, mass, n_own: int, sfp, f) -> int:
        """The boundary forces (111)-(113) on the particles ``x`` (moving with
        ``vmove``) added to the nodal forces ``f``, spread by (94) through the
        particle shape functions ``sfp``; returns the number of contacts."""
        if not self.n:
            return 0
        with timed("gsph.walls"):
            wx, wn, wv = self.x, self.normal, self.v
            if self.periodic is not None:
                wx, wsrc = self.periodic.extend(wx, self.r0)
                wn, wv = wn[wsrc], wv[wsrc]
            wip, wind = self._pairs(x, wx, n_own)
            Fb, contacts, _ = wall_forces(wip, wind, x, vmove, mass, wx, wn, wv,
                                          self.r0, self.A, self.switch, self.friction, False)
            if self.distribute:                                                   # (94)
                distribute(sfp.indptr, sfp.indices, sfp.N, Fb, f, len(x))
            else:
                f[:len(x)] += Fb
        return contacts

    def _pairs(self, x, wx, n_own: int):
        """Candidate pairs (fluid particle, wall particle); the kernel keeps
        those within r0.  With walls at rest, a list built with a skin of
        r0/2 is reused until some particle has moved more than the skin (a
        wall search every few dozen steps instead of every evaluation); the
        ghosts (another set every evaluation) are searched afresh.  The rows
        are sorted, so the sums do not depend on when the list was built
        (restarts stay bit-identical)."""
        if self.moving or self.periodic is not None:
            return neighbor_lists(x, wx, self.r0)
        if n_own < len(x):
            ip, ind = self._cached(np.ascontiguousarray(x[:n_own]), wx, self.r0)
            gp, gi = neighbor_lists(x[n_own:], wx, self.r0)
            sort_rows(gp, gi)          # the order of the owner's rows
            return (np.concatenate([ip, (gp[1:] + ip[-1]).astype(ip.dtype)]),
                    np.concatenate([ind, gi]).astype(np.int32))
        return self._cached(x, wx, self.r0)

    def _cached(self, x, wx, reach: float):
        """The pairs within ``reach`` from a list built with a skin of
        reach/2, rebuilt once some particle has moved more than the skin;
        one list per reach (the forces' r0, the shift's support)."""
        c = self._cache.get(reach)
        if (c is not None and c[0].shape == x.shape
                and float(max_abs_difference(x, c[0])) * np.sqrt(x.shape[1]) < c[3]):
            return c[1], c[2]
        skin = 0.5 * reach
        ip, ind = neighbor_lists(x, wx, reach + skin)
        sort_rows(ip, ind)
        self._cache[reach] = (np.array(x), ip, ind, skin)
        return ip, ind
