"""One evaluation of the discrete equations: the method's terms in order.

At a state (x, v^, rho) of a :class:`gsph.layout.NodeSet` (this rank's
particles, then their halo), :meth:`Evaluator.evaluate` computes, in the
order of method.md sections 1-8:

1. shape functions N, grad N at the particles and at the quadrature points
   (1)/(14)/(15), the quadrature of the variant (41)-(54);
2. grad v, the Cauchy stress (60)-(64) at the quadrature points and the
   internal and body forces (67)-(68), the row-sum masses (56); with
   ``-gsph_riemann``, the pair dissipation of :mod:`gsph.dissipation`;
3. the wall forces (111)-(113) spread by (94); with boundary nodes, the
   quadrature of the extended domain (the wall traction of (44));
4. the mass solve: consistent (35)/(42) with KSP, or lumped (56)/(58);
5. continuity by collocation (70) and the interpolated velocity (75) (or
   the nodal velocity, or XSPH (84)) the particles move with;
6. the stabilising terms of :mod:`gsph.regularisation` (density diffusion,
   particle shifting), if any.

Each step is a stage of :data:`STAGES` (``prepare`` the state, then
``interior`` 1, 2 and 5, ``dissipation`` 2's pair term, ``walls`` and
``boundary_nodes`` 3, ``mass`` 4, ``stabilisers`` 6), a method that reads
and fills one :class:`Record`; a new term goes into the stage of its step.
Steps 1-2 and the rates of 5 run in one compiled pass with nodal quadrature
(:mod:`gsph.generated.nodal2`, ``-gsph_fused``).  Only the owned rows leave;
the observers (the run's :class:`Statistics`) see each finished record.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import dissipation
from .checks import check_finite
from .monitor import timed
from .neighbors import neighbor_lists
from .ops import for_dim
from .regularisation import Regularisation, Terms
from .shape_functions import ShapeFunctions, csr_rows


@dataclass
class Evaluation:
    """Everything one RHS evaluation computed (kept for output and dt)."""
    shape_particles: ShapeFunctions
    interpolated_velocity: np.ndarray   # v^ (75)
    move_velocity: np.ndarray           # what dx/dt uses
    acceleration: np.ndarray
    density_rate: np.ndarray
    force: np.ndarray                   # F = f_int + f_ext + f_boundary
    lumped_mass: np.ndarray             # (56) row sums
    pressure_q: np.ndarray
    n_wall_contacts: int
    terms: Terms | None = None   # the regularisation's (the drift reuses them)
    #: the owned rows' velocity the wall forces (112) saw (gsph.sensors)
    wall_velocity: np.ndarray | None = None


#: the stages of :meth:`Evaluator.evaluate`, in the order of the module doc:
#: each a method ``_<name>`` of the evaluator that reads and fills the record
STAGES = ("prepare", "interior", "dissipation", "walls", "boundary_nodes", "mass",
          "stabilisers")


@dataclass
class Record:
    """What the stages of one evaluation hand on: the state they start from
    (``nodes``, ``t``) and the terms and rates as they are computed (this
    rank's rows first, then its halo's, until the owned rows are kept)."""
    nodes: object
    t: float
    x: np.ndarray | None = None          # positions in the periodic box
    vn: np.ndarray | None = None         # velocity parameters, boundary nodes' too
    slope: np.ndarray | None = None      # the stabilisers' hydrostatic slopes
    sfp: ShapeFunctions | None = None    # the particles' shape functions
    q: object = None                     # the quadrature points
    f: np.ndarray | None = None          # nodal forces (67)-(68), walls, boundary
    lumped: np.ndarray | None = None     # row sums (56)
    pq: np.ndarray | None = None         # the quadrature points' pressure (64)
    vhat: np.ndarray | None = None       # (75)
    vmove: np.ndarray | None = None      # what dx/dt uses
    drho: np.ndarray | None = None       # (70) and the stabilisers' terms
    G: np.ndarray | None = None          # the density gradient (delta-SPH, shift)
    L: np.ndarray | None = None          # the velocity gradient (shift)
    contacts: int = 0                    # wall contacts (111)-(113)
    wall_velocity: np.ndarray | None = None
    lumped_boundary: float = 0.0         # the boundary nodes' share of (56)
    acc: np.ndarray | None = None        # (35)/(42) or (56)/(58)
    terms: Terms | None = None           # the stabilisers' (the drift reuses them)


class Statistics:
    """An observer of the evaluations: how many, and the last one's MLS
    fallback fraction and boundary share of the row sums (summary.json)."""

    def __init__(self):
        self.n_evaluations = 0
        self.fallback_fraction = 0.0
        self.lumped_boundary = 0.0

    def seen(self, s: Record) -> None:
        nr = s.nodes.n_own
        self.n_evaluations += 1
        self.fallback_fraction = float(s.sfp.fallback[:nr].mean()) if nr else 0.0
        self.lumped_boundary = s.lumped_boundary


class Evaluator:
    """The terms of one evaluation (module doc) for one run's parts."""

    def __init__(self, cfg, opts: dict, approx, boundary, walls, quadrature,
                 consistent, gravity, qctx, table, allreduce=None):
        self.cfg, self.opts = cfg, opts
        self.approx, self.boundary, self.walls = approx, boundary, walls
        self.quadrature, self.consistent, self.qctx = quadrature, consistent, qctx
        self.gravity = gravity
        self.ops = for_dim(cfg.dim)
        self.regularisation = Regularisation(cfg, opts, approx, walls, gravity,
                                             allreduce or (lambda v, op: v))
        self.table = table          # the owned rows' KSP guess lives there
        self.last: Evaluation | None = None
        self.stats = Statistics()
        self.observers = [self.stats]   # each sees every finished evaluation
        self.guarded_fraction = 0.0     # rows whose row-sum mass was bounded
        self.lumped_ratio_min = np.inf  # min M_L / m over the run (this rank)
        self.shape_state = None     # (x, rho) the last shape functions belong to
        self.keep_shape_state = False   # set when the drift reuses them (leapfrog)

    def fused(self) -> bool:
        """Whether the one-pass nodal kernel runs (-gsph_fused, nodal
        quadrature; not with periodic images, whose columns are remapped)."""
        return (self.opts["fused"] and self.quadrature.name == "nodal"
                and self.approx.periodic is None)

    def materials(self, nodes, nq: int):
        """rho0, Tait constant and viscosity at ``nq`` quadrature points: the
        particles' own with nodal quadrature (which several fluids need),
        else the one fluid's."""
        if self.quadrature.name == "nodal":
            return nodes.rho0, nodes.kappa, nodes.mu
        c = self.cfg
        return (np.full(nq, c.rho0, dtype=float), np.full(nq, c.kappa, dtype=float),
                np.full(nq, c.mu, dtype=float))

    def particle_shape(self, x, nodes, gradients: bool = True) -> ShapeFunctions:
        return self.approx.shape_at(x, x, nodes.mass / nodes.rho, self.boundary,
                                    gradients=gradients)

    def evaluate(self, nodes, t: float) -> Evaluation:
        """The stages of :data:`STAGES` in turn at the state ``nodes`` and
        time ``t``; the observers see the finished record."""
        if self.opts.get("fault_rank", -1) >= 0:
            _planted_fault(self.opts["fault_rank"])
        check_finite(nodes.x, nodes.v, nodes.rho)      # else the searches fail obscurely
        s = Record(nodes, t)
        for name in STAGES:
            getattr(self, "_" + name)(s)
        self.last = Evaluation(s.sfp, s.vhat, s.vmove, s.acc, s.drho, s.f, s.lumped, s.pq,
                               s.contacts, s.terms, s.wall_velocity)
        for observer in self.observers:
            observer.seen(s)
        return self.last

    def _prepare(self, s: "Record") -> None:
        """The state as the terms take it: positions in the periodic box,
        the boundary nodes' values from it, their velocity parameters beside
        the particles', the hydrostatic slopes of the stabilisers."""
        nodes, b = s.nodes, self.boundary
        self._release_last()
        self.walls.at(s.t)
        self.shape_state = ((np.array(nodes.x), np.array(nodes.rho))
                            if nodes.columns is None and self.keep_shape_state else None)
        s.x = self.approx.wrap(nodes.x)
        b.update_mirror(self.approx, s.x, nodes.mass / nodes.rho, nodes.rho, nodes.rho0,
                        nodes.kappa, nodes.v)
        s.vn = b.with_fixed(nodes.v, b.v)
        s.slope = self.regularisation.slopes(nodes, b)

    def _interior(self, s: "Record") -> None:
        """1, 2 and 5: the shape functions and the quadrature (1)/(14)/(15),
        (41)-(54); the stress (60)-(64), the forces (67)-(68) and the row
        sums (56); the interpolated velocity (75), the motion velocity and
        the density rate (70); the stabilisers' field gradients.  With
        nodal quadrature in one compiled pass."""
        cfg, b, nodes, reg, g = self.cfg, self.boundary, s.nodes, self.regularisation, self.gravity
        x, v, rho, n = s.x, nodes.v, nodes.rho, nodes.n
        if self.fused():
            (s.sfp, s.f, s.lumped, s.pq, s.vhat, s.drho, s.G,
             s.L) = self.approx.nodal_pass(
                x, nodes.mass / rho, b, s.vn, rho, self.materials(nodes, n), g,
                gradients=self.opts["scheme"] in ("leapfrog", "projection"),
                slope=s.slope, grad_v=reg.shift > 0,
                diffusing=reg.diffusing(nodes, b)[:2] if reg.ghosts else None)
            s.q = self.quadrature.points(self.qctx, x, rho, nodes.mass, s.sfp)
            _, s.vmove, _ = self.motion(s.sfp, x, v, rho, nodes, s.vn,
                                        rates=(s.vhat, s.drho))
            return
        s.sfp = self.particle_shape(x, nodes)
        q = s.q = self.quadrature.points(self.qctx, x, rho, nodes.mass, s.sfp)
        with timed("gsph.forces"):
            r0q, kq, muq = self.materials(nodes, q.shape.n_points)
            s.f, s.lumped, s.pq = self.ops.galerkin_forces_materials(
                q.shape.indptr, q.shape.indices, q.shape.N, *q.shape.grads,
                q.weights, q.density, s.vn, r0q, kq, cfg.gamma, muq, *g,
                n + b.n, cfg.zeta_per_rho, cfg.p_back)
        s.vhat, s.vmove, s.drho = self.motion(s.sfp, x, v, rho, nodes, s.vn)
        s.G, s.L = reg.gradients(s.sfp, x, nodes, s.vn, s.slope, b)

    def _dissipation(self, s: "Record") -> None:
        """2: the Riemann pair dissipation between the particles
        (:mod:`gsph.dissipation`), added to the owned rows' forces."""
        eta = self.opts["riemann"]
        if eta <= 0:
            return
        nodes, cfg = s.nodes, self.cfg
        s.f[:nodes.n_own] += dissipation.forces(
            s.sfp, s.x, s.vn, nodes.mass / nodes.rho, nodes.rho, nodes.n_own, nodes.n,
            cfg.h, cfg.kernel_id, eta, cfg.c0, self.regularisation.periods())

    def _walls(self, s: "Record") -> None:
        """3: the wall particles' forces (111)-(113), spread by (94)."""
        nr = s.nodes.n_own
        s.contacts = self.walls.add_forces(s.x, s.vmove, s.nodes.mass, nr, s.sfp, s.f)
        s.wall_velocity = s.vmove[:nr]

    def _boundary_nodes(self, s: "Record") -> None:
        """3: with boundary nodes, the quadrature of the extended domain (the
        wall traction of (44)); their rows are not unknowns (their
        acceleration is 0), and their share of the row sums (56) completes
        (57).  The forces and row sums keep the owned rows from here."""
        nodes, b = s.nodes, self.boundary
        n, nr = nodes.n, nodes.n_own
        if b.n:
            with timed("gsph.forces"):
                b.mirror_forces(self.approx, s.x, nodes.rho, s.vn, nodes, self.cfg,
                                self.gravity, s.f)
        s.lumped_boundary = (float(s.lumped[n:].sum()) if nodes.columns is None else
                             _boundary_share(s.q, nr, n))
        s.f, s.lumped = s.f[:nr], s.lumped[:nr]

    def _mass(self, s: "Record") -> None:
        """4: ``M a = F``, consistent (35)/(42) or lumped (56)/(58); the rates
        keep the owned rows from here (the halo's were means to them)."""
        nr = s.nodes.n_own
        s.acc = self.solve_mass(s.q, s.f, s.lumped, s.nodes)
        if nr < s.nodes.n:
            s.vhat, s.vmove, s.drho = s.vhat[:nr], s.vmove[:nr], s.drho[:nr]
        self.table.ksp_guess = s.acc.copy()     # the next solve's guess, a state of its own

    def _stabilisers(self, s: "Record") -> None:
        """6: the density diffusion and the particle shift
        (:mod:`gsph.regularisation`) added to the rates."""
        reg = self.regularisation
        s.terms = reg.terms(s.sfp, s.x, s.nodes, self.boundary, s.slope, s.G, s.L)
        s.vmove, s.drho, s.acc = _added(reg.rates(s.terms, s.vhat), s.vmove, s.drho, s.acc)

    def _release_last(self) -> None:
        """The previous shape functions served the leapfrog's drift; let them
        go before the new ones are built (the largest per-particle arrays: two
        sets would be alive at the peak), and the rates the TS has copied
        already, as the forces (kept: the acceleration, the KSP guess and the
        leapfrog's kick; the motion velocity for the restart data; v^ and the
        row sums for the summary)."""
        last = self.last
        if last is not None:
            last.shape_particles = last.force = last.pressure_q = None
            last.density_rate = None

    def solve_mass(self, q, f, lumped, nodes) -> np.ndarray:
        """``M a = F``: consistent (35)/(42) by KSP, lumped (56) or physical (58)."""
        mtype, nr = self.opts["mass"], nodes.n_own
        if mtype == "consistent":
            with timed("gsph.mass.assemble"):
                qs = q.shape.fluid_columns(nodes.n)      # M_ff; M_fd a_d = 0
                self.consistent.assemble(qs.indptr, qs.indices, qs.N,
                                         q.density * q.weights, nodes.n, rows=nr,
                                         columns=nodes.columns, n_global=nodes.n_global,
                                         lumped=self.guarded(lumped, nodes.mass[:nr]))
            with timed("gsph.mass.solve"):
                return self.consistent.solve(f, self.table.ksp_guess)
        if mtype == "lumped":
            return f / self.guarded(lumped, nodes.mass[:nr])[:, None]
        return f / nodes.mass[:nr, None]

    def guarded(self, lumped, mass):
        """The row-sum masses (56) bounded below by ``-gsph_lumped_min``
        times the physical masses: with linear MLS a row sum can fall far
        under its particle's mass (0.10 of it in a jittered strip, where
        Shepard keeps >= 0.76), and ``a = f / M_L`` then amplifies the
        force as much.  The bound changes the accelerations only; the row
        sums themselves, and (57), stay as they are."""
        if len(mass):
            self.lumped_ratio_min = min(self.lumped_ratio_min, float((lumped / mass).min()))
        if self.opts["lumped_min"] <= 0:        # the default: no bound
            return lumped
        floor = self.opts["lumped_min"] * mass
        low = lumped < floor
        self.guarded_fraction = float(low.mean()) if len(low) else 0.0
        return np.where(low, floor, lumped)

    def motion(self, sfp, x, v, rho, nodes, vn=None, rates=None):
        """Interpolated velocity (75), the velocity the particles move with
        (-gsph_move: (75), nodal, or XSPH (84)) and the density rate (70),
        from the particle shape functions ``sfp``; ``vn``: ``v`` with the
        boundary nodes' parameters if at hand; ``rates``: (75) and (70) if
        already computed (the fused pass)."""
        b, cfg = self.boundary, self.cfg
        if vn is None:
            vn = b.nodal_velocity(v)
        with timed("gsph.rates"):
            if rates is not None:
                vhat, drho = rates
            else:
                vhat, drho = self.ops.particle_rates(sfp.indptr, sfp.indices, sfp.N,
                                                     *sfp.grads, vn, rho)
            move = self.opts["move"]
            if move == "interpolated":
                vmove = vhat
            elif move == "nodal":
                vmove = np.array(v)
            else:
                ip, ind = sfp.indptr, sfp.indices
                xs = b.with_fixed(x, b.x)
                vs = vn
                rs = b.with_fixed(rho, b.rho)
                ms = b.with_fixed(nodes.mass, b.rho * b.vol)
                per = self.approx.periodic
                if per is not None:      # pairs need the image positions
                    xs, src = per.extend(per.wrap(xs))
                    vs, rs, ms = (np.ascontiguousarray(a[src]) for a in (vs, rs, ms))
                    ip, ind = neighbor_lists(xs[:len(x)], xs, cfg.cutoff, cfg.box)
                vmove = self.ops.xsph_velocity(ip, ind, xs, vs, rs, ms, cfg.h,
                                             cfg.kernel_id, self.opts["xsph_eps"])
        return vhat, vmove, drho

    def drift(self, last: Evaluation, nodes, fresh: bool):
        """Motion velocity and density rate for the node set's velocity
        parameters with the shape functions and the stabilisers' terms of
        the evaluation ``last`` (at the same positions; built anew, and kept
        in ``last``, if they were values only or the halo is ``fresh``).
        Returns the owned rows."""
        sf, b = last.shape_particles, self.boundary
        if fresh:     # the mirror points' functions over the new node set too
            b.update_mirror(self.approx, self.approx.wrap(nodes.x), nodes.mass / nodes.rho,
                            nodes.rho, nodes.rho0, nodes.kappa, nodes.v)
            vn = b.with_fixed(nodes.v, b.v)
        else:
            vn = b.nodal_velocity(nodes.v)
        if fresh or sf is None or sf.dNx is None:
            sf = last.shape_particles = self.particle_shape(
                self.approx.wrap(nodes.x), nodes)
        vhat, vmove, drho = self.motion(sf, nodes.x, nodes.v, nodes.rho, nodes, vn)
        nr = nodes.n_own
        terms = last.terms
        if fresh and terms is not None:
            # the owned rows changed (a migration): the terms anew, at the same
            # positions and densities, with the velocity gradient of the
            # drift's parameters instead of the evaluation's
            reg, x = self.regularisation, self.approx.wrap(nodes.x)
            slope = reg.slopes(nodes, b)
            G, L = reg.gradients(sf, x, nodes, vn, slope, b)
            terms = last.terms = reg.terms(sf, x, nodes, b, slope, G, L)
        added = self.regularisation.rates(terms, vhat[:nr])
        vmove, drho, _ = _added(added, vmove[:nr], drho[:nr], None)
        return vmove, drho


