"""The 3D building blocks: kernels (normalisation, moments, gradients), the
neighbour search against all pairs, and the shape functions' identities
(16)-(17) to round-off with the switch to the constant basis."""
import numpy as np
import pytest

from gsph.generated.kernels2 import kernel_values
from gsph.generated.kernels3 import kernel_values as kernel_values3
from gsph.kernels import KERNELS
from gsph.neighbors import neighbor_lists as neighbor_lists3
from gsph.shape import shape_functions as shape_functions3

DX = 0.1
H = 1.3 * DX


def gauss(lo, hi, breaks, n):
    """Gauss-Legendre nodes and weights, ``n`` per piece of ``[lo, hi]``
    split at ``breaks``: exact for piecewise polynomials of degree
    ``2n - 1`` with those breakpoints."""
    t, w = np.polynomial.legendre.leggauss(n)
    edges = np.concatenate([[lo], breaks, [hi]])
    x = np.concatenate([0.5 * (b - a) * t + 0.5 * (a + b) for a, b in zip(edges, edges[1:])])
    ww = np.concatenate([0.5 * (b - a) * w for a, b in zip(edges, edges[1:])])
    return x, ww


def ball_quadrature(n=8):
    """Points and weights on the ball of radius 2H in spherical coordinates:
    Gauss in r on [0, H] and [H, 2H] (the cubic spline's pieces), Gauss in
    cos(theta), the trapezoid rule in phi.  Exact for the radial kernels
    times 1 or a coordinate: W(r) r^2 (r^3 for a moment) is a polynomial of
    degree <= 8 on each piece, a coordinate is degree 1 in cos(theta) and
    a first harmonic in phi."""
    r, wr = gauss(0.0, 2 * H, [H], n)
    mu, wmu = np.polynomial.legendre.leggauss(n)
    phi = np.arange(2 * n) * np.pi / n
    R, MU, PHI = np.meshgrid(r, mu, phi, indexing="ij")
    W = (wr[:, None, None] * R[:, :1, :1] ** 2) * wmu[None, :, None] * (np.pi / n)
    W = np.broadcast_to(W, R.shape)
    s = np.sqrt(1 - MU ** 2)
    pts = np.stack([R * s * np.cos(PHI), R * s * np.sin(PHI), R * MU], -1).reshape(-1, 3)
    return pts, W.reshape(-1)


