"""Boundary nodes: nodes of the approximation behind the walls.

With ``-gsph_wall_nodes noslip|freeslip`` (or the case's choice) nodes
behind the walls take part in the approximation with prescribed velocity
parameters and no equations of their own; they follow the fluid particles
as columns ``n..`` of the shape functions.  Two layouts
(``-gsph_wall_nodes_layout``):

- ``ghosts`` (the default): the reflections of the particles within twice
  the support of a wall, across it (and across the two or three walls of an
  edge or corner), rebuilt at each evaluation, with the particle's volume,
  its pressure continued hydrostatically and its parameters reflected (free
  slip: the normal component reversed; no slip: ``2 v_w - v``, ``v_w`` the
  velocity a wall sliding along itself has as its plane's fourth entry).
  The extended node set is the mirror image of the fluid's, so a wall is
  an exact symmetry line of the approximation.
- ``rows``: the case's fixed rows of nodes, whose parameters are the
  antisymmetric (no slip) or reflected (free slip) extension of the
  fluid's interpolated velocity at their mirror points; the layout for walls
  that slide along themselves when the case gives no plane velocity.
  Sliding over fixed rows meets a force periodic in dx: the bottom rows'
  shear grows (docs/guide.md, "Boundaries").

Either way the fluid nodes' functions are integrated over the extended
domain by the reflections of the particles near a wall
(:meth:`BoundaryNodes.mirror_points`).  The same holds in 3D, where the
walls are planes and the reflections across two or three of them fill the
edges and corners of a box.

Without boundary nodes the run has a :class:`NoBoundaryNodes`, whose every
method leaves the fluid's arrays as they are.
"""
from __future__ import annotations

import contextlib

import numpy as np

from . import fluid, mirror
from .interpolation import interpolate
from .ops import for_dim
from .shape_functions import csr_rows


class NoBoundaryNodes:
    """The null object: no columns beyond the fluid's."""

    n = 0
    mode = "none"
    rho = np.zeros(0)
    vol = np.zeros(0)
    _mirror_sf = None
    _mine = None        # the mirror points this rank evaluates (None: all)
    follow = False      # ghost nodes (the particles' reflections) instead of rows
    _groups = None      # ghost nodes: the (rows, planes) they reflect
    layout = None       # the Layout on several ranks (None: one rank)

    def __init__(self, dim: int = 2):
        self.x = np.zeros((0, dim))
        self.v = np.zeros((0, dim))

    def update_mirror(self, approx, x, vol, rho, rho0_p, kappa_p, v=None) -> None:
        pass

    def distribute(self, layout, reach: float) -> None:
        pass

    def nodal_velocity(self, v):
        return v

    def with_fixed(self, a, fixed):
        return a

    def mirror_forces(self, approx, x, rho, vn, nodes, cfg, gravity, f) -> None:
        pass

    @contextlib.contextmanager
    def kept(self):
        """The parameters as they are now (density, velocity, mirror shape
        functions) put back on leaving: for a look at another state (a
        probe sample) that must not change what the next step sees."""
        saved = (self.rho, self.v, self._mirror_sf, self._mine, self.x, self.n, self.vol,
                 self._groups)
        try:
            yield self
        finally:
            (self.rho, self.v, self._mirror_sf, self._mine, self.x, self.n, self.vol,
             self._groups) = saved


