"""The fused 3D nodal pass (gsph.generated.nodal3) and the 3D wall forces
(gsph.generated.forces3): exactness for linear fields (16)-(17), conservation of the
internal forces and partition of unity of the body forces and lumped
masses, a numpy reference of the same formulas, the quasi-2D limit against
the 2D pass, and the wall forces against their formulas (111)-(113), (94)."""
import numpy as np
import pytest

from gsph.lennard_jones import distribute, wall_forces
from gsph.kernels import KERNELS
from gsph.neighbors import neighbor_lists as neighbor_lists3
from gsph.generated.nodal3 import nodal_pass as nodal_pass3
from gsph.shape import shape_functions as shape_functions3

DX = 0.1
H = 1.3 * DX
CUBIC = KERNELS["cubic"]
GAMMA = 7.0
GRAV = (0.3, -0.2, -9.81)


def cloud(n=10, jitter=0.1, seed=0):
    g = np.arange(n) * DX
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    xs = np.stack([X, Y, Z], -1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    xs += jitter * DX * rng.uniform(-1, 1, xs.shape)
    return xs, DX ** 3 * (1 + 0.1 * rng.uniform(-1, 1, len(xs)))


def materials(nq, fluids=2):
    """Two fluids, alternating (or one): rho0, kappa, mu."""
    odd = np.arange(nq) % fluids == 1
    return (np.where(odd, 1000.0, 800.0), np.where(odd, 5e4, 3e4),
            np.where(odd, 1e-3, 0.05))


def run(xs, vol, nq, v, rho, grav=GRAV, shape="mls", fluids=2, **kw):
    ip, ind = neighbor_lists3(xs[:nq], xs, 2 * H, False)
    r0q, kq, muq = materials(nq, fluids)
    return ip, ind, nodal_pass3(xs, vol, ip, ind, H, CUBIC, shape, "rkpm", 1e6, v, rho,
                                r0q, kq, GAMMA, muq, grav, **kw)


def test_linear_fields_are_exact_inside():
    """v = A x + c: v^ = v, L = A, div v = tr A at every point whose
    support lies inside the cloud; a linear density gives G its slope less
    the hydrostatic part s g."""
    xs, vol = cloud()
    n = len(xs)
    rng = np.random.default_rng(1)
    A = rng.normal(size=(3, 3))
    c = rng.normal(size=3)
    v = xs @ A.T + c
    b = rng.normal(size=3) * 10.0
    rho = 1000.0 + xs @ b
    s = 2e-4
    slope = np.full(n, s)
    _, _, (sf, f, lumped, pq, vhat, drho, G, L) = run(xs, vol, n, v, rho, slope=slope,
                                                      grad_v=True, fluids=1)
    inside = np.all((xs > 2 * H + 0.02) & (xs < 9 * DX - 2 * H - 0.02), axis=1)
    assert inside.sum() >= 27 and not sf.fallback[inside].any()
    vs = np.abs(v).max()
    np.testing.assert_allclose(vhat[inside], v[inside], rtol=0, atol=1e-12 * vs)   # (75)
    np.testing.assert_allclose(L[inside], np.tile(A.ravel(), (inside.sum(), 1)),
                               rtol=0, atol=1e-12 * np.abs(A).max())              # (31)
    np.testing.assert_allclose(drho[inside], -rho[inside] * np.trace(A),           # (70)
                               rtol=0, atol=1e-12 * rho.max() * np.abs(A).max())
    np.testing.assert_allclose(G[inside], np.tile(b - s * np.array(GRAV), (inside.sum(), 1)),
                               rtol=0, atol=1e-11 * np.abs(b).max())


def test_internal_forces_sum_to_zero_and_body_forces_to_the_weight():
    """sum_i grad N_i = 0 (16) on every MLS (or Shepard) row: the internal
    forces (67) cancel over the nodes for any density and velocity; with
    sum_i N_i = 1 the body forces (68) sum to sum_k rho_k W_k g and the
    row-sum masses (56) to sum_k rho_k W_k."""
    xs, vol = cloud(seed=4)
    n = len(xs)
    rng = np.random.default_rng(5)
    v = rng.normal(size=(n, 3))
    rho = 1000.0 * (1 + 0.02 * rng.uniform(-1, 1, n))
    _, _, (sf, f0, lumped, *_) = run(xs, vol, n, v, rho, grav=(0.0, 0.0, 0.0),
                                     zeta_per_rho=0.3, p_back=10.0)
    scale = np.abs(f0).sum(0)
    assert scale.min() > 0
    np.testing.assert_allclose(f0.sum(0), 0.0, rtol=0, atol=1e-13 * scale.max())
    mass = rho * vol
    np.testing.assert_allclose(lumped.sum(), mass.sum(), rtol=1e-12)
    _, _, (_, f, *_) = run(xs, vol, n, v, rho, zeta_per_rho=0.3, p_back=10.0)
    weight = mass.sum() * np.array(GRAV)
    np.testing.assert_allclose((f - f0).sum(0), weight, rtol=1e-12)
    np.testing.assert_allclose(f.sum(0), weight, rtol=0,
                               atol=1e-12 * np.abs(weight).max() + 1e-13 * scale.max())


def reference(xs, vol, ip, ind, sf, v, rho, grav, zeta, p_back, slope):
    """The nodal pass's formulas in numpy on the stored functions."""
    nq = len(ip) - 1
    r0q, kq, muq = materials(nq)
    k = np.repeat(np.arange(nq), np.diff(ip))
    dN = np.stack([sf.dNx, sf.dNy, sf.dNz], 1)
    vj = v[ind]
    vhat = np.zeros((nq, 3))
    np.add.at(vhat, k, sf.N[:, None] * vj)                                   # (75)
    L = np.zeros((nq, 3, 3))
    np.add.at(L, k, vj[:, :, None] * dN[:, None, :])                         # (31)/(62)
    tr = np.trace(L, axis1=1, axis2=2)
    p = kq * ((rho / r0q) ** GAMMA - 1.0) + p_back                           # (64)
    eye = np.eye(3)
    d = 0.5 * (L + L.transpose(0, 2, 1))
    sigma = (-p[:, None, None] * eye + 2 * muq[:, None, None] * (d - tr[:, None, None] / 3 * eye)
             + (zeta * rho * tr)[:, None, None] * eye)                       # (60)-(62)
    w = vol[:nq]
    g = np.asarray(grav)
    fk = (-np.einsum("pab,pb->pa", sigma[k], dN) * w[k, None]                # (67)
          + sf.N[:, None] * (rho[k] * w[k])[:, None] * g)                    # (68)
    f = np.zeros((len(xs), 3))
    np.add.at(f, ind, fk)
    lumped = np.bincount(ind, rho[k] * sf.N * w[k], minlength=len(xs))       # (56)
    fluid = ind < nq
    jf = np.where(fluid, ind, 0)
    same = fluid & (r0q[jf] == r0q[k])
    dr = rho[jf] - rho[k] - 0.5 * (slope[k] + slope[jf]) * ((xs[jf] - xs[k]) @ g)
    G = np.zeros((nq, 3))
    np.add.at(G, k, np.where(same, dr, 0.0)[:, None] * dN)
    return f, lumped, p, vhat, -rho * tr, G, L.reshape(nq, 9)


@pytest.mark.parametrize("shape", ["sph", "shepard", "mls"])
def test_nodal_pass3_equals_a_numpy_reference(shape):
    """Particles followed by fixed nodes (the last 100), varying volumes,
    densities, two fluids, viscosity, bulk viscosity and background
    pressure; the values alone or with the gradients."""
    xs, vol = cloud(seed=6)
    nq = len(xs) - 100
    rng = np.random.default_rng(7)
    v = rng.normal(size=(len(xs), 3))
    rho = 1000 * (1 + 0.01 * rng.uniform(-1, 1, nq))
    r0q, kq, _ = materials(nq)
    slope = r0q ** 2 / (GAMMA * kq) * (rho / r0q) ** (2 - GAMMA)
    ip, ind = neighbor_lists3(xs[:nq], xs, 2 * H, False)
    sf = shape_functions3(xs[:nq], xs, vol, ip, ind, H, CUBIC, shape, "rkpm", 1e6)
    ref = reference(xs, vol, ip, ind, sf, v, rho, GRAV, 0.3, 10.0, slope)
    names = ("f", "lumped", "p", "vhat", "drho", "G", "L")
    for gradients in (False, True):
        _, _, (s2, *out) = run(xs, vol, nq, v, rho, shape=shape, zeta_per_rho=0.3,
                               p_back=10.0, gradients=gradients, slope=slope, grad_v=True)
        assert out[0].shape == (len(xs), 3) and out[5].shape == (nq, 3)
        for name, a, b in zip(names, out, ref):
            assert a.shape == b.shape, name
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max(),
                                       err_msg=name)
        np.testing.assert_array_equal(s2.fallback, sf.fallback)
        np.testing.assert_allclose(s2.N, sf.N, rtol=0, atol=1e-14)
        if gradients:
            for a, b in ((s2.dNx, sf.dNx), (s2.dNy, sf.dNy), (s2.dNz, sf.dNz)):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 / H)
        else:
            assert s2.dNx is None and s2.dNy is None and s2.dNz is None


