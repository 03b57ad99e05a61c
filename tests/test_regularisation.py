"""The stabilisers of linear MLS: the switch's two measures, the delta-SPH
density diffusion, the particle shift, the lumped-mass bound and the wall
force with boundary nodes; each against an identity that holds to
round-off or a property a wrong sign or a lost term breaks.  Every term
of the delta-SPH diffusion, the shift and its transport terms, the bulk
viscosity and the lumped-mass floor also against a plain double loop of
its formula on a jittered block with free surfaces, to 1e-12, where 2 % on
any coefficient fails."""
import numpy as np

from conftest import make_sim

from gsph import diffusion, shifting
from gsph.generated import stabilisers2
from gsph.kernels import KERNELS
from gsph.lennard_jones import distribute
from gsph.neighbors import neighbor_lists
from gsph.shape import shape_functions

DX = 0.1
H = 1.3 * DX
KID = KERNELS["cubic"]


def block(nx=12, ny=12, jitter=0.0, seed=0):
    g = (np.arange(nx) + 0.5) * DX
    gy = (np.arange(ny) + 0.5) * DX
    X, Y = np.meshgrid(g, gy)
    x = np.column_stack([X.ravel(), Y.ravel()])
    x += jitter * DX * np.random.default_rng(seed).uniform(-1, 1, x.shape)
    return x, np.full(len(x), DX * DX)


def mls(x, vol, xq=None, h=H, **kw):
    xq = x if xq is None else xq
    ip, ind = neighbor_lists(xq, x, 2 * h)
    return shape_functions(xq, x, vol, ip, ind, h, KID, "mls", "rkpm", **kw)


# ----------------------------------------------------------------- the switch
def test_condition_measure_does_not_depend_on_h():
    """The unit-diagonal condition number: on a full lattice it is the same
    for every h (no fallback at 1.5 in the interior, for h = 1.3, 1.6 and
    2 dx), and a nearly collinear set is caught whatever h."""
    for hdx in (1.3, 1.6, 2.0):
        x, vol = block(16, 16)
        centre = np.array([[0.8, 0.8]])
        sf = mls(x, vol, centre, h=hdx * DX, cond_max=1.5)
        assert sf.fallback[0] == 0, hdx
        # one row of particles, jittered by 0.01 dx: nearly collinear
        row = np.column_stack([(np.arange(12) + 0.5) * DX,
                               0.01 * DX * np.random.default_rng(1).uniform(-1, 1, 12)])
        sr = mls(row, np.full(12, DX * DX), np.array([[0.6, 0.0]]), h=hdx * DX,
                 cond_max=20.0)
        assert sr.fallback[0] == 1, hdx


def test_gradient_bound_switches_to_shepard():
    """-gsph_mls_grad_max: a point whose MLS gradients exceed the bound gets
    the Shepard functions of the same weights (a partition of unity whose
    gradients sum to zero); a regular block stays MLS."""
    x, vol = block(10, 10)
    sf = mls(x, vol, grad_max=2.0)
    assert not sf.fallback.any()
    g = np.hypot(sf.dNx, sf.dNy) * H
    assert g.max() < 2.0                    # 1.5 at a corner (2026-12-15)
    # a thin strip two rows deep with a close pair: large MLS gradients
    xs = np.array([[i * DX, 0.0] for i in range(8)] + [[i * DX, 0.5 * DX] for i in range(8)]
                  + [[0.35, 0.02 * DX]])
    v = np.full(len(xs), DX * DX)
    free = mls(xs, v)
    bounded = mls(xs, v, grad_max=2.0)
    worst = np.argmax([np.abs(free.dNx[free.indptr[i]:free.indptr[i + 1]]).max()
                       for i in range(len(xs))])
    assert bounded.fallback[worst] == 1
    s = slice(bounded.indptr[worst], bounded.indptr[worst + 1])
    assert abs(bounded.N[s].sum() - 1) < 1e-13
    assert abs(bounded.dNx[s].sum()) * H < 1e-12 and abs(bounded.dNy[s].sum()) * H < 1e-12
    assert np.hypot(bounded.dNx[s], bounded.dNy[s]).max() < np.hypot(
        free.dNx[s], free.dNy[s]).max()


