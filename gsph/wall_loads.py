"""Wall loads: the force each wall applies to the fluid, from the wall model itself.

The force on a wall is minus the force the wall model puts on the fluid
nodes; its contributions (*point loads*), each at a point of the wall with
a width along it, are

- **Lennard-Jones walls** (111)-(113): the reaction ``-F_jk`` on each wall
  particle ``k`` (:mod:`gsph.lennard_jones`), its width the particles'
  spacing;
- **boundary nodes** (ghost nodes, :mod:`gsph.boundary`): their columns
  are not unknowns, so the share ``c_kd = -sigma_k grad N_d(x_k) W_k +
  N_d(x_k) rho_k g W_k`` (67)-(68) of the fluid's quadrature points ``k``
  that lands on a boundary node ``d`` is what the fluid nodes miss; and the
  extended domain's quadrature points (the mirror points, the wall traction
  of (44) in volume form) add their share on the fluid columns.  The force
  on the fluid is ``-sum c_kd`` plus the mirror points' fluid shares, each
  at its quadrature point with the width of its particle.  With the
  partition of unity ``sum_j N_j = 1`` over fluid and boundary nodes this is
  ``sum_i f_i`` minus the weight the fluid rows carry: the identity the tests
  check.  A contribution across a corner (two walls) is split between them
  along their normals;
- **the projection** (``-gsph_scheme projection``): the pressure at the
  points of its wall flux, ``p(x_s)`` over the wetted length each stands
  for (:meth:`gsph.projection_scheme.ProjectionScheme.wall_loads`).

Walls are the case's mirror planes, named by the side of the box they
bound (``xmin`` ... ``zmax``; ``wall<k>`` for a slanted plane); a wall
particle on none of them belongs to ``other``.  A *sensor* is a square
patch (a segment in 2D) of one wall: its reading is the mean normal
traction over the patch, ``p = sum_l a_l F_l . n / |patch|``, ``a_l`` the
part of load ``l``'s width inside the patch, ``n`` the wall normal into the
fluid (so a pushing fluid reads positive).  In 2D a force is per unit depth.
"""
from __future__ import annotations

import numpy as np

from . import fluid, mirror
from .lennard_jones import wall_forces
from .neighbors import neighbor_lists
from .shape_functions import csr_rows

AXES = "xyz"


def wall_names(planes, dim: int) -> list[str]:
    """``xmin``, ``ymax``, ... for planes whose normal is an axis (the
    normal into the fluid ``+x`` bounds the fluid at its smallest x), else
    ``wall<k>``; then ``other``, the wall particles on no plane."""
    names = []
    for k, plane in enumerate(planes):
        nrm = np.asarray(plane[1], float)
        a = int(np.argmax(np.abs(nrm)))
        axis = abs(abs(nrm[a]) - 1.0) < 1e-9
        name = f"{AXES[a]}{'min' if nrm[a] > 0 else 'max'}" if axis else f"wall{k}"
        names.append(name if name not in names else f"{name}{k}")
    return names + ["other"]


def planes_through(planes, x, tol: float, normals=None, margin=None) -> list[tuple]:
    """For each point of ``x``, the planes (indices) it lies on within
    ``tol``, inside their extents widened by ``margin`` (default ``tol``)
    and, given ``normals``, facing the same side: a wall particle's normal
    within 72 degrees of the plane's."""
    margin = tol if margin is None else margin
    on = np.zeros((len(x), len(planes)), dtype=bool)
    for k, plane in enumerate(planes):
        p0, nrm, ext = np.asarray(plane[0], float), np.asarray(plane[1], float), plane[2]
        m = np.abs((x - p0) @ nrm) < tol
        if normals is not None:
            m &= normals @ nrm > 0.3
        if ext is not None:
            for t, (t0, t1) in zip(mirror.along(x - p0, nrm), mirror.extents(ext, x.shape[1])):
                m &= (t > t0 - margin) & (t < t1 + margin)
        on[:, k] = m
    return [tuple(np.where(row)[0]) for row in on]