class BoundaryNodes(NoBoundaryNodes):
    """The boundary nodes of a case (see module doc)."""

    def __init__(self, case, mode: str, n: int, rho0: float, kappa: float,
                 gamma: float, gravity, dim: int = 2, follow: bool = False,
                 node_reach: float = 0.0):
        self.mode, self.n = mode, n
        d = dim
        self.x = np.ascontiguousarray(case.fixed_position, dtype=float).reshape(-1, d)[:n]
        self.v = (np.zeros((n, d)) if case.fixed_velocity is None else
                  np.ascontiguousarray(case.fixed_velocity, dtype=float).reshape(-1, d)[:n])
        # mirror nodes (no-slip by antisymmetric extension): v_d = 2 v_w - v^(x_m)
        self.mirror = (None if case.fixed_mirror is None or not n else
                       np.ascontiguousarray(case.fixed_mirror, dtype=float).reshape(-1, d)[:n])
        # a mirror node's fixed_velocity is its wall's v_w (a wall sliding
        # along itself: the cavity's lid); None: walls at rest
        self.v_wall = (None if self.mirror is None or case.fixed_velocity is None
                       else self.v.copy())
        # the (up to ``dim``, else zero) wall normals of each mirror node
        self.normals = (np.zeros((n, d, d)) if case.fixed_normals is None else
                        np.asarray(case.fixed_normals, dtype=float).reshape(-1, d, d)[:n])
        # the no-slip extension is odd across each wall it is reflected
        # across: odd behind a wall (one normal, or none given), even behind
        # an edge or a 2D corner (two), odd behind a box corner (three)
        walls = np.maximum((np.abs(self.normals).sum(2) > 0).sum(1), 1)
        self.corner = walls % 2 == 0
        self.planes, self.corners = case.mirror_planes, case.mirror_corners
        self.keep = getattr(case, "mirror_keep", None)
        self._weighed = None
        self.rho = np.full(n, rho0)
        self.vol = np.full(n, case.dx * case.dx if d == 2 else case.dx ** 3)
        self.rho0, self.kappa, self.gamma = rho0, kappa, gamma
        self.gravity = np.asarray(gravity, dtype=float)
        self._mirror_sf = None
        # ghost nodes: the mirror images of the fluid particles themselves,
        # rebuilt at each evaluation (update_mirror), instead of the case's
        # fixed rows; walls sliding along themselves keep the rows unless
        # every plane gives its velocity along itself (its fourth entry)
        self.plane_v = [None if len(pl) < 4 else np.asarray(pl[3], float)
                        for pl in self.planes]
        self.follow = bool(follow and self.mirror is not None and self.planes
                           and (self.v_wall is None
                                or all(v is not None for v in self.plane_v)))
        self.node_reach = node_reach

    def wrap(self, periodic) -> None:
        if periodic is not None:
            self.x = periodic.wrap(self.x)

    def distribute(self, layout, reach: float) -> None:
        """On several ranks: each mirror point evaluated on the rank whose
        fluid is complete within ``reach`` (the support) of it, its values
        summed to every rank (gsph/parallel.py, *Boundary nodes*)."""
        self.layout = layout if layout.parallel else None
        self.reach = reach

    def update_mirror(self, approx, x, vol, rho, rho0_p, kappa_p, v=None) -> None:
        """Fluid-only shape functions at the mirror points, for
        :meth:`nodal_velocity`, and the mirror nodes' densities: the mirror
        point's pressure plus ``rho0 g.(x_d - x_m)`` (once per evaluation);
        with ``v`` also the velocity parameters of :meth:`nodal_velocity`
        (one exchange for both on several ranks)."""
        if self.mirror is None:
            return
        if self.follow:
            self._ghosts(x, vol, rho, rho0_p, kappa_p, v)
            return
        mine = (None if self.layout is None else
                self.layout.complete_here(self.mirror, self.reach))
        sf = approx.shape_at(self.mirror if mine is None else self.mirror[mine], x, vol, None)
        self._mirror_sf, self._mine = sf, mine
        p = fluid.tait_pressure(rho, rho0_p, kappa_p, self.gamma)
        pm = interpolate(sf.indptr, sf.indices, sf.N,
                         np.ascontiguousarray(p, dtype=float)[:, None])
        got = [pm, (np.diff(sf.indptr) > 0).astype(float)[:, None]]
        if v is not None:
            got.append(interpolate(sf.indptr, sf.indices, sf.N,
                                   np.ascontiguousarray(v, dtype=float)))
        got = self._shared(np.concatenate(got, axis=1))
        seen = got[:, 1] > 0.5
        pd = np.where(seen, got[:, 0] + self.rho0 * ((self.x - self.mirror) @ self.gravity),
                      0.0)
        self.rho = fluid.tait_density(pd, self.rho0, self.kappa, self.gamma)
        if v is not None:
            self._extend(got[:, 2:])

    def _ghosts(self, x, vol, rho, rho0_p, kappa_p, v) -> None:
        """The ghost nodes: the reflections of the particles within
        ``node_reach`` (twice the support: the mirror quadrature points'
        supports complete) across each wall and each edge or corner they
        are near, with the particle's volume, its pressure plus ``rho0
        g.(x_g - x_i)`` and its velocity parameters reflected
        (:meth:`nodal_velocity`).  The extended node set is the mirror image
        of the fluid's, so the walls are exact symmetry lines of the
        approximation, as they are of the flow: sliding along a wall changes
        nothing (fixed rows made that motion unstable at the bottom rows)."""
        groups = self._groups = self.mirror_groups(x, self.node_reach)
        src = np.concatenate([idx for idx, _ in groups])
        self.x = self.reflected(groups, x)
        self.n = len(src)
        self.vol = np.ascontiguousarray(vol[src] * self.weights(groups, self.x), dtype=float)
        self.rho = self._reflected_density(self.x, x, rho, src, rho0_p, kappa_p)
        if v is not None:
            self.v = self.reflected(groups, np.asarray(v, dtype=float), vectors=True)

    def ghost_count(self, x) -> int:
        """How many ghost nodes the particles ``x`` give (this rank's own,
        for the summary)."""
        if not self.follow:
            return self.n
        return int(sum(len(idx) for idx, _ in self.mirror_groups(x, self.node_reach)))

    def _shared(self, a) -> np.ndarray:
        """The mirror points' values on every rank: each rank's own rows
        (``_mine``) summed with zeros from the others (exact); ``a`` itself
        on one rank."""
        if self._mine is None:
            return a
        full = np.zeros((self.n,) + a.shape[1:])
        full[self._mine] = a
        return self.layout.allreduce(full)

    def nodal_velocity(self, v) -> np.ndarray:
        """The fluid's velocity parameters followed by the boundary nodes':
        prescribed, or for mirror nodes the extension of the interpolated
        velocity at their mirror point (:meth:`_extend`); ghost nodes take
        their particles' parameters reflected."""
        if self.follow and self._groups is not None:
            self.v = self.reflected(self._groups, np.asarray(v, dtype=float), vectors=True)
            return self.with_fixed(v, self.v)
        if self.mirror is not None and self._mirror_sf is not None:
            sf = self._mirror_sf
            self._extend(self._shared(interpolate(
                sf.indptr, sf.indices, sf.N, np.ascontiguousarray(v, dtype=float))))
        return self.with_fixed(v, self.v)

    def _extend(self, vm) -> None:
        """The mirror nodes' parameters from ``vm = sum_j N_j(x_m) v_j``:
        ``v_d = 2 v_w - vm`` (no slip, Morris et al. 1997 in Galerkin form;
        ``v_w`` the node's ``fixed_velocity``, 0 by default), ``2 v_w + vm``
        behind a corner or an edge of two walls (the extension across one
        wall extended across the other: the normal velocity of either wall
        vanishes on it up to the corner), ``2 v_w - vm`` again behind a box
        corner (odd three times), or ``vm - 2 (vm.n) n`` per wall normal
        (free slip: the reflection across each wall in turn)."""
        if self.mode == "freeslip":
            for k in range(self.normals.shape[1]):
                nrm = self.normals[:, k, :]
                vm = vm - 2.0 * (vm * nrm).sum(1)[:, None] * nrm
            self.v = vm
        else:
            vm = np.where(self.corner[:, None], vm, -vm)
            self.v = vm if self.v_wall is None else 2.0 * self.v_wall + vm

    def with_fixed(self, a, fixed) -> np.ndarray:
        """A fluid-particle array followed by the boundary nodes' values."""
        return np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float), fixed]))

    def mirror_groups(self, x, reach: float) -> list:
        """:func:`gsph.mirror.groups` of this case's planes and corners."""
        if self.keep is None:
            return mirror.groups(self.planes, self.corners, x, reach)
        w = []
        groups = mirror.groups(self.planes, self.corners, x, reach, self.keep, w)
        # the weights of these groups, for :meth:`weights` (one evaluation of the rule)
        self._weighed = (groups, np.concatenate(w) if w else np.zeros(0))
        return groups

    def reflected(self, groups, a, vectors: bool = False) -> np.ndarray:
        """Positions (``vectors=False``) or velocity parameters at the rows
        of ``groups`` reflected across their planes (:mod:`gsph.mirror`)."""
        if not vectors:
            return mirror.reflect_points(self.planes, groups, a)
        return mirror.reflect_velocities(self.planes, self.plane_v, self.mode, groups, a)

    def mirror_points(self, x, rho, mass, rho0_p, kappa_p, reach: float):
        """Reflections of the fluid particles within ``reach`` of a mirror
        line or plane, and across each of the planes of every edge or corner
        the particle is near (:meth:`mirror_groups`): positions, weights
        (the particles' volumes), densities (the particle's pressure plus
        ``rho0 g.(x_g - x_i)``, through the inverse of (64)) and the source
        particles."""
        return self.mirror_set(x, rho, mass, rho0_p, kappa_p, reach)[1:]

    def mirror_set(self, x, rho, mass, rho0_p, kappa_p, reach: float, rows=None):
        """:meth:`mirror_points` with their groups first; ``rows``: of the
        particles ``x[:rows]`` only (this rank's own, for sums over ranks)."""
        d = x.shape[1]
        if not self.planes:
            return [], np.zeros((0, d)), np.zeros(0), np.zeros(0), np.zeros(0, dtype=int)
        groups = self.mirror_groups(x if rows is None else x[:rows], reach)
        return (groups,) + self._mirror_points(groups, x, rho, mass, rho0_p, kappa_p)

    @property
    def ghost_groups(self):
        """The ghost nodes' (rows, planes) groups of the last evaluation, in
        the order of their columns (None: fixed rows)."""
        return self._groups if self.follow else None

    def _mirror_points(self, groups, x, rho, mass, rho0_p, kappa_p):
        xg = self.reflected(groups, x)
        src = np.concatenate([idx for idx, _ in groups])
        rg = self._reflected_density(xg, x, rho, src, rho0_p, kappa_p)
        return xg, mass[src] / rho[src] * self.weights(groups, xg), rg, src

    def weights(self, groups, xg) -> np.ndarray | float:
        """The case's weights of the reflections ``xg`` of ``groups``
        (``mirror_keep``: walls of any angle, blended at ties), else 1."""
        if self.keep is None:
            return 1.0
        if self._weighed is not None and self._weighed[0] is groups:
            return self._weighed[1]
        return np.asarray(self.keep(xg, [(chain, len(idx)) for idx, chain in groups]),
                          dtype=float)

    def _reflected_density(self, xg, x, rho, src, rho0_p, kappa_p) -> np.ndarray:
        """The density at ``xg`` of the pressure of particle ``src`` plus
        ``rho0 g.(x_g - x_i)`` (the hydrostatic difference), by (64)."""
        r0, kap = rho0_p[src], kappa_p[src]
        p = fluid.tait_pressure(rho[src], r0, kap, self.gamma)
        pg = p + r0 * ((xg - x[src]) @ self.gravity)
        return fluid.tait_density(pg, r0, kap, self.gamma)

    def mirror_forces(self, approx, x, rho, vn, nodes, cfg, gravity, f) -> None:
        """Quadrature of the extended domain, added to ``f``: the stress of
        the extended field and the body force at the reflections of the
        particles near a wall, so the fluid nodes' functions are integrated
        over their whole support (the wall traction of (44) in volume form)."""
        if not self.planes:
            return
        groups = self.mirror_groups(x, cfg.cutoff)
        xg, wg, rg, src = self._mirror_points(groups, x, rho, nodes.mass, nodes.rho0,
                                              nodes.kappa)
        if not len(xg):
            return
        sfg = approx.shape_at(xg, x, nodes.mass / rho, self)
        mug = nodes.mu[src] if self.mode != "freeslip" else np.zeros(len(src))
        mug = np.asarray(mug, dtype=float)
        fg, _, _ = for_dim(xg.shape[1]).galerkin_forces_materials(
            sfg.indptr, sfg.indices, sfg.N, *sfg.grads, wg, rg, vn, nodes.rho0[src],
            nodes.kappa[src], cfg.gamma, mug, *(float(c) for c in gravity),
            nodes.n + self.n, cfg.zeta_per_rho, cfg.p_back)
        f += fg
        if self.mode == "noslip":
            self._no_slip_body_force(groups, sfg, wg, rg, nodes.rho0[src], rho, nodes,
                                     np.asarray(gravity, dtype=float), f)

    def _no_slip_body_force(self, groups, sf, wg, rg, r0, rho, nodes, g, f) -> None:
        """No slip: the body force of the extended domain that the extended
        fields balance, so that its quadrature stands for the wall traction
        alone.  Behind a wall reflected by ``R`` the velocity is ``s v(R x)``
        (``s = -1`` behind one wall, ``+1`` behind an edge), so its viscous
        term and its acceleration are ``s`` times the fluid's, which differ
        by ``grad p - rho g``; the pressure continued hydrostatically has the
        gradient ``R grad p + rho0 (I - R) g``; their balance is ``g_ext =
        (R - s I) grad p / rho + (I - R + s I) g`` (the inertia cancels).  Along a
        channel (no pressure gradient along the wall) the body force's
        component along the wall reverses: kept, it drove the Poiseuille
        channel's first rows 30 % fast.  In a tank at rest it is ``g``
        itself.  ``grad p`` is the fluid's, from the linear-MLS gradient of
        the nodes' pressures at the mirror point, ``R (grad p_ext - rho0
        (I - R) g)``."""
        dg = self.no_slip_gravity(groups, sf, wg, rg, r0, rho, nodes, g)
        rows = csr_rows(sf.indptr)
        share = sf.N * (wg * rg)[rows]
        for c in range(len(g)):
            f[:, c] += np.bincount(sf.indices, share * dg[rows, c], minlength=f.shape[0])

    def no_slip_gravity(self, groups, sf, wg, rg, r0, rho, nodes, g) -> np.ndarray:
        """``g_ext - g`` at the mirror points of ``groups`` (functions ``sf``,
        weights ``wg``, densities ``rg``, reference densities ``r0``):
        the no-slip wall's extra body force of :meth:`_no_slip_body_force`."""
        d = len(g)
        p = np.concatenate([fluid.tait_pressure(rho, nodes.rho0, nodes.kappa, self.gamma),
                            fluid.tait_pressure(self.rho, self.rho0, self.kappa, self.gamma)])
        p = np.ascontiguousarray(p[:, None])
        gp_ext = np.column_stack([interpolate(sf.indptr, sf.indices, dN, p)[:, 0]
                                  for dN in sf.grads])
        eye, dg, at = np.eye(d), np.empty((len(wg), d)), 0
        for idx, chain in groups:
            R = eye
            for k in chain:
                nrm = np.asarray(self.planes[k][1], float)
                R = (eye - 2.0 * np.outer(nrm, nrm)) @ R
            s = (-1.0) ** len(chain)
            m = slice(at, at + len(idx))
            gp = (gp_ext[m] - r0[m, None] * ((eye - R) @ g)) @ R       # R symmetric
            dg[m] = gp @ (R - s * eye) / rg[m, None] + (eye - R + s * eye) @ g - g
            at += len(idx)
        return dg


def make_boundary_nodes(case, cfg, gravity, periodic, layout=None):
    """The case's boundary nodes under ``cfg.wall_nodes``, or the null object."""
    n = len(case.fixed_position) if cfg.wall_nodes != "none" else 0
    if not n:
        return NoBoundaryNodes(cfg.dim)
    b = BoundaryNodes(case, cfg.wall_nodes, n, cfg.rho0, cfg.kappa, cfg.gamma, gravity,
                      cfg.dim, follow=cfg.wall_nodes_ghosts, node_reach=2.0 * cfg.cutoff)
    b.wrap(periodic)
    if layout is not None:
        b.distribute(layout, cfg.cutoff)
    return b