# -------------------------------------------------------- density diffusion
def _diffusion(x, vol, rho, slope=None, gravity=(0.0, -9.81), nr=None):
    sf = mls(x, vol)
    n = len(x)
    rho0 = np.full(n, 1000.0)
    slope = np.zeros(n) if slope is None else slope
    g = np.asarray(gravity)
    G = diffusion.density_gradients(sf, x, rho, rho0, slope, g, (0.0, 0.0))
    return diffusion.density_diffusion(sf, x, rho, vol, rho0, slope, g, G,
                                       n if nr is None else nr, H, KID, 0.1, 20.0, (0.0, 0.0))


def test_diffusion_vanishes_for_a_linear_field_on_a_truncated_block():
    """Antuono's renormalised term is zero for a linear density over any
    neighbourhood, the block's edges and corners included (the MLS gradient
    is exact there), to round-off; a plain kernel Laplacian is not."""
    x, vol = block(12, 12, jitter=0.2)
    rho = 1000.0 + 3.0 * x[:, 0] - 7.0 * x[:, 1]
    D = _diffusion(x, vol, rho)
    assert np.abs(D).max() < 1e-9           # ~1e-11 measured; the linear part is 0.7 per m
    # the sign of diffusion: a particle below its neighbours' density rises
    rho2 = np.full(len(x), 1000.0)
    k = 6 * 12 + 6
    rho2[k] = 990.0
    D2 = _diffusion(x, vol, rho2)
    assert D2[k] > 0
    assert np.all(D2[[k - 1, k + 1, k - 12, k + 12]] < 0)     # its nearest neighbours fall


def test_diffusion_conserves_the_volume_weighted_sum():
    """psi_ij = psi_ji and grad_i W_ij = -grad_j W_ji: sum_i V_i D_i = 0."""
    x, vol = block(12, 12, jitter=0.3, seed=2)
    rho = 1000.0 + np.random.default_rng(3).normal(0, 2.0, len(x))
    D = _diffusion(x, vol, rho)
    assert np.abs(D).max() > 1.0
    assert abs((vol * D).sum()) < 1e-12 * (vol * np.abs(D)).sum()


def test_hydrostatic_part_is_subtracted():
    """A tank at rest: the linear part of the Tait hydrostatic density (65)
    cancels either way; its curvature does not, and the subtraction takes
    most of what it leaves."""
    from gsph import fluid
    x, vol = block(12, 12, jitter=0.1)
    kappa = fluid.tait_kappa(1000.0, 20.0, 7.0)
    H0 = 1.2
    rho = fluid.hydrostatic_density(x[:, 1], H0, 1000.0, kappa, 7.0, 9.81)
    slope = diffusion.hydrostatic_slopes(rho, np.full(len(x), 1000.0),
                                         np.full(len(x), kappa), 7.0)
    with_h = _diffusion(x, vol, rho, slope)
    without = _diffusion(x, vol, rho)
    # 0.045 against 0.277 kg/(m^3 s) measured (2026-12-15)
    assert np.abs(with_h).max() < 0.3 * np.abs(without).max()