def test_gradients_kept_or_not_give_the_same_values():
    xs, vol = cloud(seed=8)
    n = len(xs)
    rng = np.random.default_rng(9)
    v = rng.normal(size=(n, 3))
    rho = 1000 * (1 + 0.01 * rng.uniform(-1, 1, n))
    ip, ind, (s0, *out0) = run(xs, vol, n, v, rho)
    _, _, (s1, *out1) = run(xs, vol, n, v, rho, gradients=True)
    np.testing.assert_array_equal(s1.N, s0.N)
    sf = shape_functions3(xs, xs, vol, ip, ind, H, CUBIC, "mls", "rkpm", 1e6)
    # the row routine is compiled into each caller: under fastmath the last
    # bits may differ (contracted multiply-adds, and the vectorised sums'
    # order: one fresh compile gave 5.6e-17 in the values)
    np.testing.assert_allclose(s1.N, sf.N, rtol=0, atol=1e-15)
    for a, b in ((s1.dNx, sf.dNx), (s1.dNy, sf.dNy), (s1.dNz, sf.dNz)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 / H)
    for a, b in zip(out0[:5], out1[:5]):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * np.abs(b).max())
    assert out0[5].shape == (0, 3) and out0[6].shape == (0, 9)
    # the restriction to the fluid columns keeps the rows
    sub = sf.fluid_columns(n - 50)
    assert sub.n_points == n and int(sub.indices.max()) < n - 50
    assert sub.dNz is not None and len(sub.dNz) == len(sub.indices)
    assert sf.fluid_columns(n) is sf


