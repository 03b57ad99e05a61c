"""The per-point terms of gsph.pointwise against their formulas written out:
the Tait pressure (64), the Newtonian stress (60)-(62), the velocity sums
(31)/(62), (70), (75) and the scatter into the forces (67)/(68) and the
row-sum mass (56); and the kernels that use them against the same sums."""
import numpy as np

from gsph import fluid
from gsph.generated import forces2 as forces
from gsph.generated import pointwise2 as pointwise


def _row(seed=5, n_nodes=9, m=6):
    """One point's neighbours and arbitrary shape-function values."""
    rng = np.random.default_rng(seed)
    indices = rng.choice(n_nodes, m, replace=False).astype(np.int32)
    N, dNx, dNy = rng.normal(size=(3, m))
    v = rng.normal(size=(n_nodes, 2))
    return rng, indices, N, dNx, dNy, v


def test_tait_pressure_and_newtonian_stress():
    rho, rho0, kappa, gamma = 1012.0, 1000.0, 5.7e4, 7.0
    mu, zeta_per_rho, p_back = 0.02, 0.3, 40.0
    L = np.array([[0.3, 2.0], [-0.5, -0.1]])
    p = pointwise.tait_pressure(rho, rho0, kappa, gamma) + p_back
    p_hand = kappa * ((rho / rho0) ** gamma - 1.0) + p_back                # (64)
    np.testing.assert_allclose(p, p_hand, rtol=1e-14)
    np.testing.assert_allclose(p - p_back, fluid.tait_pressure(rho, rho0, kappa, gamma),
                               rtol=1e-14)
    s00, s01, s11 = pointwise.newtonian_stress(L[0, 0], L[0, 1], L[1, 0], L[1, 1],
                                               p, mu, zeta_per_rho, rho)
    d = 0.5 * (L + L.T)
    sigma = (-p * np.eye(2) + 2 * mu * (d - np.trace(d) / 2 * np.eye(2))       # (60)-(62)
             + zeta_per_rho * rho * np.trace(L) * np.eye(2))
    np.testing.assert_allclose([[s00, s01], [s01, s11]], sigma, rtol=1e-14, atol=1e-14 * p)
    # without bulk viscosity, the numpy reference form
    s00, s01, s11 = pointwise.newtonian_stress(L[0, 0], L[0, 1], L[1, 0], L[1, 1],
                                               p, mu, 0.0, rho)
    np.testing.assert_allclose([[s00, s01], [s01, s11]], fluid.newtonian_stress(L, p, mu),
                               rtol=1e-14, atol=1e-14 * p)


