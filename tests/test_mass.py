"""Mass treatments (55)-(59): consistent matrix (42) as a PETSc Mat, its
row sums against the row-sum lumping (56), sum_i M_i = M (57), the KSP
solves (assembled M; factored N^T D N without M) and their failure report."""
import numpy as np
import pytest
from petsc4py import PETSc

from conftest import make_sim
from gsph.mass import ConsistentMass, MassSolveError, consistent_mass_csr


@pytest.fixture(scope="module")
def drop():
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.1)
    x, v, rho = sim.unpack(sim.Y)
    rng = np.random.default_rng(0)
    x = x + 0.2 * sim.case.dx * rng.uniform(-1, 1, x.shape)   # disordered
    rho = rho * (1 + 0.01 * rng.uniform(-1, 1, rho.shape))
    ev = sim.evaluate(x, v.copy(), rho)
    yield sim, x, rho, ev
    sim.destroy()


def dense_mass(sim, ev, rho):
    sf = ev.shape_particles
    n = sim.n_fluid
    N = np.zeros((n, n))
    for k in range(n):
        s = slice(sf.indptr[k], sf.indptr[k + 1])
        N[k, sf.indices[s]] = sf.N[s]
    W = sim.mass / rho
    return N.T @ np.diag(rho * W) @ N       # (42) m_ij = sum_k rho_k N_i N_j W_k


def test_consistent_mass_matches_definition(drop):
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    mp, mi, mv = consistent_mass_csr(sf.indptr, sf.indices, sf.N, sim.mass, n)
    for i in range(n):                                  # PETSc needs sorted rows
        assert np.all(np.diff(mi[mp[i]:mp[i + 1]]) > 0)
    M = np.zeros((n, n))
    for i in range(n):
        M[i, mi[mp[i]:mp[i + 1]]] = mv[mp[i]:mp[i + 1]]
    ref = dense_mass(sim, ev, rho)
    np.testing.assert_allclose(M, ref, atol=1e-14 * np.abs(ref).max())
    np.testing.assert_allclose(M, M.T, atol=1e-14 * np.abs(ref).max())


def test_row_sums_equal_lumped_and_total_mass(drop):
    sim, x, rho, ev = drop
    ref = dense_mass(sim, ev, rho)
    np.testing.assert_allclose(ref.sum(1), ev.lumped_mass, rtol=1e-12)   # (56)
    assert abs(ev.lumped_mass.sum() - sim.mass.sum()) < 1e-12 * sim.mass.sum()  # (57)


def test_ksp_solves_consistent_system(drop):
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    cm = ConsistentMass()
    M = cm.assemble(sf.indptr, sf.indices, sf.N, sim.mass, n)
    assert M.getType() in ("seqaij", "aij")
    ref = dense_mass(sim, ev, rho)
    a_true = np.column_stack([np.sin(3 * x[:, 0]), np.cos(2 * x[:, 1])])
    F = ref @ a_true
    a = cm.solve(F, np.zeros_like(F))
    np.testing.assert_allclose(ref @ a, F, atol=1e-9 * np.abs(F).max())
    assert cm.iterations[-1] > 0
    cm.destroy()


@pytest.mark.parametrize("solver", ["factored", "assembled"])
def test_both_solvers_give_the_exact_acceleration(drop, solver):
    """M a = F with F = M a_true for a smooth a_true: the factored solve
    (N^T y = F, N a = y / (rho W), M never formed) and the assembled one
    recover a_true, and their M a equals F (dense M of (42))."""
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    ref = dense_mass(sim, ev, rho)
    a_true = np.column_stack([np.sin(3 * x[:, 0]), np.cos(2 * x[:, 1])])
    F = ref @ a_true
    cm = ConsistentMass(solver=solver)
    op = cm.assemble(sf.indptr, sf.indices, sf.N, sim.mass, n)
    assert op.getSize() == (n, n)
    guess = a_true + 0.1       # the previous acceleration stands in as the guess
    a = cm.solve(F, guess)
    np.testing.assert_allclose(ref @ a, F, atol=1e-10 * np.abs(F).max())
    np.testing.assert_allclose(a, a_true, atol=1e-8 * np.abs(a_true).max())
    assert cm.iterations[-1] > 0
    np.testing.assert_array_equal(guess, a_true + 0.1)      # the guess is not touched
    cm.destroy()


def test_factored_operator_is_the_shape_matrix(drop):
    """The factored solver's Mat holds N_kj = N_j(x_k), rows sorted, so
    N^T diag(rho W) N is (42)'s M."""
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    cm = ConsistentMass(solver="factored")
    A = cm.assemble(sf.indptr, sf.indices, sf.N, sim.mass, n)
    Nd = np.zeros((n, n))
    for k in range(n):
        s = slice(sf.indptr[k], sf.indptr[k + 1])
        Nd[k, sf.indices[s]] = sf.N[s]
    ip, ind, val = A.getValuesCSR()
    got = np.zeros((n, n))
    for k in range(n):
        assert np.all(np.diff(ind[ip[k]:ip[k + 1]]) > 0)
        got[k, ind[ip[k]:ip[k + 1]]] = val[ip[k]:ip[k + 1]]
    np.testing.assert_array_equal(got, Nd)
    np.testing.assert_allclose(Nd.T @ np.diag(sim.mass) @ Nd, dense_mass(sim, ev, rho),
                               atol=1e-14 * np.abs(Nd).max() * sim.mass.max())
    cm.destroy()


def test_ksp_failure_reports_reason(drop):
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    db = PETSc.Options()
    db.setValue("mass_ksp_max_it", "2")
    try:
        cm = ConsistentMass()
    finally:
        db.delValue("mass_ksp_max_it")
    cm.assemble(sf.indptr, sf.indices, sf.N, sim.mass, sim.n_fluid)
    F = np.random.default_rng(2).normal(size=(sim.n_fluid, 2))
    with pytest.raises(MassSolveError, match="DIVERGED_ITS|DIVERGED_MAX_IT"):
        cm.solve(F, np.zeros_like(F))
    cm.destroy()