def _ghost_diffusion(x, vol, rho, src, ghosts: bool):
    """D of the fluid rows of ``x`` (a wall y = 0 under them) by
    :class:`gsph.regularisation.Regularisation`, the reflections of the
    particles ``src`` as ghost nodes with their particles' densities."""
    from types import SimpleNamespace as NS

    from gsph import fluid
    from gsph.regularisation import Regularisation
    n = len(x)
    xg = x[src] * [1.0, -1.0]
    cfg = NS(h=H, dim=2, gamma=7.0, kernel_id=KID, c0=20.0, cutoff=2 * H)
    opts = {"delta": 0.1, "delta_hydrostatic": True, "delta_ghosts": ghosts, "shift": 0.0,
            "shift_surface": 0.75, "shift_close": 0.2, "hdx": H / DX}
    approx = NS(periodic=None, with_boundary_nodes=lambda xx, vv, b: (
        np.concatenate([xx, b.x]), np.concatenate([vv, b.vol])))
    reg = Regularisation(cfg, opts, approx, NS(n=0, present=False), np.zeros(2),
                         lambda val, op: val)
    nodes = NS(rho=rho, rho0=np.full(n, 1000.0), kappa=np.full(n, fluid.tait_kappa(
        1000.0, 20.0, 7.0)), mass=vol * rho, n=n, n_own=n)
    b = NS(n=len(src), x=xg, vol=vol[src], rho=rho[src], ghost_groups=[(src, (0,))],
           planes=[((0.0, 0.0), (0.0, 1.0), None)], plane_v=[None])
    full, vfull = approx.with_boundary_nodes(x, vol, b)
    sf = mls(full, vfull, xq=x)
    slope = reg.slopes(nodes, b)
    G, L = reg.gradients(sf, x, nodes, None, slope, b)
    return reg.terms(sf, x, nodes, b, slope, G, L).drho


def test_ghost_nodes_in_the_diffusion_are_the_mirrored_domain():
    """``-gsph_delta_ghosts``: the diffusion next to a wall equals that of
    the domain mirrored across it (the ghosts' G their particles' reflected),
    to round-off, and conserves sum_i V_i D_i over the fluid (each pair
    across the wall has its mirror pair of opposite sign); over the
    truncated support (the ghosts left out) it differs."""
    x, vol = block(10, 8, jitter=0.25, seed=4)
    rho = 1000.0 + np.random.default_rng(6).normal(0, 2.0, len(x))
    src = np.where(x[:, 1] < 4 * H)[0]
    D = _ghost_diffusion(x, vol, rho, src, True)
    full = np.concatenate([x, x[src] * [1.0, -1.0]])
    want = _diffusion(full, np.concatenate([vol, vol[src]]),
                      np.concatenate([rho, rho[src]]), gravity=(0.0, 0.0), nr=len(x))
    assert np.abs(D).max() > 1.0
    assert rel(D, want) < 1e-12
    assert abs((vol * D).sum()) < 1e-12 * (vol * np.abs(D)).sum()
    truncated = _ghost_diffusion(x, vol, rho, src, False)
    assert rel(truncated, want) > 0.1


# ---------------------------------------------------------------- shifting
def test_concentration_gradient_and_shift_direction():
    """On a regular lattice grad C = 0 in the bulk; a particle pushed
    towards a neighbour is shifted back, away from it; the edge of the
    block is detected as a surface (div r / 2 < 0.75) and not shifted
    outwards."""
    x, vol = block(12, 12)
    k = 6 * 12 + 6
    sf = mls(x, vol)
    gc, gclose, lam = shifting.concentration_gradient(sf, x, vol, len(x), H, KID,
                                                      (0.0, 0.0), DX)
    assert np.abs(gc[k]).max() < 1e-10 and abs(lam[k] - 1) < 0.02
    edge = 6 * 12                           # the left edge, mid-height
    assert lam[edge] < 0.75
    x2 = x.copy()
    x2[k, 0] += 0.4 * DX                    # towards k + 1
    sf2 = mls(x2, vol)
    gc2, gclose2, lam2 = shifting.concentration_gradient(sf2, x2, vol, len(x2), H, KID,
                                                         (0.0, 0.0), DX)
    near = shifting.near_surface(sf2, lam2, len(x2), 0.75)
    assert near[edge] and near[edge + 1] and not near[k]
    us = shifting.shifting_velocity(gc2, gclose2, near, 1.0, H, 4.0)
    assert us[k, 0] < 0 and abs(us[k, 1]) < 1e-9
    assert np.linalg.norm(us, axis=1).max() <= 1.0 + 1e-12      # |u_s| <= U
    # at the surface only the anti-clustering part acts: no outward push
    assert np.abs(us[edge]).max() < 1e-12


