"""Shape functions: consistency identities (16)-(17) to round-off, Shepard
and SPH properties, the ill-conditioning fallback, analytic gradients."""
import numpy as np
import pytest

from gsph.generated.kernels2 import kernel_values
from gsph.kernels import KERNELS
from gsph.neighbors import neighbor_lists
from gsph.shape import shape_functions

DX = 0.1
H = 1.3 * DX


def cloud(seed=0, jitter=0.25):
    g = np.arange(0.0, 1.0, DX) + DX / 2
    X, Y = np.meshgrid(g, g)
    xs = np.column_stack([X.ravel(), Y.ravel()])
    xs += jitter * DX * np.random.default_rng(seed).uniform(-1, 1, xs.shape)
    return xs, np.full(len(xs), DX * DX)


# interior, a corner on the boundary, a point on the top edge (free
# surface), a point near the left edge
POINTS = np.array([[0.5, 0.5], [0.0, 0.0], [0.5, 1.0], [0.03, 0.6]])


def evaluate(kernel, weight, shape="mls", xq=POINTS, cond_max=1e6):
    xs, vol = cloud()
    ip, ind = neighbor_lists(xq, xs, 2 * H, kernel == "cubic_tensor")
    return xs, shape_functions(xq, xs, vol, ip, ind, H, KERNELS[kernel], shape,
                               weight, cond_max)


@pytest.mark.parametrize("kernel", list(KERNELS))
@pytest.mark.parametrize("weight", ["rkpm", "mls"])
def test_mls_linear_consistency(kernel, weight):
    xs, sf = evaluate(kernel, weight)
    for q, x in enumerate(POINTS):
        s = slice(sf.indptr[q], sf.indptr[q + 1])
        j = sf.indices[s]
        N, gx, gy = sf.N[s], sf.dNx[s], sf.dNy[s]
        assert sf.fallback[q] == 0
        assert abs(N.sum() - 1) < 1e-12                       # sum N = 1
        assert abs(gx.sum()) * H < 1e-12 and abs(gy.sum()) * H < 1e-12
        np.testing.assert_allclose((xs[j] * N[:, None]).sum(0), x, atol=1e-12)
        G = np.array([[(xs[j, a] * g).sum() for g in (gx, gy)] for a in (0, 1)])
        np.testing.assert_allclose(G, np.eye(2), atol=1e-12)  # sum x_j grad N_j = I


@pytest.mark.parametrize("shape", ["mls", "shepard", "sph"])
def test_gradient_matches_finite_difference(shape):
    xs, vol = cloud(seed=3)
    x0 = np.array([[0.47, 0.52]])
    eps = 1e-6
    pts = np.vstack([x0, x0 + [eps, 0], x0 - [eps, 0], x0 + [0, eps], x0 - [0, eps]])
    # same neighbour set for all five points
    ip, ind = neighbor_lists(x0, xs, 2 * H)
    nb = ind[ip[0]:ip[1]]
    ip5 = np.arange(0, 6 * len(nb), len(nb), dtype=np.int32)
    ind5 = np.tile(nb, 5).astype(np.int32)
    sf = shape_functions(pts, xs, vol, ip5, ind5, H, KERNELS["cubic"], shape, "rkpm")
    n = len(nb)
    N = sf.N.reshape(5, n)
    fdx = (N[1] - N[2]) / (2 * eps)
    fdy = (N[3] - N[4]) / (2 * eps)
    np.testing.assert_allclose(sf.dNx[:n], fdx, atol=1e-6 / H)
    np.testing.assert_allclose(sf.dNy[:n], fdy, atol=1e-6 / H)