def cube_quadrature(n=2):
    """Tensor Gauss rule on the cube [-2H, 2H]^3 split at -H, 0, H per axis:
    exact for the tensor kernel (cubic per axis on each piece) times 1 or a
    coordinate."""
    g, w = gauss(-2 * H, 2 * H, [-H, 0.0, H], n)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    return (np.stack([X, Y, Z], -1).reshape(-1, 3),
            (w[:, None, None] * w[None, :, None] * w[None, None, :]).reshape(-1))


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernels_normalised_with_vanishing_moments(name):
    pts, wq = cube_quadrature(3) if name == "cubic_tensor" else ball_quadrature()
    w, _, _, _ = kernel_values3(KERNELS[name], *pts.T.copy(), H)
    assert abs(w @ wq - 1) < 1e-13, name
    np.testing.assert_allclose((w * wq) @ pts / H, 0.0, atol=1e-14)
    # a quadrature that is not exact, the midpoint rule on a 64^3 grid of
    # the cube, agrees within its own error (sees the whole support)
    g = (np.arange(64) + 0.5) * (4 * H / 64) - 2 * H
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    w, _, _, _ = kernel_values3(KERNELS[name], X.ravel(), Y.ravel(), Z.ravel(), H)
    assert abs(w.sum() * (4 * H / 64) ** 3 - 1) < 2e-3, name


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernels_support_and_2d_profile(name):
    """Zero outside the ball (cube) of 2h; in the plane z = 0 the 3D
    kernel is the 2D one times the ratio of the normalisations."""
    rng = np.random.default_rng(0)
    d = rng.uniform(-3 * H, 3 * H, (4000, 3))
    w, _, _, _ = kernel_values3(KERNELS[name], *d.T.copy(), H)
    out = (np.abs(d).max(1) if name == "cubic_tensor" else np.linalg.norm(d, axis=1)) >= 2 * H
    assert w[out].max() == 0.0 and w[~out].min() >= 0.0
    w2, _, _ = kernel_values(KERNELS[name], d[:, 0].copy(), d[:, 1].copy(), H)
    w3, _, _, _ = kernel_values3(KERNELS[name], d[:, 0].copy(), d[:, 1].copy(),
                                 np.zeros(len(d)), H)
    ratio = {"cubic": 1 / np.pi / (10 / (7 * np.pi)), "cubic_tensor": 2 / 3,
             "wendland2": 21 / 16 / (7 / 4)}[name] / H
    np.testing.assert_allclose(w3, ratio * w2, rtol=1e-14, atol=0)


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_gradient_is_the_derivative(name):
    rng = np.random.default_rng(1)
    d = rng.uniform(-2.2 * H, 2.2 * H, (2000, 3))
    eps = 1e-6 * H
    _, gx, gy, gz = kernel_values3(KERNELS[name], *d.T.copy(), H)
    scale = np.abs(np.concatenate([gx, gy, gz])).max()
    for c, g in enumerate((gx, gy, gz)):
        e = np.zeros(3)
        e[c] = eps
        wp = kernel_values3(KERNELS[name], *(d + e).T.copy(), H)[0]
        wm = kernel_values3(KERNELS[name], *(d - e).T.copy(), H)[0]
        np.testing.assert_allclose(g, (wp - wm) / (2 * eps), atol=1e-6 * scale)


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_row_equals_the_pointwise_kernel(name):
    """kernels3.kernel_row (branch-free, along a row of scaled offsets
    p = (x_j - x)/h with a factor each) is kernel3 at x - x_j = -h p:
    values and gradients to round-off, zero beyond the support, the
    gradient zero at the point itself, the inputs left as they were."""
    import numba

    from gsph.generated.kernels3 import kernel_row as kernel_row3

    @numba.njit
    def row(kid, S, n, h):
        kernel_row3(kid, S, n, h)

    rng = np.random.default_rng(5)
    d = rng.uniform(-2.3 * H, 2.3 * H, (3000, 3))
    d[0] = 0.0
    d[1] = [2.0 * H, 0.0, 0.0]
    v = rng.uniform(0.5, 2.0, len(d))
    w, gx, gy, gz = kernel_values3(KERNELS[name], *d.T.copy(), H)
    S = np.full((8, len(d) + 5), np.nan)     # rows longer than the row
    S[4:7, :len(d)] = -d.T / H
    S[7, :len(d)] = v
    inputs = S[4:].copy()
    row(KERNELS[name], S, len(d), H)
    scale = np.abs(np.concatenate([gx, gy, gz])).max()
    np.testing.assert_allclose(S[3, :len(d)], v * w, rtol=0, atol=1e-13 * w.max())
    for c, g in enumerate((gx, gy, gz)):
        np.testing.assert_allclose(S[c, :len(d)], v * g, rtol=0, atol=1e-13 * scale)
    np.testing.assert_array_equal(S[4:], inputs)
    assert np.isnan(S[:4, len(d):]).all()          # nothing past the row
    assert S[:3, 0].tolist() == [0.0, 0.0, 0.0] and S[3, 0] > 0
    outside = np.linalg.norm(d, axis=1) >= 2 * H
    if name == "cubic_tensor":
        outside = np.abs(d).max(axis=1) >= 2 * H
    assert outside.sum() > 100 and not S[3, :len(d)][outside].any()


def lattice(jitter=0.0, seed=0, n=8):
    g = np.arange(n) * DX + DX / 2
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    xs = np.stack([X, Y, Z], -1).reshape(-1, 3)
    xs += jitter * DX * np.random.default_rng(seed).uniform(-1, 1, xs.shape)
    return xs, np.full(len(xs), DX ** 3)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("box", [False, True])
def test_neighbor_lists_equal_brute_force(box, dim):
    """Random nodes, some far outside the query points' box (left out of
    the cell grid), query points inside and outside the nodes' box; each
    node listed once per row, and the particles' own lists (the search of
    either dimension, one template)."""
    rng = np.random.default_rng(3)
    xs = np.concatenate([rng.uniform(0, 1, (3000, dim)), rng.uniform(4, 6, (500, dim))])
    xq = np.concatenate([rng.uniform(-0.2, 0.8, (600, dim)), [[-3.0] * dim,
                                                              [0.95, 1.05, 0.5][:dim]]])
    cut = 0.12 if dim == 3 else 0.05
    for q_pts in (xq, xs):
        ip, ind = neighbor_lists3(q_pts, xs, cut, box)
        assert ind.dtype == np.int32 and ip.dtype == np.int32
        for q in range(len(q_pts)):
            d = xs - q_pts[q]
            near = (np.abs(d).max(1) < cut) if box else ((d ** 2).sum(1) < cut * cut)
            row = ind[ip[q]:ip[q + 1]]
            assert len(set(row.tolist())) == len(row)
            assert sorted(row.tolist()) == np.flatnonzero(near).tolist()