def test_shift_does_not_push_into_walls():
    """Next to a wall particle, the component of u_s into the wall is
    removed and the component away from it is kept."""
    class Walls:
        n = 1
        present = True
        x = np.array([[0.0, 0.0]])
        normal = np.array([[0.0, 1.0]])

        def nearest_within(self, xq, reach):
            ip, ind = neighbor_lists(xq, self.x, reach)
            return self.normal, stabilisers2.nearest_of_rows(ip, ind, xq, self.x, reach)
    x = np.array([[0.0, 0.05], [0.0, 0.06]])
    us = np.array([[0.3, -0.2], [0.1, 0.4]])
    out = shifting.off_walls(us, x, Walls(), 2 * H)
    np.testing.assert_allclose(out, [[0.3, 0.0], [0.1, 0.4]])


# -------------------------------------------------- wall forces, lumped mass
def test_wall_force_reaches_the_fluid_whole_with_boundary_nodes():
    """(94) with boundary-node columns in the rows: the share of each wall
    force that fell on boundary nodes goes back to the fluid rows, so the
    total force on the fluid equals the sum of the pair forces."""
    x, vol = block(8, 8)
    nodes = np.column_stack([(np.arange(8) + 0.5) * DX, np.full(8, -0.5 * DX)])
    xs = np.concatenate([x, nodes])
    vs = np.concatenate([vol, np.full(8, DX * DX)])
    ip, ind = neighbor_lists(x, xs, 2 * H)
    sf = shape_functions(x, xs, vs, ip, ind, H, KID, "mls", "rkpm")
    Fb = np.zeros((len(x), 2))
    Fb[:8, 1] = np.linspace(1.0, 2.0, 8)           # the bottom row's wall forces
    f = np.zeros((len(xs), 2))
    distribute(sf.indptr, sf.indices, sf.N, Fb, f, len(x))
    assert not f[len(x):].any()
    np.testing.assert_allclose(f[:len(x)].sum(0), Fb.sum(0), rtol=1e-13)


# ------------------------------------ every term against a plain double loop
# The stabilisers' sums written out again from their docstrings (gsph/diffusion.py,
# gsph/shifting.py, (60), gsph/evaluation.py's guarded) over every pair of a
# jittered block, whose four sides are free surfaces: the library's terms agree
# to round-off, and each coefficient changed by 2 % in the plain loop misses them
# by far more than that, so the test pins every one.
TOL = 1e-12
FACTORS = ("delta", "two", "hydro", "G", "A", "R", "close", "power", "half_trace",
           "surface")


def cubic_w(dx, dy, h):
    """The cubic spline (18) and its gradient at x - x_j = (dx, dy)."""
    r = np.hypot(dx, dy)
    q, sig = r / h, 10.0 / (7.0 * np.pi * h * h)
    if q >= 2.0:
        return 0.0, 0.0, 0.0
    if q < 1.0:
        w, dq = sig * (1 - 1.5 * q * q + 0.75 * q ** 3), sig * (-3 * q + 2.25 * q * q)
    else:
        w, dq = sig * 0.25 * (2 - q) ** 3, -sig * 0.75 * (2 - q) ** 2
    return (w, dq / h * dx / r, dq / h * dy / r) if r > 0 else (w, 0.0, 0.0)


