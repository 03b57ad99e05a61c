"""The stabilisers in 3D (gsph.generated.stabilisers3): the delta-SPH density
diffusion and the particle shift, each against an identity that holds to
round-off or a property a wrong sign, a lost component or a 2D constant
left in place breaks; and the 3D kernels on a 2D cloud extruded in z
against the 2D ones."""
import numpy as np
import pytest

from gsph import diffusion, fluid, shifting
from gsph.generated import stabilisers3
from gsph.generated.kernels2 import kernel
from gsph.generated.kernels3 import kernel as kernel3
from gsph.generated.kernels3 import kernel_values as kernel_values3
from gsph.kernels import KERNELS
from gsph.neighbors import neighbor_lists
from gsph.nearest3d import NearestNode3
from gsph.neighbors import neighbor_lists as neighbor_lists3
from gsph.shape import shape_functions
from gsph.shape import shape_functions as shape_functions3
from gsph.shifting import CLOSE

DX = 0.1
H = 1.3 * DX
KID = KERNELS["cubic"]
GRAVITY = np.array([0.0, 0.0, -9.81])


def block(n=(8, 8, 8), jitter=0.0, seed=0):
    g = [(np.arange(m) + 0.5) * DX for m in n]
    X, Y, Z = np.meshgrid(*g, indexing="ij")
    x = np.stack([X, Y, Z], -1).reshape(-1, 3)
    x += jitter * DX * np.random.default_rng(seed).uniform(-1, 1, x.shape)
    return x, np.full(len(x), DX ** 3)


def mls(x, vol, weight="rkpm", kid=KID):
    ip, ind = neighbor_lists3(x, x, 2 * H, kid == KERNELS["cubic_tensor"])
    return shape_functions3(x, x, vol, ip, ind, H, kid, "mls", weight)


def diffuse(sf, x, vol, rho, slope=None):
    n = len(x)
    rho0 = np.full(n, 1000.0)
    slope = np.zeros(n) if slope is None else slope
    G = diffusion.density_gradients(sf, x, rho, rho0, slope, GRAVITY)
    return G, diffusion.density_diffusion(sf, x, rho, vol, rho0, slope, GRAVITY, G, n, H, KID,
                                    0.1, 20.0)


# -------------------------------------------------------- density diffusion
@pytest.mark.parametrize("weight", ["rkpm", "mls"])
def test_diffusion_vanishes_for_linear_and_hydrostatic_fields(weight):
    """Over every particle of a jittered block, its faces, edges and
    corners included: D = 0 for a linear density, and G is its gradient
    wherever MLS kept the linear basis.  The hydrostatic subtraction takes
    the pair's mean slope, the trapezoid rule of ``int s g dz``: exact, so
    D = 0 to round-off, for a density whose slope is linear in the height
    (a quadratic profile), and not without the subtraction.  The Tait
    profile (65) is curved beyond that: the subtraction leaves 0.16 of
    what it removes (measured), a small residue, not zero."""
    x, vol = block(jitter=0.2, seed=1)
    vol = vol * np.random.default_rng(2).uniform(0.8, 1.2, len(x))    # rkpm != mls
    sf = mls(x, vol, weight)
    n = len(x)
    _, Drand = diffuse(sf, x, vol, 1000.0 + np.random.default_rng(3).normal(0, 2.0, n))
    typical = np.abs(Drand).mean()                  # ~97 kg/(m^3 s)
    assert typical > 10.0

    a = np.array([3.0, -7.0, 5.0])
    G, D = diffuse(sf, x, vol, 1000.0 + x @ a)
    assert np.abs(D).max() < 1e-10 * typical        # ~1e-13 measured
    ok = sf.fallback == 0
    assert ok.sum() > 0.9 * n
    np.testing.assert_allclose(G[ok], np.broadcast_to(a, G[ok].shape), rtol=0, atol=1e-10)

    z = x[:, 2]
    quad = 1000.0 - 50.0 * z + 20.0 * z * z
    s = (-50.0 + 40.0 * z) / GRAVITY[2]             # grad rho = s g exactly
    G, D = diffuse(sf, x, vol, quad, s)
    assert np.abs(D).max() < 1e-10 * typical
    assert np.abs(G).max() < 1e-10                  # no deviation from rest
    _, D_plain = diffuse(sf, x, vol, quad)
    assert np.abs(D_plain).max() > 1e-4 * typical

    kappa = fluid.tait_kappa(1000.0, 20.0, 7.0)
    rho = fluid.hydrostatic_density(z, 1.2, 1000.0, kappa, 7.0, 9.81)
    slope = diffusion.hydrostatic_slopes(rho, np.full(n, 1000.0), np.full(n, kappa), 7.0)
    _, with_h = diffuse(sf, x, vol, rho, slope)
    _, without = diffuse(sf, x, vol, rho)
    assert np.abs(with_h).max() < 0.3 * np.abs(without).max()
    assert np.abs(with_h).max() < 1e-3 * typical    # 5e-4 measured