def test_neighbor_lists3_grow_past_their_first_guess():
    rng = np.random.default_rng(4)
    xs = rng.uniform(0, 1, (3000, 3))
    xq = xs[:200]
    cut = 0.3               # about 340 neighbours per point, the guess is 80
    ip, ind = neighbor_lists3(xq, xs, cut)
    assert ip[-1] > 80 * len(xq) + 1024
    near = ((xq[:, None, :] - xs[None, :, :]) ** 2).sum(2) < cut * cut
    for q in range(len(xq)):
        assert sorted(ind[ip[q]:ip[q + 1]].tolist()) == np.flatnonzero(near[q]).tolist()


# interior, a corner, a face (free surface), near an edge, near a face
POINTS = np.array([[0.4, 0.4, 0.4], [0.0, 0.0, 0.0], [0.4, 0.45, 0.8],
                   [0.03, 0.02, 0.5], [0.41, 0.77, 0.36]])


def evaluate3(kernel, weight, shape="mls", xs_vol=None, xq=POINTS, **kw):
    xs, vol = lattice() if xs_vol is None else xs_vol
    ip, ind = neighbor_lists3(xq, xs, 2 * H, kernel == "cubic_tensor")
    return xs, shape_functions3(xq, xs, vol, ip, ind, H, KERNELS[kernel], shape,
                                weight, **kw)


def assert_linear_consistency(xs, sf, xq, tol=1e-12):
    for q, x in enumerate(xq):
        s = slice(sf.indptr[q], sf.indptr[q + 1])
        j = sf.indices[s]
        N = sf.N[s]
        dN = np.stack([sf.dNx[s], sf.dNy[s], sf.dNz[s]], 1)
        assert sf.fallback[q] == 0
        assert abs(N.sum() - 1) < tol                              # sum N = 1
        assert np.abs(dN.sum(0)).max() * H < tol                   # sum grad N = 0
        np.testing.assert_allclose(N @ xs[j], x, atol=tol)         # sum x_j N_j = x
        np.testing.assert_allclose(xs[j].T @ dN, np.eye(3), atol=tol)  # sum x_j grad N_j^T = I


@pytest.mark.parametrize("kernel", list(KERNELS))
@pytest.mark.parametrize("weight", ["rkpm", "mls"])
@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_mls3_linear_consistency(kernel, weight, jitter):
    """(16)-(17) to round-off on the cubic lattice and on a disordered
    cloud, inside, at a corner, on a face and near an edge."""
    xs_vol = lattice(jitter, seed=2)
    xs, sf = evaluate3(kernel, weight, xs_vol=xs_vol)
    assert_linear_consistency(xs, sf, POINTS)


def test_mls3_values_alone_equal_those_with_gradients():
    xs, sf = evaluate3("wendland2", "rkpm", xs_vol=lattice(0.3))
    _, sv = evaluate3("wendland2", "rkpm", xs_vol=lattice(0.3), gradients=False)
    assert sv.dNx is None and sv.dNz is None
    np.testing.assert_array_equal(sv.N, sf.N)


@pytest.mark.parametrize("shape", ["mls", "shepard", "sph"])
@pytest.mark.parametrize("weight", ["rkpm", "mls"])
def test_shape3_gradient_matches_finite_difference(shape, weight):
    xs, vol = lattice(0.3, seed=3)
    x0 = np.array([[0.37, 0.42, 0.45]])
    eps = 1e-6
    steps = np.vstack([np.zeros(3), np.repeat(np.eye(3), 2, 0) * np.tile([eps, -eps], 3)[:, None]])
    pts = x0 + steps
    ip, ind = neighbor_lists3(x0, xs, 2 * H)
    nb = ind[ip[0]:ip[1]]
    n = len(nb)
    ip7 = np.arange(0, 8 * n, n, dtype=np.int32)
    ind7 = np.tile(nb, 7).astype(np.int32)
    sf = shape_functions3(pts, xs, vol, ip7, ind7, H, KERNELS["cubic"], shape, weight)
    N = sf.N.reshape(7, n)
    for c, g in enumerate((sf.dNx, sf.dNy, sf.dNz)):
        fd = (N[1 + 2 * c] - N[2 + 2 * c]) / (2 * eps)
        np.testing.assert_allclose(g[:n], fd, atol=1e-6 / H)