def reference(x, vol, rho, v, slope, g, sf, c0, delta, A, R, surface, f=None):
    """D, u_s, the transport terms, from the formulas; ``f`` scales one
    coefficient (name -> factor) for the sensitivity check."""
    f = dict.fromkeys(FACTORS, 1.0) | (f or {})
    n, h = len(x), H
    pairs = [[j for j in range(n) if j != i and np.hypot(*(x[j] - x[i])) < 2 * h]
             for i in range(n)]
    rows = [(sf.indices[sf.indptr[i]:sf.indptr[i + 1]], slice(sf.indptr[i], sf.indptr[i + 1]))
            for i in range(n)]

    def drh(i, j):
        return f["hydro"] * 0.5 * (slope[i] + slope[j]) * (g @ (x[j] - x[i]))

    G = np.zeros((n, 2))
    L = np.zeros((n, 2, 2))
    vhat = np.zeros((n, 2))
    for i, (cols, s) in enumerate(rows):
        for j, nx_, ny_, nj in zip(cols, sf.dNx[s], sf.dNy[s], sf.N[s]):
            G[i] += (rho[j] - rho[i] - drh(i, j)) * np.array([nx_, ny_])
            L[i] += np.outer(v[j], [nx_, ny_])
            vhat[i] += nj * v[j]
    D = np.zeros(n)
    gC, gclose, lam = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n)
    w_dx = cubic_w(DX, 0.0, h)[0]
    w_close = cubic_w(f["close"] * 0.5 * DX, 0.0, h)[0]
    p = 4.0 * f["power"]
    for i in range(n):
        for j in pairs[i]:
            d = x[j] - x[i]
            w, wx, wy = cubic_w(-d[0], -d[1], h)
            gw = np.array([wx, wy])
            psi = f["two"] * 2.0 * (rho[j] - rho[i] - drh(i, j)) * d / (d @ d) \
                - f["G"] * (G[i] + G[j])
            D[i] += psi @ gw * vol[j]
            gC[i] += vol[j] * (1.0 + f["R"] * R * (w / w_dx) ** p) * gw
            if w > w_close:
                gclose[i] += vol[j] * f["R"] * R * ((w / w_close) ** p - 1.0) * gw
            lam[i] += f["half_trace"] * 0.5 * vol[j] * (d @ gw)
    D *= f["delta"] * delta * h * c0
    U = np.hypot(vhat[:, 0], vhat[:, 1]).max()
    us = np.zeros((n, 2))
    clipped = np.zeros(n, bool)
    for i in range(n):
        near = any(lam[j] < f["surface"] * surface for j in [i, *pairs[i]])
        u = -f["A"] * A * h * U * (gclose[i] if near else gC[i])
        clipped[i] = np.hypot(*u) > U
        us[i] = u * U / np.hypot(*u) if clipped[i] else u
    grad_rho = G + slope[:, None] * g[None, :]
    return dict(drho=D + (grad_rho * us).sum(1), us=us,
                acc=np.einsum("iab,ib->ia", L, us), D=D, lam=lam, clipped=clipped,
                close=np.abs(gclose).sum(1) > 0)


def library(x, vol, rho, v, slope_on, g, c0, delta, A, R, surface):
    """The same terms by gsph.regularisation's own path (three-pass
    gradients, terms, rates), its parts given as the run gives them."""
    from types import SimpleNamespace as NS

    from gsph import fluid
    from gsph.regularisation import Regularisation
    n = len(x)
    kappa = fluid.tait_kappa(1000.0, c0, 7.0)
    cfg = NS(h=H, dim=2, gamma=7.0, kernel_id=KID, c0=c0, cutoff=2 * H)
    opts = {"delta": delta, "delta_hydrostatic": slope_on, "delta_ghosts": False, "shift": A,
            "shift_surface": surface, "shift_close": R, "hdx": H / DX}
    approx = NS(periodic=None, with_boundary_nodes=lambda xx, vv, b: (xx, vv))
    reg = Regularisation(cfg, opts, approx, NS(n=0, present=False), g, lambda val, op: val)
    nodes = NS(rho=rho, rho0=np.full(n, 1000.0), kappa=np.full(n, kappa), mass=vol * rho,
               n=n, n_own=n)
    sf = mls(x, vol)
    slope = reg.slopes(nodes)
    G, L = reg.gradients(sf, x, nodes, v, slope)
    terms = reg.terms(sf, x, nodes, None, slope, G, L)
    us, drho, acc = reg.rates(terms, v_hat(sf, v))
    lam = shifting.concentration_gradient(sf, x, vol, n, H, KID, (0.0, 0.0), DX, R)[2]
    return dict(us=us, drho=drho, acc=acc, D=terms.drho, lam=lam), sf, slope