def test_diffusion_conserves_the_volume_weighted_sum_and_diffuses():
    """psi_ij = psi_ji and grad_i W_ij = -grad_j W_ji: sum_i V_i D_i = 0;
    a particle below its neighbours' density rises, its six nearest fall."""
    x, vol = block(jitter=0.3, seed=2)
    sf = mls(x, vol)
    _, D = diffuse(sf, x, vol, 1000.0 + np.random.default_rng(3).normal(0, 2.0, len(x)))
    assert np.abs(D).max() > 1.0
    assert abs((vol * D).sum()) < 1e-12 * (vol * np.abs(D)).sum()
    x, vol = block()
    sf = mls(x, vol)
    rho = np.full(len(x), 1000.0)
    k = (4 * 8 + 4) * 8 + 4
    rho[k] = 990.0
    _, D = diffuse(sf, x, vol, rho)
    assert D[k] > 0
    assert np.all(D[[k - 1, k + 1, k - 8, k + 8, k - 64, k + 64]] < 0)


def test_one_pass_of_both_terms_equals_each_alone():
    """stabiliser_sums (what a run calls with both terms on) gives the
    D of density_diffusion and the grad C, anti-clustering part and
    tr(B)/3 of concentration_gradient, each with the other term off, over
    fewer D rows than C rows (the
    owned rows against all), to round-off."""
    x, vol = block(jitter=0.3, seed=6)
    vol = vol * np.random.default_rng(7).uniform(0.8, 1.2, len(x))
    sf = mls(x, vol)
    n = len(x)
    rho = 1000.0 + np.random.default_rng(8).normal(0, 2.0, n)
    rho0, slope = np.full(n, 1000.0), np.full(n, 1e-4)
    G = diffusion.density_gradients(sf, x, rho, rho0, slope, GRAVITY)
    nd = n - 50
    D, gc, gclose, lam = stabilisers3.stabiliser_sums(
        sf, x, vol, rho, rho0, slope, GRAVITY, G, nd, n, H, KID, 0.1 * H * 20.0,
        *shifting.kernel_weights(KID, DX, H, 3), 0.2, (0.0, 0.0, 0.0))
    D1 = diffusion.density_diffusion(sf, x, rho, vol, rho0, slope, GRAVITY, G, nd, H, KID, 0.1,
                               20.0)
    gc1, gclose1, lam1 = shifting.concentration_gradient(sf, x, vol, n, H, KID, None, DX, 0.2)
    assert D.shape == (nd,) and gc.shape == (n, 3)
    np.testing.assert_allclose(D, D1, rtol=0, atol=1e-12 * np.abs(D1).max())
    for a, b in ((gc, gc1), (gclose, gclose1), (lam, lam1)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())


