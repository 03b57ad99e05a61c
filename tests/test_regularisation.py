"""The stabilisers of linear MLS: the switch's two measures, the delta-SPH
density diffusion, the particle shift, the lumped-mass bound and the wall
force with boundary nodes; each against an identity that holds to
round-off or a property a wrong sign or a lost term breaks."""
import numpy as np

from gsph import diffusion, forces, shifting
from gsph.kernels import KERNELS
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
        x = np.array([[0.0, 0.0]])
        normal = np.array([[0.0, 1.0]])

        def pairs_within(self, xq, reach):
            return (self.x, self.normal) + neighbor_lists(xq, self.x, reach)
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
    forces.distribute(sf.indptr, sf.indices, sf.N, Fb, f, len(x))
    assert not f[len(x):].any()
    np.testing.assert_allclose(f[:len(x)].sum(0), Fb.sum(0), rtol=1e-13)