def v_hat(sf, v):
    return np.array([sf.N[sf.indptr[i]:sf.indptr[i + 1]] @ v[sf.indices[sf.indptr[i]:
                                                                       sf.indptr[i + 1]]]
                     for i in range(len(sf.indptr) - 1)])


def rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def stabiliser_state(seed=5):
    from gsph import fluid
    x, vol = block(10, 9, jitter=0.3, seed=seed)
    # a pair closer than dx/2 at the left surface: the anti-clustering part
    x[4 * 10 + 1] = x[4 * 10] + [0.35 * DX, 0.05 * DX]
    rng = np.random.default_rng(seed)
    g = np.array([0.0, -9.81])
    c0 = 20.0
    kappa = fluid.tait_kappa(1000.0, c0, 7.0)
    rho = fluid.hydrostatic_density(x[:, 1], 1.0, 1000.0, kappa, 7.0, 9.81) \
        + rng.normal(0.0, 1.5, len(x))
    v = np.column_stack([0.4 * x[:, 0] - 0.2 * x[:, 1], 0.1 * x[:, 0] * x[:, 1]]) \
        + rng.normal(0.0, 0.05, x.shape)
    return x, vol, rho, v, g, c0


def test_stabiliser_terms_match_the_plain_loops():
    """delta h c0 sum psi . grad W V (with the hydrostatic part and the
    renormalising G), the shift u_s = -A h U grad C with its tensile and
    anti-clustering parts, the surface rows, the bound |u_s| <= U and the
    ALE transport terms grad rho . u_s and (grad v) u_s: to 1e-12."""
    x, vol, rho, v, g, c0 = stabiliser_state()
    delta, A, R, surface = 0.1, 4.0, 0.2, 0.75
    lib, sf, slope = library(x, vol, rho, v, True, g, c0, delta, A, R, surface)
    ref = reference(x, vol, rho, v, slope, g, sf, c0, delta, A, R, surface)
    assert slope.min() > 0
    # the state exercises every branch: surface rows, clipped and free shifts
    assert 0 < (ref["lam"] < surface).sum() < len(x) // 2
    assert 0 < ref["clipped"].sum() < len(x)
    assert ref["close"].sum() >= 2
    for k in ("D", "us", "drho", "acc", "lam"):
        assert rel(lib[k], ref[k]) < TOL, (k, rel(lib[k], ref[k]))


def test_each_stabiliser_coefficient_is_pinned():
    """Each coefficient of the plain loops changed by 2 % misses the
    library's terms by far more than the tolerance (the surface threshold,
    a comparison, by 10 %: it acts only on the rows it moves across)."""
    x, vol, rho, v, g, c0 = stabiliser_state()
    lib, sf, slope = library(x, vol, rho, v, True, g, c0, 0.1, 4.0, 0.2, 0.75)
    for name in FACTORS:
        ref = reference(x, vol, rho, v, slope, g, sf, c0, 0.1, 4.0, 0.2, 0.75,
                        {name: 1.02 if name != "surface" else 1.1})
        worst = max(rel(lib[k], ref[k]) for k in ("D", "us", "drho", "acc", "lam"))
        assert worst > 1e3 * TOL, (name, worst)