# ---------------------------------------------------------------- shifting
def test_concentration_gradient_surface_measure_and_shift_back():
    """On a regular lattice grad C = 0 in the interior and div r / 3 = 1
    to 7e-3 (measured 6.5e-3 for the cubic spline at h = 1.3 dx: the
    lattice sum, not the 2D 1/2); a face of the block is a free surface
    (0.68 measured), one layer in is not; a particle pushed towards a
    neighbour is shifted back along the push only."""
    x, vol = block((10, 10, 10))
    idx = np.arange(len(x)).reshape(10, 10, 10)
    sf = mls(x, vol)
    gc, gclose, lam = shifting.concentration_gradient(sf, x, vol, len(x), H, KID, None, DX)
    inner = idx[3:7, 3:7, 3:7].ravel()
    assert np.abs(gc).max() > 1.0                       # the faces' truncation
    assert np.abs(gc[inner]).max() < 1e-12 and np.abs(gclose[inner]).max() == 0.0
    assert np.abs(lam[inner] - 1).max() < 7e-3
    face = idx[5, 5, 9]
    assert lam[face] < 0.75 and lam[idx[5, 5, 8]] > 0.9
    assert gc[face, 2] < 0                  # inwards: -grad C would push the face out...
    near = shifting.near_surface(sf, lam, len(x), 0.75)
    assert near[face] and near[idx[5, 5, 8]] and not near[idx[5, 5, 5]]
    us = shifting.shifting_velocity(gc, gclose, near, 1.0, H, 4.0)
    assert np.abs(us[face]).max() == 0.0    # ...so at the surface only anti-clustering acts

    k = idx[5, 5, 5]
    x2 = x.copy()
    x2[k, 0] += 0.4 * DX                    # towards idx[6, 5, 5]
    sf2 = mls(x2, vol)
    gc2, gclose2, _ = shifting.concentration_gradient(sf2, x2, vol, len(x2), H, KID, None, DX)
    assert gclose2[k].tolist() == [0.0, 0.0, 0.0]       # 0.6 dx apart: not close
    us = shifting.shifting_velocity(gc2, gclose2, np.zeros(len(x2), bool), 1.0, H, 4.0)
    assert us[k, 0] < 0 and np.abs(us[k, 1:]).max() < 1e-12 * abs(us[k, 0])
    assert us[idx[6, 5, 5], 0] > 0          # the neighbour moves away
    # a pair closer than CLOSE dx, along x and along z: the anti-clustering
    # part pushes it apart
    for axis, other in ((0, idx[6, 5, 5]), (2, idx[5, 5, 6])):
        x3 = x.copy()
        x3[k, axis] += 0.7 * DX
        sf3 = mls(x3, vol)
        _, gclose3, _ = shifting.concentration_gradient(sf3, x3, vol, len(x3), H, KID, None, DX)
        assert gclose3[k, axis] > 0 and gclose3[other, axis] < 0