def test_shepard3_zero_order_and_sph3_not_partition_of_unity():
    xs, sf = evaluate3("cubic", "rkpm", "shepard")
    for q in range(len(POINTS)):
        s = slice(sf.indptr[q], sf.indptr[q + 1])
        assert abs(sf.N[s].sum() - 1) < 1e-13
        for g in (sf.dNx, sf.dNy, sf.dNz):
            assert abs(g[s].sum()) * H < 1e-12
    xs, sf = evaluate3("cubic", "rkpm", "sph")
    s = slice(sf.indptr[0], sf.indptr[1])      # interior of the lattice: near 1
    assert abs(sf.N[s].sum() - 1) < 0.02
    s = slice(sf.indptr[1], sf.indptr[2])      # the corner: an eighth of a ball (3)
    assert sf.N[s].sum() < 0.3


@pytest.mark.parametrize("weight", ["rkpm", "mls"])
def test_mls3_falls_back_on_coplanar_and_collinear_neighbours(weight):
    """Nodes in the plane z = 0 (and on the line y = z = 0): the linear
    moment matrix is singular; the point falls back to Shepard functions,
    which still reproduce the constant; nodes a thin slab apart are
    caught by the condition number."""
    g = np.arange(-5, 6) * DX
    X, Y = np.meshgrid(g, g, indexing="ij")
    plane = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    line = np.column_stack([g, np.zeros_like(g), np.zeros_like(g)])
    xq = np.array([[0.0, 0.0, 0.0], [0.03, -0.02, 0.05]])
    for xs in (plane, line):
        vol = np.full(len(xs), DX ** 3)
        _, sf = evaluate3("cubic", weight, xs_vol=(xs, vol), xq=xq)
        assert sf.fallback.tolist() == [1, 1]
        for q in range(len(xq)):
            s = slice(sf.indptr[q], sf.indptr[q + 1])
            assert abs(sf.N[s].sum() - 1) < 1e-13
            assert abs(sf.dNx[s].sum()) * H < 1e-12
    # two planes 1e-4 h apart: positive definite, but cond ~ (h/t)^2 >> 1e6
    slab = np.concatenate([plane, plane + [0.0, 0.0, 1e-4 * H]])
    vol = np.full(len(slab), DX ** 3)
    _, sf = evaluate3("cubic", weight, xs_vol=(slab, vol), xq=xq)
    assert sf.fallback.tolist() == [1, 1]
    _, sf = evaluate3("cubic", weight, xs_vol=(slab, vol), xq=xq, cond_max=1e30)
    assert sf.fallback.tolist() == [0, 0]


def test_mls3_fallback_thresholds_are_the_options():
    xs, sf = evaluate3("cubic", "rkpm")
    assert not sf.fallback.any()
    _, sf = evaluate3("cubic", "rkpm", cond_max=0.99)   # below 1: every point ill-conditioned
    assert sf.fallback.all()
    _, sf = evaluate3("cubic", "rkpm", grad_max=1e-3)   # every gradient too large
    assert sf.fallback.all()
    for q in range(len(POINTS)):
        s = slice(sf.indptr[q], sf.indptr[q + 1])
        assert abs(sf.N[s].sum() - 1) < 1e-13