class PointLoads:
    """Forces on the fluid at points of the walls: ``x`` (m, dim), ``force``
    (m, dim), ``chain`` (m,) indices into ``chains`` (tuples of planes),
    ``width`` (m,) along the wall."""

    def __init__(self, dim: int):
        self.dim = dim
        self.parts: list[tuple] = []
        self.chains: list[tuple] = []
        self._joined = None          # the parts concatenated, once per set of parts

    def chain_ids(self, chains) -> np.ndarray:
        ids = []
        for c in chains:
            c = tuple(int(k) for k in c)
            if c not in self.chains:
                self.chains.append(c)
            ids.append(self.chains.index(c))
        return np.asarray(ids, dtype=int)

    def add(self, x, force, chains, width) -> None:
        if len(x):
            self.parts.append((np.asarray(x, float), np.asarray(force, float),
                               self.chain_ids(chains), np.broadcast_to(width, (len(x),))))
            self._joined = None

    def arrays(self):
        d = self.dim
        if not self.parts:
            return np.zeros((0, d)), np.zeros((0, d)), np.zeros(0, int), np.zeros(0)
        if self._joined is None:
            self._joined = tuple(np.concatenate(a) for a in zip(*self.parts))
        return self._joined


def by_wall(loads: PointLoads, planes, n_walls: int) -> np.ndarray:
    """The sum of the loads on each wall (n_walls, dim): a load on one
    plane to it, across two or three planes split along their normals,
    on none to ``other`` (the last row)."""
    x, F, chain, _ = loads.arrays()
    out = np.zeros((n_walls, loads.dim))
    for cid, c in enumerate(loads.chains):
        total = F[chain == cid].sum(0)
        if len(c) == 0:
            out[-1] += total
        elif len(c) == 1:
            out[c[0]] += total
        else:
            for k in c:
                nrm = np.asarray(planes[k][1], float)
                out[k] += (total @ nrm) * nrm
    return out


def patch_forces(loads: PointLoads, planes, sensors) -> np.ndarray:
    """The normal force on the fluid over each sensor's patch: for sensor
    ``(plane k, centre, size)`` the sum of ``a_l F_l . n_k`` over the loads
    on plane ``k``, ``a_l`` the part of a load's width (a square of that
    side in 3D) inside the patch."""
    x, F, chain, width = loads.arrays()
    out = np.zeros(len(sensors))
    for s, (k, centre, size) in enumerate(sensors):
        nrm = np.asarray(planes[k][1], float)
        on = np.array([k in c for c in loads.chains], dtype=bool)[chain]
        if not on.any():
            continue
        frac = np.ones(int(on.sum()))
        half = 0.5 * width[on]
        for t in mirror.along(x[on] - centre, nrm):      # the centre at t = 0
            lo = np.maximum(t - half, -0.5 * size)
            hi = np.minimum(t + half, 0.5 * size)
            frac *= np.clip(hi - lo, 0.0, None) / (2.0 * half)
        out[s] = float((frac * (F[on] @ nrm)).sum())
    return out


def lennard_jones_loads(walls, chains, spacing: float, x, vmove, mass, loads) -> None:
    """The reactions of the wall particles (the force on the fluid, as
    the loads are) to the particles ``x`` moving with ``vmove``, periodic
    images of the walls included."""
    if not walls.n or not len(x):
        return
    wx, wn, wv, src = walls.x, walls.normal, walls.v, np.arange(walls.n)
    if walls.periodic is not None:
        wx, src = walls.periodic.extend(wx, walls.r0)
        wn, wv = wn[src], wv[src]
    x = np.ascontiguousarray(x)
    ip, ind = neighbor_lists(x, wx, walls.r0)
    _, _, R = wall_forces(ip, ind, x, np.ascontiguousarray(vmove), np.ascontiguousarray(mass),
                          np.ascontiguousarray(wx), np.ascontiguousarray(wn),
                          np.ascontiguousarray(wv), walls.r0, walls.A, walls.switch,
                          walls.friction, True)
    hit = np.where(R.any(1))[0]
    loads.add(wx[hit], -R[hit], [chains[src[k]] for k in hit], spacing)


def cauchy_stress(L, p, mu, zeta_div):
    """The Newtonian stress (60)-(62) on arrays of points: ``sigma = -p I +
    2 mu d' + zeta div(v) I``, ``d = (L + L^T)/2`` and its deviator ``d' =
    d - tr(d)/dim I`` (61); ``zeta_div``: ``zeta div(v)`` per point."""
    dim = L.shape[1]
    d = 0.5 * (L + np.transpose(L, (0, 2, 1)))
    tr = np.trace(d, axis1=1, axis2=2)
    eye = np.eye(dim)[None]
    return ((-p + zeta_div)[:, None, None] * eye
            + 2.0 * mu[:, None, None] * (d - (tr / dim)[:, None, None] * eye))