def test_shepard_zero_order_and_sph_not_partition_of_unity():
    xs, sf = evaluate("cubic", "rkpm", "shepard")
    for q in range(len(POINTS)):
        s = slice(sf.indptr[q], sf.indptr[q + 1])
        assert abs(sf.N[s].sum() - 1) < 1e-13
        assert abs(sf.dNx[s].sum()) < 1e-11 and abs(sf.dNy[s].sum()) < 1e-11
    xs, sf = evaluate("cubic", "rkpm", "sph")
    s = slice(sf.indptr[1], sf.indptr[2])      # the corner: far from 1 (3)
    assert sf.N[s].sum() < 0.6


def test_fallback_to_shepard_on_collinear_neighbours():
    # nodes on a line: the linear moment matrix is singular
    xs = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    vol = np.full(11, 0.1)
    xq = np.array([[0.5, 0.0], [0.5, 0.02]])
    ip, ind = neighbor_lists(xq, xs, 2 * H)
    sf = shape_functions(xq, xs, vol, ip, ind, H, KERNELS["cubic"], "mls", "rkpm")
    assert sf.fallback.tolist() == [1, 1]
    for q in range(2):
        s = slice(sf.indptr[q], sf.indptr[q + 1])
        assert abs(sf.N[s].sum() - 1) < 1e-13


def test_fallback_threshold_is_the_option():
    xs, sf = evaluate("cubic", "rkpm", cond_max=1.0)   # every point ill-conditioned
    assert sf.fallback.all()


def test_kernels_are_normalised():
    g = np.linspace(-3 * H, 3 * H, 241)
    X, Y = np.meshgrid(g, g)
    dA = (g[1] - g[0]) ** 2
    for name, kid in KERNELS.items():
        w, _, _ = kernel_values(kid, X.ravel(), Y.ravel(), H)
        assert abs(w.sum() * dA - 1) < 2e-3, name
        assert w[np.hypot(X.ravel(), Y.ravel()) >= 2 * H * (1 + 1e-9)].max(initial=0) == 0 \
            or name == "cubic_tensor"


@pytest.mark.parametrize("box", [False, True])
def test_neighbor_lists_match_brute_force(box):
    """Radial and square supports, query points inside and outside the
    nodes' bounding box, each node listed once per row."""
    xs, _ = cloud(seed=5)
    xq = np.random.default_rng(1).uniform(-0.3, 1.3, (400, 2))
    ip, ind = neighbor_lists(xq, xs, 2 * H, box)
    for q in range(len(xq)):
        d = np.abs(xs - xq[q])
        near = d.max(1) < 2 * H if box else np.hypot(*d.T) < 2 * H
        row = ind[ip[q]:ip[q + 1]]
        assert len(set(row.tolist())) == len(row)
        assert sorted(row) == sorted(np.where(near)[0])


@pytest.mark.parametrize("box", [False, True])
def test_neighbor_lists_equal_brute_force(box):
    """Cell lists against all pairs, with nodes far outside the query
    points' box (walls of a whole tank against fluid in a corner: those
    nodes are left out of the cell grid) and query points outside the
    nodes' box."""
    rng = np.random.default_rng(3)
    xs = np.concatenate([rng.uniform(0, 1, (400, 2)), rng.uniform(5, 9, (300, 2))])
    xq = np.concatenate([rng.uniform(-0.2, 0.8, (300, 2)), [[-3.0, -3.0], [0.95, 1.05]]])
    cut = 0.07
    ip, ind = neighbor_lists(xq, xs, cut, box)
    d = xq[:, None, :] - xs[None, :, :]
    near = (np.abs(d).max(2) < cut) if box else ((d ** 2).sum(2) < cut * cut)
    for q in range(len(xq)):
        assert sorted(ind[ip[q]:ip[q + 1]].tolist()) == np.flatnonzero(near[q]).tolist()
    assert ind.dtype == np.int32 and ip.dtype == np.int32