def extruded(levels=7, seed=0):
    """A 2D jittered cloud repeated on ``levels`` z levels symmetric about
    z = 0 (as in tests/test_dim3.py); the 3D node of 2D node ``c`` on level
    ``l`` is ``c * levels + l``."""
    g = np.arange(0.0, 1.0, DX) + DX / 2
    X, Y = np.meshgrid(g, g)
    xs2 = np.column_stack([X.ravel(), Y.ravel()])
    xs2 += 0.25 * DX * np.random.default_rng(seed).uniform(-1, 1, xs2.shape)
    z = (np.arange(levels) - (levels - 1) / 2) * DX
    xs3 = np.column_stack([np.repeat(xs2, levels, 0), np.tile(z, len(xs2))])
    return xs2, xs3


@pytest.mark.parametrize("weight", ["rkpm", "mls"])
def test_quasi_2d_cloud_reduces_to_the_2d_pass(weight):
    """The tensor kernel on the extruded cloud, a velocity independent of z
    with no z component: on the middle level (a plane of symmetry, the
    odd z moments vanish and the moment matrix splits) the column sums of
    the 3D functions are the 2D ones, so v^, the in-plane L and the density
    rate of the 3D pass are those of the 2D nodal_pass."""
    from gsph.neighbors import neighbor_lists
    from gsph.generated.nodal2 import nodal_pass
    nz = 7
    xs2, xs3 = extruded(nz)
    n2 = len(xs2)
    rng = np.random.default_rng(10)
    v2 = rng.normal(size=(n2, 2))
    v3 = np.column_stack([np.repeat(v2, nz, 0), np.zeros(n2 * nz)])
    rho2 = 1000 * (1 + 0.01 * rng.uniform(-1, 1, n2))
    kid = KERNELS["cubic_tensor"]
    ip2, ind2 = neighbor_lists(xs2, xs2, 2 * H, True)
    ip3, ind3 = neighbor_lists3(xs3, xs3, 2 * H, True)
    one = np.ones(n2)
    s2, _, _, _, vh2, dr2, _, L2 = nodal_pass(
        xs2, np.full(n2, DX ** 2), ip2, ind2, H, kid, "mls", weight, 1e6, v2, rho2,
        1000 * one, 5e4 * one, GAMMA, 1e-3 * one, GRAV[:2], grad_v=True)
    one = np.ones(n2 * nz)
    s3, _, _, _, vh3, dr3, _, L3 = nodal_pass3(
        xs3, np.full(n2 * nz, DX ** 3), ip3, ind3, H, kid, "mls", weight, 1e6, v3,
        np.repeat(rho2, nz), 1000 * one, 5e4 * one, GAMMA, 1e-3 * one, GRAV, grad_v=True)
    mid = np.arange(n2) * nz + nz // 2
    np.testing.assert_array_equal(s3.fallback[mid], s2.fallback)
    vs = np.abs(v2).max()
    np.testing.assert_allclose(vh3[mid, :2], vh2, rtol=0, atol=1e-10 * vs)
    np.testing.assert_allclose(vh3[mid, 2], 0.0, rtol=0, atol=1e-12 * vs)
    Ls = np.abs(L2).max()
    np.testing.assert_allclose(L3[mid][:, [0, 1, 3, 4]], L2, rtol=0, atol=1e-10 * Ls)
    np.testing.assert_allclose(L3[mid][:, [2, 5, 6, 7, 8]], 0.0, rtol=0, atol=1e-12 * Ls)
    np.testing.assert_allclose(dr3[mid], dr2, rtol=0, atol=1e-10 * np.abs(dr2).max())