def point_shares(sf, vn, p, mu, zeta_per_rho, rho, w, g, extra_g=None):
    """Per CSR entry (point k, node j) the share ``-sigma_k grad N_j(x_k) W_k +
    N_j(x_k) rho_k (g + extra_g_k) W_k`` of (67)-(68), with the stress of
    :func:`cauchy_stress` from the velocity gradient ``L_k = sum_j v_j (x)
    grad N_j(x_k)`` (31)/(62).  Returns (rows, shares (nnz, dim))."""
    dim = vn.shape[1]
    dN = np.stack(sf.grads, axis=1)
    nq = len(sf.indptr) - 1
    rows = csr_rows(sf.indptr)
    L = np.zeros((nq, dim, dim))
    for a in range(dim):
        for b in range(dim):
            L[:, a, b] = np.bincount(rows, vn[sf.indices, a] * dN[:, b], minlength=nq)
    div = np.trace(L, axis1=1, axis2=2)
    sigma = cauchy_stress(L, p, mu, zeta_per_rho * rho * div)
    body = rho[:, None] * (g[None, :] if extra_g is None else g[None, :] + extra_g)
    share = (-np.einsum("kab,kb->ka", sigma[rows], dN) * w[rows, None]
             + (sf.N * w[rows])[:, None] * body[rows])
    return rows, share


def boundary_node_loads(approx, b, cfg, nodes, nr: int, gravity, loads) -> None:
    """The boundary nodes' loads (module doc) of this rank's own points
    ``nodes.x[:nr]`` (their sums over the ranks are the whole's)."""
    g = np.asarray(gravity, float)
    x = approx.wrap(nodes.x)
    rho, mass, vol = nodes.rho, nodes.mass, nodes.mass / nodes.rho
    n = len(x)
    with b.kept():
        b.update_mirror(approx, x, vol, rho, nodes.rho0, nodes.kappa, nodes.v)
        vn = b.nodal_velocity(nodes.v)
        node_chain = [c for idx, c in b.ghost_groups for _ in range(len(idx))]
        # the fluid's points near a wall: those whose support holds boundary nodes
        near = np.unique(np.concatenate([idx for idx, _ in b.mirror_groups(x[:nr], cfg.cutoff)]
                                        + [np.zeros(0, int)])).astype(int)
        if len(near):
            sf = approx.shape_at(x[near], x, vol, b)
            p = fluid.tait_pressure(rho[near], nodes.rho0[near], nodes.kappa[near],
                                    cfg.gamma) + cfg.p_back
            rows, share = point_shares(sf, vn, p, nodes.mu[near], cfg.zeta_per_rho,
                                       rho[near], vol[near], g)
            bnd = sf.indices >= n
            chains = [node_chain[d - n] for d in sf.indices[bnd]]
            _add_grouped(loads, x[near][rows[bnd]], -share[bnd], chains,
                         vol[near][rows[bnd]] ** (1.0 / x.shape[1]), rows[bnd])
        groups, xg, wg, rg, src = b.mirror_set(x, rho, mass, nodes.rho0, nodes.kappa,
                                               cfg.cutoff, rows=nr)
        if len(xg):
            sfg = approx.shape_at(xg, x, vol, b)
            pg = fluid.tait_pressure(rg, nodes.rho0[src], nodes.kappa[src],
                                     cfg.gamma) + cfg.p_back
            mug = (np.zeros(len(src)) if b.mode == "freeslip" else
                   np.asarray(nodes.mu[src], float))
            dg = (b.no_slip_gravity(groups, sfg, wg, rg, nodes.rho0[src], rho, nodes, g)
                  if b.mode == "noslip" else None)
            rows, share = point_shares(sfg, vn, pg, mug, cfg.zeta_per_rho, rg, wg, g, dg)
            fl = sfg.indices < n
            per_point = np.stack([np.bincount(rows[fl], share[fl, c], minlength=len(xg))
                                  for c in range(x.shape[1])], axis=1)
            chains = [c for idx, c in groups for _ in range(len(idx))]
            loads.add(xg, per_point, chains, wg ** (1.0 / x.shape[1]))


def _add_grouped(loads, x, force, chains, width, point) -> None:
    """One load per (point, chain) from per-entry ``force``: the entries of
    a point summed by the chain of their boundary node."""
    if not len(x):
        return
    ids = loads.chain_ids(chains)
    key = point * (len(loads.chains) + 1) + ids
    uniq, first, inv = np.unique(key, return_index=True, return_inverse=True)
    summed = np.stack([np.bincount(inv, force[:, c], minlength=len(uniq))
                       for c in range(force.shape[1])], axis=1)
    loads.add(x[first], summed, [loads.chains[i] for i in ids[first]], width[first])