def test_neighbor_lists_grow_past_their_first_guess():
    """Far more neighbours per point than the lists' first guess (24):
    they grow while the rows are written, and still equal all pairs."""
    rng = np.random.default_rng(4)
    xs = rng.uniform(0, 1, (900, 2))
    xq = xs[:300]
    cut = 0.25                      # about 180 neighbours per point
    ip, ind = neighbor_lists(xq, xs, cut)
    assert ip[-1] > 24 * len(xq) + 1024
    near = ((xq[:, None, :] - xs[None, :, :]) ** 2).sum(2) < cut * cut
    for q in range(len(xq)):
        assert sorted(ind[ip[q]:ip[q + 1]].tolist()) == np.flatnonzero(near[q]).tolist()


@pytest.mark.parametrize("dim", [2, 3])
def test_switch_fires_where_the_isotropic_condition_number_exceeds_the_option(dim):
    """The switch to the constant basis by the documented measure, in both
    dimensions: the 1-norm condition number of ``S M S``,
    ``S = diag(m00, m2, ..., m2)^(-1/2)`` with ``m2`` the mean second
    moment, computed here with numpy on a sheet of particles thin in its
    last coordinate (where a scaling by each diagonal entry would not see
    the thinness); points within 1e-6 of the threshold are left out."""
    from gsph.generated.kernels2 import kernel as k2
    from gsph.generated.kernels3 import kernel as k3
    rng = np.random.default_rng(11)
    dx = 0.1
    h = 1.3 * dx
    n = 400 if dim == 2 else 1000
    span = 10 * dx if dim == 2 else 5 * dx
    x = rng.uniform(0.0, span, (n, dim))
    # a sheet in the last coordinate, from 0.05 dx thick at x = 0 to 2 dx
    x[:, -1] = rng.uniform(0.0, 1.0, n) * dx * (0.05 + 1.95 * x[:, 0] / span)
    vol = np.full(n, dx ** dim)
    cid = KERNELS["cubic"]
    ip, ind = neighbor_lists(x, x, 2 * h)
    cond_max = 20.0
    sf = shape_functions(x, x, vol, ip, ind, h, cid, "mls", "rkpm", cond_max)
    kernel = k2 if dim == 2 else k3
    expected, keep = [], []
    for q in range(n):
        M = np.zeros((dim + 1, dim + 1))
        for j in ind[ip[q]:ip[q + 1]]:
            w = kernel(cid, *(x[q] - x[j]), h)[0] * vol[j]
            p = np.r_[1.0, (x[j] - x[q]) / h]
            M += w * np.outer(p, p)
        s = np.r_[M[0, 0], np.full(dim, np.trace(M[1:, 1:]) / dim)] ** -0.5
        A = M * np.outer(s, s)
        c = np.linalg.norm(A, 1) * np.linalg.norm(np.linalg.inv(A), 1)
        expected.append(c > cond_max)
        keep.append(abs(c / cond_max - 1.0) > 1e-6)
    expected, keep = np.array(expected), np.array(keep)
    assert 0.1 * n < expected.sum() < 0.9 * n          # both sides are tested
    np.testing.assert_array_equal(sf.fallback[keep] == 1, expected[keep])


@pytest.mark.parametrize("dim", [2, 3])
def test_gradients_are_one_dim_by_nnz_block(dim):
    """``sf.dN`` is one (dim, nnz) array, the block the MLS row wrote:
    ``sf.grads`` are its rows, not copies; a fluid-column view stacks its
    own."""
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 1.0, (300, dim))
    h = 0.13 if dim == 2 else 0.2
    ip, ind = neighbor_lists(x, x, 2 * h)
    sf = shape_functions(x, x, np.full(len(x), 1.0 / len(x)), ip, ind, h,
                         KERNELS["cubic"], "mls", "rkpm", 20.0)
    assert sf.dN.shape == (dim, len(ind)) and sf.dN.flags["C_CONTIGUOUS"]
    assert all(np.shares_memory(sf.dN, g) for g in sf.grads)
    np.testing.assert_array_equal(sf.dN, np.stack(sf.grads))
    sub = sf.fluid_columns(len(x) // 2)
    np.testing.assert_array_equal(sub.dN, np.stack(sub.grads))