def test_quasi_2d_radial_kernel_keeps_the_symmetry_only():
    """The radial cubic spline on the same cloud: its column sums are not
    the 2D spline, so the 3D pass is not the 2D one, but the middle level
    is still a plane of symmetry: no z velocity, no z derivative."""
    nz = 7
    xs2, xs3 = extruded(nz)
    n2 = len(xs2)
    rng = np.random.default_rng(11)
    v3 = np.column_stack([np.repeat(rng.normal(size=(n2, 2)), nz, 0), np.zeros(n2 * nz)])
    vol = np.full(n2 * nz, DX ** 3)
    _, _, (_, _, _, _, vh3, _, _, L3) = run(xs3, vol, n2 * nz, v3,
                                             np.full(n2 * nz, 1000.0), grad_v=True)
    mid = np.arange(n2) * nz + nz // 2
    np.testing.assert_allclose(vh3[mid, 2], 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(L3[mid][:, [2, 5, 6, 7, 8]], 0.0, rtol=0,
                               atol=1e-12 * np.abs(L3).max())


def wall_setup(seed=12, n=300, m=200):
    rng = np.random.default_rng(seed)
    xw = rng.uniform(0, 1, (m, 3))
    nw = rng.normal(size=(m, 3))
    nw /= np.linalg.norm(nw, axis=1)[:, None]
    vw = 0.1 * rng.normal(size=(m, 3))
    xf = rng.uniform(0, 1, (n, 3))
    vf = rng.normal(size=(n, 3))
    mass = rng.uniform(1, 2, n)
    return xf, vf, mass, xw, nw, vw


def wall_reference(ip, ind, xf, vf, mass, xw, nw, vw, r0, A, switch, friction):
    """(111)-(113) pair by pair in numpy, the friction on the nearest wall
    particle in range."""
    j = np.repeat(np.arange(len(xf)), np.diff(ip))
    k = ind
    r = np.linalg.norm(xf[j] - xw[k], axis=1)
    on = (r < r0) & (r > 0)
    if switch:
        on &= np.einsum("pa,pa->p", vf[j] - vw[k], nw[k]) < 0                  # (112)
    q2 = (r0 / np.where(on, r, r0)) ** 2
    mag = np.where(on, mass[j] * A / np.where(on, r, 1.0) * (q2 * q2 - q2), 0.0)  # (113)
    F = np.zeros((len(xf), 3))
    np.add.at(F, j, mag[:, None] * nw[k])
    if friction > 0:
        for q in range(len(xf)):
            s = slice(ip[q], ip[q + 1])
            near = r[s] < r0
            if near.any():
                kb = ind[s][np.argmin(np.where(near, r[s], np.inf))]
                dv = vf[q] - vw[kb]
                F[q] -= mass[q] * friction * (dv - (dv @ nw[kb]) * nw[kb])
    return F, int(on.sum())


@pytest.mark.parametrize("switch", [False, True])
@pytest.mark.parametrize("friction", [0.0, 2.5])
def test_wall_forces3_against_the_formulas(switch, friction):
    """The one kernel of (111)-(113) in 3D against the formulas written
    out, its reactions on the wall particles summing to minus the fluid's
    forces (Newton's third law, to round-off), and in a plane the 2D law."""
    xf, vf, mass, xw, nw, vw = wall_setup()
    r0, A = 0.12, 3.0
    ip, ind = neighbor_lists3(xf, xw, 1.5 * r0)       # some pairs out of range
    F, count, R = wall_forces(ip, ind, xf, vf, mass, xw, nw, vw, r0, A, switch, friction,
                              True)
    Fr, cr = wall_reference(ip, ind, xf, vf, mass, xw, nw, vw, r0, A, switch, friction)
    assert count == cr > 0
    np.testing.assert_allclose(F, Fr, rtol=0, atol=1e-12 * np.abs(Fr).max())
    assert R.shape == xw.shape and np.count_nonzero(R.any(1)) > 1
    np.testing.assert_allclose(R.sum(0), -F.sum(0), rtol=0, atol=1e-12 * np.abs(F).sum())
    # in a plane, with in-plane normals and velocities: the 2D law
    flat = [a.copy() for a in (xf, vf, xw, nw, vw)]
    for a in flat:
        a[:, 2] = 0.0
    xf0, vf0, xw0, nw0, vw0 = flat
    nw0 /= np.linalg.norm(nw0, axis=1)[:, None]
    ip, ind = neighbor_lists3(xf0, xw0, 1.5 * r0)
    F3, c3, _ = wall_forces(ip, ind, xf0, vf0, mass, xw0, nw0, vw0, r0, A, switch,
                            friction, False)
    F2, c2, _ = wall_forces(ip, ind, xf0[:, :2].copy(), vf0[:, :2].copy(), mass,
                            xw0[:, :2].copy(), nw0[:, :2].copy(), vw0[:, :2].copy(),
                            r0, A, switch, friction, False)
    assert c3 == c2
    np.testing.assert_allclose(F3[:, :2], F2, rtol=0, atol=1e-12 * np.abs(F2).max())
    assert np.all(F3[:, 2] == 0.0)


def test_distribute3_spreads_and_conserves_the_force():
    """Rows that are partitions of unity, some sharing boundary columns
    (>= n_fluid): each F_j reaches the fluid whole (94), in the shares
    N_i / sum_fluid N on the mixed rows."""
    rng = np.random.default_rng(13)
    n_rows, n_fluid, n_cols = 80, 150, 180
    lens = rng.integers(5, 20, n_rows)
    ip = np.concatenate([[0], np.cumsum(lens)]).astype(np.int32)
    ind = np.concatenate([rng.choice(n_cols if q % 3 == 0 else n_fluid, m, replace=False)
                          for q, m in enumerate(lens)]).astype(np.int32)
    N = rng.uniform(0.1, 1.0, len(ind))
    row = np.repeat(np.arange(n_rows), lens)
    N /= np.bincount(row, N)[row]                 # sum_i N_i = 1 on every row
    F = rng.normal(size=(n_rows, 3))
    F[5] = 0.0
    f0 = rng.normal(size=(n_cols, 3))             # adds to what is there
    f = f0.copy()
    distribute(ip, ind, N, F, f, n_fluid)
    fluid = ind < n_fluid
    mixed = np.bincount(row, ~fluid, minlength=n_rows) > 0
    sfl = np.bincount(row, np.where(fluid, N, 0.0))
    share = np.where(fluid, N / np.where(mixed[row], sfl[row], 1.0), 0.0)
    ref = f0.copy()
    np.add.at(ref, ind, share[:, None] * F[row])
    np.testing.assert_allclose(f, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    assert mixed.sum() > 5
    np.testing.assert_allclose((f - f0).sum(0), F.sum(0), rtol=0,
                               atol=1e-13 * np.abs(F).sum())
    np.testing.assert_array_equal(f[n_fluid:], f0[n_fluid:])
    # the first two components are the 2D spreading's
    f2 = f0[:, :2].copy()
    distribute(ip, ind, N, np.ascontiguousarray(F[:, :2]), f2, n_fluid)
    np.testing.assert_allclose(f[:, :2], f2, rtol=0, atol=1e-14 * np.abs(f2).max())