# ------------------- bulk viscosity and the lumped-mass floor in a real evaluation
def column_evaluation(seed=7, **opts):
    """One evaluation of a jittered dam-break column (free top and side,
    nx 8, three-pass path: grad N stored) at a random velocity field: the
    forces, row sums, accelerations, shape functions and constants."""
    sim = make_sim("dam_break", gsph_dam_break_nx=8, gsph_fused=0, gsph_delta=0,
                   gsph_shift=0, gsph_shape="mls", **opts)
    try:
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        rng = np.random.default_rng(seed)
        dx = sim.cfg.h / 1.3
        x += 0.2 * dx * rng.uniform(-1, 1, x.shape)
        v = rng.normal(0.0, 0.5, v.shape)
        rho = rho * (1.0 + 1e-3 * rng.normal(size=rho.shape))
        ev = sim.evaluate(x, v, rho, 0.0)
        return dict(f=np.array(ev.force), acc=np.array(ev.acceleration),
                    lumped=np.array(ev.lumped_mass), sf=ev.shape_particles, v=v,
                    rho=rho, mass=np.array(sim.mass), c0=sim.cfg.c0, h=sim.cfg.h)
    finally:
        sim.destroy()


def bulk_force(e, alpha):
    """The bulk stress zeta div(v) I, zeta = alpha rho c0 h, at each nodal
    quadrature point q (weight V_q = m_q/rho_q), in f_i -= sigma grad N_i(x_q) V_q."""
    sf, v = e["sf"], e["v"]
    f = np.zeros_like(v)
    for q in range(len(v)):
        s = slice(sf.indptr[q], sf.indptr[q + 1])
        cols, gx, gy = sf.indices[s], sf.dNx[s], sf.dNy[s]
        div = (v[cols, 0] * gx + v[cols, 1] * gy).sum()
        zeta = alpha * e["rho"][q] * e["c0"] * e["h"]
        f[cols, 0] -= zeta * div * gx * e["mass"][q] / e["rho"][q]
        f[cols, 1] -= zeta * div * gy * e["mass"][q] / e["rho"][q]
    return f


def test_bulk_viscosity_is_zeta_div_v_in_the_stress():
    """-gsph_bulk_viscosity alpha adds exactly the bulk stress's force to
    (67), and a = f/M_L takes it whole; 2 % on zeta misses by far."""
    alpha = 0.5
    e0, e1 = column_evaluation(), column_evaluation(gsph_bulk_viscosity=alpha)
    df = e1["f"] - e0["f"]
    ref = bulk_force(e1, alpha)
    assert rel(df, ref) < TOL, rel(df, ref)
    assert rel(e1["acc"] - e0["acc"], ref / e1["lumped"][:, None]) < TOL
    assert rel(df, bulk_force(e1, 1.02 * alpha)) > 1e3 * TOL


def test_lumped_floor_bounds_the_row_sums_in_the_acceleration():
    """-gsph_lumped_min b: a = f / max(M_L, b m) row by row (some rows
    bounded, the others as before); 2 % on b misses by far."""
    e0 = column_evaluation()
    ratio = e0["lumped"] / e0["mass"]
    b = float(np.quantile(ratio, 0.3))
    assert 0 < b < 1
    e = column_evaluation(gsph_lumped_min=b)
    bounded = e["lumped"] < b * e["mass"]
    assert 0 < bounded.sum() < len(bounded)
    np.testing.assert_array_equal(e["lumped"], e0["lumped"])     # the row sums stay
    ref = e["f"] / np.maximum(e["lumped"], b * e["mass"])[:, None]
    assert rel(e["acc"], ref) < TOL
    np.testing.assert_allclose(e["acc"][~bounded], e0["acc"][~bounded], rtol=1e-13)
    off = e["f"] / np.maximum(e["lumped"], 1.02 * b * e["mass"])[:, None]
    assert rel(e["acc"], off) > 1e3 * TOL