def test_velocity_terms_and_density_rate():
    _, indices, N, dNx, dNy, v = _row()
    m = len(indices)
    vj = v[indices]
    # gradients along the CSR (o = 0) or in a scratch row (o = a)
    for a, o in ((0, 0), (3, 3)):
        Np = np.concatenate([np.zeros(a), N])
        ind = np.concatenate([np.zeros(a, np.int32), indices])
        dx = dNx if o else np.concatenate([np.zeros(a), dNx])
        dy = dNy if o else np.concatenate([np.zeros(a), dNy])
        s0, s1, div, l00, l01, l10, l11 = pointwise.velocity_terms(ind, a, a + m, Np, dx,
                                                                   dy, o, v)
        np.testing.assert_allclose([s0, s1], N @ vj, rtol=1e-14)             # (75)
        L = vj.T @ np.column_stack([dNx, dNy])                              # (31)/(62)
        np.testing.assert_allclose([[l00, l01], [l10, l11]], L, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(div, np.trace(L), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(pointwise.density_rate(1003.0, div),     # (70)
                                   -1003.0 * np.trace(L), rtol=1e-13, atol=1e-12)


def test_forces_and_mass_scatter():
    rng, indices, N, dNx, dNy, _ = _row(seed=7)
    n_nodes = 9
    s00, s01, s11, w, rho, gx, gy = -3.0, 0.4, -2.5, 0.013, 998.0, 0.2, -9.81
    f = rng.normal(size=(n_nodes, 2))        # the scatter adds to what is there
    lumped = rng.uniform(1, 2, n_nodes)
    f0, m0 = f.copy(), lumped.copy()
    pointwise.add_forces_and_mass(f, lumped, indices, 0, len(indices), N, dNx, dNy, 0,
                                  s00, s01, s11, w, rho, gx, gy)
    sigma = np.array([[s00, s01], [s01, s11]])
    for q, i in enumerate(indices):
        grad = np.array([dNx[q], dNy[q]])
        fi = -sigma @ grad * w + N[q] * rho * np.array([gx, gy]) * w          # (67), (68)
        np.testing.assert_allclose(f[i], f0[i] + fi, rtol=1e-13)
        np.testing.assert_allclose(lumped[i], m0[i] + rho * N[q] * w, rtol=1e-14)   # (56)
    rest = np.setdiff1d(np.arange(n_nodes), indices)
    np.testing.assert_array_equal(f[rest], f0[rest])
    np.testing.assert_array_equal(lumped[rest], m0[rest])


def test_three_pass_kernels_are_the_direct_sums():
    """galerkin_forces_materials and particle_rates against the per-point
    formulas summed in numpy over a few points with shared neighbours."""
    rng = np.random.default_rng(11)
    n_nodes, nq = 12, 5
    rows = [rng.choice(n_nodes, rng.integers(3, 8), replace=False) for _ in range(nq)]
    indptr = np.concatenate([[0], np.cumsum([len(r) for r in rows])]).astype(np.int32)
    indices = np.concatenate(rows).astype(np.int32)
    N, dNx, dNy = rng.normal(size=(3, len(indices)))
    v = rng.normal(size=(n_nodes, 2))
    w = rng.uniform(0.01, 0.02, nq)
    rho = 1000 * (1 + 0.01 * rng.uniform(-1, 1, nq))
    rho0, kappa, mu = np.full(nq, 1000.0), np.full(nq, 4e4), np.full(nq, 0.01)
    gx, gy, zeta_per_rho, p_back = 0.1, -9.81, 0.2, 15.0
    f, lumped, pq = forces.galerkin_forces_materials(indptr, indices, N, dNx, dNy, w, rho,
                                                     v, rho0, kappa, 7.0, mu, gx, gy,
                                                     n_nodes, zeta_per_rho, p_back)
    vhat, drho = forces.particle_rates(indptr, indices, N, dNx, dNy, v, rho)
    f_ref, m_ref = np.zeros((n_nodes, 2)), np.zeros(n_nodes)
    for k in range(nq):
        sl = slice(indptr[k], indptr[k + 1])
        j = indices[sl]
        G = np.column_stack([dNx[sl], dNy[sl]])
        L = v[j].T @ G
        p = fluid.tait_pressure(rho[k], rho0[k], kappa[k], 7.0) + p_back
        d = 0.5 * (L + L.T)
        sigma = (-p * np.eye(2) + 2 * mu[k] * (d - np.trace(d) / 2 * np.eye(2))
                 + zeta_per_rho * rho[k] * np.trace(L) * np.eye(2))
        np.testing.assert_allclose(pq[k], p, rtol=1e-14)
        np.testing.assert_allclose(vhat[k], N[sl] @ v[j], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(drho[k], -rho[k] * np.trace(L), rtol=1e-12, atol=1e-10)
        np.add.at(f_ref, j, -(G @ sigma.T) * w[k]
                  + np.outer(N[sl], rho[k] * np.array([gx, gy]) * w[k]))
        np.add.at(m_ref, j, rho[k] * N[sl] * w[k])
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-13 * np.abs(f_ref).max())
    np.testing.assert_allclose(lumped, m_ref, rtol=1e-13, atol=1e-13 * np.abs(m_ref).max())