def _planted_fault(rank: int) -> None:
    """-gsph_fault_rank: the error of the failure path's test, raised on
    that rank only, while the others go on to their next collective."""
    from petsc4py import PETSc
    if PETSc.COMM_WORLD.getRank() == rank:
        raise RuntimeError(f"planted fault on rank {rank} (-gsph_fault_rank)")


def _boundary_share(q, nr: int, n: int) -> float:
    """The boundary nodes' part of the row sums (56), ``sum_k rho_k W_k
    sum_d N_d(x_k)``, over this rank's own quadrature points (the first
    ``nr``, nodal quadrature): on several ranks, where the halo points'
    share is another rank's, the ranks' parts add up to the serial sum."""
    sf = q.shape
    ip = sf.indptr
    keep = sf.indices[:ip[nr]] >= n
    rows = csr_rows(ip[:nr + 1])
    per_point = np.bincount(rows[keep], weights=sf.N[:ip[nr]][keep], minlength=nr)
    return float((per_point * (q.density * q.weights)[:nr]).sum())


def _added(added, vmove, drho, acc):
    """The owned rows' rates with the regularisation's ``(move, drho, acc)``
    added (new arrays where a term is added: ``vmove`` may be ``v^`` itself)."""
    move, d, a = added
    if move is not None:
        vmove = vmove + move
    if d is not None:
        drho = drho + d
    if a is not None and acc is not None:
        acc = acc + a
    return vmove, drho, acc