def test_concentration_gradient_equals_the_dense_sum():
    """The module's sums written out over all pairs with numpy, on a
    disordered block with close pairs: grad C with the tensile term,
    its anti-clustering part and tr(B)/3, to round-off."""
    x, vol = block((6, 6, 6), jitter=0.4, seed=6)
    vol = vol * np.random.default_rng(8).uniform(0.8, 1.2, len(x))
    R = 0.2
    sf = mls(x, vol)
    gc, gclose, lam = shifting.concentration_gradient(sf, x, vol, len(x), H, KID, None, DX, R)
    i, j = np.nonzero(~np.eye(len(x), dtype=bool))
    d = x[i] - x[j]                                     # x_i - x_j
    w, *grad = kernel_values3(KID, *d.T.copy(), H)
    grad = np.stack(grad, 1)
    w_dx = kernel3(KID, DX, 0.0, 0.0, H)[0]
    w_cl = kernel3(KID, CLOSE * DX, 0.0, 0.0, H)[0]
    n = len(x)
    t = vol[j] * (1 + R * (w / w_dx) ** 4)
    ref = np.stack([np.bincount(i, t * grad[:, c], minlength=n) for c in range(3)], 1)
    t = np.where(w > w_cl, vol[j] * R * ((w / w_cl) ** 4 - 1), 0.0)
    ref_cl = np.stack([np.bincount(i, t * grad[:, c], minlength=n) for c in range(3)], 1)
    ref_lam = np.bincount(i, vol[j] * (-d * grad).sum(1), minlength=n) / 3
    assert (w > w_cl).sum() > 10                         # close pairs present
    np.testing.assert_allclose(gc, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(gclose, ref_cl, rtol=0, atol=1e-12 * np.abs(ref_cl).max())
    np.testing.assert_allclose(lam, ref_lam, rtol=0, atol=1e-13)


def test_shifting_velocity_bounded_and_near_rows_take_the_close_part():
    rng = np.random.default_rng(7)
    n = 200
    gc = rng.normal(0, 1, (n, 3)) * rng.choice([1e-3, 1e3], (n, 1))
    gclose = rng.normal(0, 1, (n, 3)) * rng.choice([1e-3, 1e3], (n, 1))
    near = rng.random(n) < 0.5
    speed, h, A = 0.7, H, 4.0
    us = shifting.shifting_velocity(gc, gclose, near, speed, h, A)
    assert np.linalg.norm(us, axis=1).max() <= speed * (1 + 1e-12)
    g = np.where(near[:, None], gclose, gc)
    free = -A * h * speed * g
    small = np.linalg.norm(free, axis=1) <= speed
    assert small.any() and (~small).any() and (near & small).any()
    np.testing.assert_allclose(us[small], free[small], rtol=1e-14)
    # clipped: length U along -g
    big = ~small
    np.testing.assert_allclose(np.linalg.norm(us[big], axis=1), speed, rtol=1e-12)
    cos = (us[big] * -g[big]).sum(1) / (speed * np.linalg.norm(g[big], axis=1))
    np.testing.assert_allclose(cos, 1.0, rtol=1e-12)


class Walls:
    """Wall particles and their normals; the nearest one by the 3D search
    (:class:`gsph.nearest3d.NearestNode3`, as gsph.wallset.WallSet)."""

    def __init__(self, x, normal):
        self.x = np.asarray(x, float).reshape(-1, 3)
        self.normal = np.asarray(normal, float).reshape(-1, 3)
        self.n = len(self.x)
        self.present = self.n > 0

    def nearest_within(self, xq, reach):
        return self.normal, NearestNode3(self.x, reach).query(xq)


def test_off_walls_removes_the_component_into_the_nearest_wall():
    """A floor (normal +z) and a side wall (normal +x) meeting at the
    origin: each particle loses only the component into its nearest wall
    particle's normal; shifts along or away from it, and particles beyond
    the reach, keep theirs."""
    walls = Walls([[0.0, 0.0, 0.0], [-0.02, 0.0, 0.1]], [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    x = np.array([[0.05, 0.0, 0.02],      # nearest: the floor
                  [0.0, 0.01, 0.1],       # nearest: the side wall
                  [0.05, 0.0, 0.02],      # floor, moving away from it
                  [1.0, 1.0, 1.0]])       # beyond the reach
    us = np.array([[0.3, 0.1, -0.2], [-0.4, 0.2, -0.1], [-0.3, 0.1, 0.2], [0.1, 0.1, -0.5]])
    out = shifting.off_walls(us, x, walls, 2 * H)
    np.testing.assert_allclose(out, [[0.3, 0.1, 0.0], [0.0, 0.2, -0.1],
                                     [-0.3, 0.1, 0.2], [0.1, 0.1, -0.5]], rtol=0, atol=1e-15)
    assert shifting.off_walls(us, x, Walls(np.zeros((0, 3)), np.zeros((0, 3))), 2 * H) is us


# ------------------------------------------------ the transport of the ALE step
def test_velocity_gradients_exact_for_a_linear_field():
    x, vol = block(jitter=0.3, seed=4)
    sf = mls(x, vol)
    A = np.random.default_rng(5).normal(0, 1, (3, 3))
    v = x @ A.T + [0.1, -0.2, 0.3]
    nr = len(x) - 17
    L = shifting.velocity_gradients(sf, v, nr)
    assert L.shape == (nr, 9)
    ok = sf.fallback[:nr] == 0
    assert ok.sum() > 0.9 * nr
    np.testing.assert_allclose(L[ok], np.broadcast_to(A.ravel(), L[ok].shape), rtol=0,
                               atol=1e-11)


@pytest.mark.parametrize("d", [2, 3])
def test_transport_acceleration_is_grad_v_times_the_shift(d):
    rng = np.random.default_rng(d)
    L = rng.normal(0, 1, (50, d * d))
    us = rng.normal(0, 1, (50, d))
    acc = shifting.transport_acceleration(L, us)
    np.testing.assert_allclose(acc, np.einsum("nab,nb->na", L.reshape(50, d, d), us),
                               rtol=1e-14)
    if d == 2:          # the rows (L00, L01, L10, L11) of the 2D Regularisation.rates
        np.testing.assert_allclose(acc, np.column_stack(
            [L[:, 0] * us[:, 0] + L[:, 1] * us[:, 1],
             L[:, 2] * us[:, 0] + L[:, 3] * us[:, 1]]), rtol=1e-14)
    with pytest.raises(ValueError):
        shifting.transport_acceleration(L[:, :d], us)


# ------------------------------------------------------------- quasi-2D
def test_extruded_cloud_against_the_2d_terms():
    """A 2D jittered cloud extruded to 7 z levels, -3 dx to 3 dx, with the
    tensor kernel (the only one that factorises, W3 = W2(x, y) w(z)) and
    fields independent of z, at the middle layer (z = 0, a plane of
    symmetry over the whole support):

    - G: the 3D MLS functions summed over each z column are the 2D ones
      (test_dim3), so the x, y components equal the 2D G to round-off and
      the z component vanishes;
    - grad C without the tensile term (R = 0): each column adds grad W2
      times ``dx sum_l w(z_l)``, so it is the 2D one times that constant
      (1.0035 here) to round-off; with R the term ``(W/W(dx))^4`` weighs
      the levels differently and nothing exact holds (ratios -34 to 4);
    - D: not exact, the factor 2/|x_j - x_i|^2 of psi and its z component
      mix the levels; within 2% of the largest 2D value (measured), with
      the same sign wherever the 2D value is not small."""
    kid = KERNELS["cubic_tensor"]
    g = np.arange(0.0, 1.0, DX) + DX / 2
    X, Y = np.meshgrid(g, g)
    xs2 = np.column_stack([X.ravel(), Y.ravel()])
    xs2 += 0.25 * DX * np.random.default_rng(0).uniform(-1, 1, xs2.shape)
    levels = (np.arange(7) - 3.0) * DX
    nz = len(levels)
    xs3 = np.column_stack([np.repeat(xs2, nz, 0), np.tile(levels, len(xs2))])
    mid = np.arange(len(xs2)) * nz + 3
    v2 = np.full(len(xs2), DX ** 2)
    v3 = np.full(len(xs3), DX ** 3)
    ip2, ind2 = neighbor_lists(xs2, xs2, 2 * H, True)
    sf2 = shape_functions(xs2, xs2, v2, ip2, ind2, H, kid, "mls", "rkpm")
    sf3 = mls(xs3, v3, kid=kid)
    assert sf3.fallback[mid].tolist() == sf2.fallback.tolist()

    rng = np.random.default_rng(5)
    rho2 = 1000.0 + rng.normal(0, 2.0, len(xs2))
    rho3 = np.repeat(rho2, nz)
    s2 = np.full(len(xs2), 0.3)
    s3 = np.full(len(xs3), 0.3)
    g2, g3 = (0.0, -9.81), (0.0, -9.81, 0.0)
    G2 = diffusion.density_gradients(sf2, xs2, rho2, np.full(len(xs2), 1000.0), s2, g2,
                                     (0.0, 0.0))
    G3 = diffusion.density_gradients(sf3, xs3, rho3, np.full(len(xs3), 1000.0), s3, g3)
    scale = np.abs(G2).max()
    np.testing.assert_allclose(G3[mid, :2], G2, rtol=0, atol=1e-13 * scale)
    assert np.abs(G3[mid, 2]).max() < 1e-13 * scale

    gc2, _, _ = shifting.concentration_gradient(sf2, xs2, v2, len(xs2), H, kid, (0.0, 0.0),
                                                DX, R=0.0)
    gc3, _, _ = shifting.concentration_gradient(sf3, xs3, v3, len(xs3), H, kid, None, DX, R=0.0)
    c = DX * sum(kernel3(kid, 0.0, 0.0, z, H)[0] for z in levels) / kernel(kid, 0.0, 0.0, H)[0]
    scale = np.abs(gc2).max()
    np.testing.assert_allclose(gc3[mid, :2], c * gc2, rtol=0, atol=1e-12 * scale)
    assert np.abs(gc3[mid, 2]).max() < 1e-12 * scale

    D2 = diffusion.density_diffusion(sf2, xs2, rho2, v2, np.full(len(xs2), 1000.0), s2, g2,
                                     G2, len(xs2), H, kid, 0.1, 20.0, (0.0, 0.0))
    D3 = diffusion.density_diffusion(sf3, xs3, rho3, v3, np.full(len(xs3), 1000.0), s3, g3, G3,
                               len(xs3), H, kid, 0.1, 20.0)[mid]
    scale = np.abs(D2).max()
    assert np.abs(D3 - D2).max() < 0.05 * scale
    big = np.abs(D2) > 0.1 * scale
    assert big.sum() > 50 and np.all(np.sign(D3[big]) == np.sign(D2[big]))