@pytest.mark.parametrize("weight", ["rkpm", "mls"])
@pytest.mark.parametrize("shape", ["mls", "shepard"])
def test_extruded_cloud_reduces_to_the_2d_functions(weight, shape):
    """The tensor kernel on a 2D cloud extruded to z levels symmetric
    about the evaluation plane z = 0: the moment matrix splits into the
    2D one and the z block (the odd z moments vanish), so the 3D functions
    summed over each z column are the 2D functions of gsph.shape, with the
    same x, y gradients and fallback flags, to round-off."""
    from gsph.neighbors import neighbor_lists
    from gsph.shape import shape_functions
    g = np.arange(0.0, 1.0, DX) + DX / 2
    X, Y = np.meshgrid(g, g)
    xs2 = np.column_stack([X.ravel(), Y.ravel()])
    xs2 += 0.25 * DX * np.random.default_rng(0).uniform(-1, 1, xs2.shape)
    levels = (np.arange(6) - 2.5) * DX
    nz = len(levels)
    xs3 = np.column_stack([np.repeat(xs2, nz, 0), np.tile(levels, len(xs2))])
    xq2 = np.array([[0.5, 0.5], [0.0, 0.0], [0.5, 1.0], [0.03, 0.6], [0.31, 0.77]])
    xq3 = np.column_stack([xq2, np.zeros(len(xq2))])
    kid = KERNELS["cubic_tensor"]
    ip2, ind2 = neighbor_lists(xq2, xs2, 2 * H, True)
    ip3, ind3 = neighbor_lists3(xq3, xs3, 2 * H, True)
    sf2 = shape_functions(xq2, xs2, np.full(len(xs2), DX ** 2), ip2, ind2, H, kid,
                          shape, weight)
    sf3 = shape_functions3(xq3, xs3, np.full(len(xs3), DX ** 3), ip3, ind3, H, kid,
                           shape, weight)
    assert sf3.fallback.tolist() == sf2.fallback.tolist()
    for q in range(len(xq2)):
        s2 = slice(ip2[q], ip2[q + 1])
        s3 = slice(ip3[q], ip3[q + 1])
        col = ind3[s3] // nz
        for a2, a3 in ((sf2.N, sf3.N), (sf2.dNx, sf3.dNx), (sf2.dNy, sf3.dNy)):
            summed = np.bincount(col, a3[s3], minlength=len(xs2))
            ref = np.zeros(len(xs2))
            ref[ind2[s2]] = a2[s2]
            np.testing.assert_allclose(summed, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        # and d/dz sums to zero over each column (the plane is one of symmetry)
        assert np.abs(np.bincount(col, sf3.dNz[s3])).max() * H < 1e-12


def test_nearest_node_is_the_brute_force_nearest_within_reach():
    """NearestNode3 (the shift's wall rule in 3D): the nearest node closer
    than the reach, of a tie the lowest index, -1 where none is; points
    outside the nodes' box included."""
    from gsph.nearest3d import NearestNode3
    rng = np.random.default_rng(3)
    xs = rng.uniform(0.0, 1.0, (3000, 3))
    xs[7] = xs[5]                               # a tie
    xq = rng.uniform(-0.2, 1.2, (800, 3))
    xq[0] = xs[5] + 1e-3
    reach = 0.08
    got = NearestNode3(xs, reach).query(xq)
    d2 = ((xq[:, None, :] - xs[None]) ** 2).sum(2)
    want = np.where(d2.min(1) < reach * reach, d2.argmin(1), -1)
    np.testing.assert_array_equal(got, want)
    assert got[0] == 5 and 0 < (got >= 0).sum() < len(xq)
    assert (NearestNode3(np.zeros((0, 3)), reach).query(xq) == -1).all()


def test_nearest_node_with_kept_candidates_is_a_fresh_search_after_moves():
    """NearestNode3 keeps each point's candidates between queries: after
    moves, some beyond the skin, every query equals the brute-force nearest
    (ties to the lowest index), and only the points that moved the skin or
    more since their candidates were found are searched again; a change in
    the number of points searches all of them."""
    from gsph.nearest3d import NearestNode3
    rng = np.random.default_rng(4)
    g = np.arange(0.0, 1.0, 0.01)
    X, Y = np.meshgrid(g, g, indexing="ij")      # a wall plane at dx/3, dx = 0.03
    xs = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    reach = 0.078
    nn = NearestNode3(xs, reach)
    xq = np.column_stack([rng.uniform(0.1, 0.9, (500, 2)), rng.uniform(0.0, 0.12, 500)])

    def brute(x):
        d2 = ((x[:, None, :] - xs[None]) ** 2).sum(2)
        return np.where(d2.min(1) < reach * reach, d2.argmin(1), -1)

    np.testing.assert_array_equal(nn.query(xq), brute(xq))
    assert nn.searched == len(xq)
    where = xq.copy()               # where each point's candidates were found
    for step in range(12):
        dxq = rng.normal(0.0, 0.15 * nn.skin, xq.shape)
        dxq[rng.random(len(xq)) < 0.05] *= 10.0      # a few jump past the skin
        xq = xq + dxq
        stale = np.sqrt(((xq - where) ** 2).sum(1)) >= nn.skin
        before = nn.searched
        np.testing.assert_array_equal(nn.query(xq), brute(xq))
        assert nn.searched - before == stale.sum()
        where[stale] = xq[stale]
    assert 0 < (brute(xq) >= 0).sum() < len(xq)
    before = nn.searched
    np.testing.assert_array_equal(nn.query(xq[:400]), brute(xq[:400]))
    assert nn.searched - before == 400
