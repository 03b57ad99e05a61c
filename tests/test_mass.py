"""Mass treatments (55)-(59): consistent matrix (42) as a PETSc Mat, its
row sums against the row-sum lumping (56), sum_i M_i = M (57), the KSP
solves (assembled M; factored N^T D N without M) and their failure report;
a few steps with the consistent mass on every kind of case (boundary nodes,
periodic, two fluids, moving walls, an inflow resize)."""
import json

import numpy as np
import pytest
from petsc4py import PETSc

from conftest import make_sim, run_driver_in_process
from gsph.mass import ConsistentMass, MassSolveError, consistent_mass_csr
from gsph.neighbors import neighbor_lists
from gsph.shape import shape_functions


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


def shape_matrix(sim, x, rho):
    """Dense N_kj = N_j(x_k) from gsph.shape for the same points, apart from
    the evaluation that made ``ev.shape_particles`` (the fused nodal pass)."""
    vol = sim.mass / rho
    ip, ind = neighbor_lists(x, x, sim.cfg.cutoff, sim.cfg.box)
    sf = shape_functions(x, x, vol, ip, ind, sim.cfg.h, sim.cfg.kernel_id, sim.opts["shape"],
                         sim.opts["weight"], sim.opts["mls_cond_max"])
    n = len(x)
    N = np.zeros((n, n))
    for k in range(n):
        s = slice(sf.indptr[k], sf.indptr[k + 1])
        N[k, sf.indices[s]] = sf.N[s]
    return N


def dense_mass(sim, x, rho):
    N = shape_matrix(sim, x, rho)
    W = sim.mass / rho
    return N.T @ np.diag(rho * W) @ N       # (42) m_ij = sum_k rho_k N_i N_j W_k


def test_consistent_mass_matches_definition(drop):
    """The CSR of (42) from the run's shape functions against N^T D N of an
    independent dense N (measured 1.9e-16 of max |m_ij|)."""
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    mp, mi, mv = consistent_mass_csr(sf.indptr, sf.indices, sf.N, sim.mass, n)
    for i in range(n):                                  # PETSc needs sorted rows
        assert np.all(np.diff(mi[mp[i]:mp[i + 1]]) > 0)
    M = np.zeros((n, n))
    for i in range(n):
        M[i, mi[mp[i]:mp[i + 1]]] = mv[mp[i]:mp[i + 1]]
    ref = dense_mass(sim, x, rho)
    np.testing.assert_allclose(M, ref, rtol=0, atol=1e-15 * np.abs(ref).max())
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15 * np.abs(ref).max())


def test_row_sums_equal_lumped_and_total_mass(drop):
    """The evaluation's row-sum masses (56) against the row sums of the
    independent (42) (measured 6.7e-16 relative), their total against the
    physical mass (57) (measured 1.4e-16; checked at the round-off of the
    sum)."""
    sim, x, rho, ev = drop
    ref = dense_mass(sim, x, rho)
    np.testing.assert_allclose(ref.sum(1), ev.lumped_mass, rtol=2e-15, atol=0)   # (56)
    assert abs(ev.lumped_mass.sum() - sim.mass.sum()) < 1e-15 * sim.mass.sum()  # (57)


def test_ksp_solves_consistent_system(drop):
    """The default (assembled) solve from a zero guess: residual against the
    independent M (measured 7.8e-13 of max |F|)."""
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    cm = ConsistentMass()
    M = cm.assemble(sf.indptr, sf.indices, sf.N, sim.mass, n)
    assert M.getType() in ("seqaij", "aij")
    ref = dense_mass(sim, x, rho)
    a_true = np.column_stack([np.sin(3 * x[:, 0]), np.cos(2 * x[:, 1])])
    F = ref @ a_true
    a = cm.solve(F, np.zeros_like(F))
    np.testing.assert_allclose(ref @ a, F, rtol=0, atol=2.5e-12 * np.abs(F).max())
    assert cm.iterations[-1] > 0
    cm.destroy()


# measured (2026-12-15): relative residual of M a = F, error of a
SOLVE_TOL = {"factored": (2e-13, 3e-10),      # 6.0e-14, 9.8e-11 (32 iterations)
             "assembled": (2.5e-12, 4e-10)}   # 7.8e-13, 1.2e-10 (825 iterations)


@pytest.mark.parametrize("solver, guess", [("factored", 0.1), ("assembled", None)])
def test_both_solvers_give_the_exact_acceleration(drop, solver, guess):
    """M a = F with F = M a_true for a smooth a_true, M of (42) from an
    independent dense N: the factored solve (N^T y = F, N a = y / (rho W),
    M never formed) from a guess off by 0.1 and the assembled one from zero
    recover a_true, and their M a equals F."""
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    ref = dense_mass(sim, x, rho)
    a_true = np.column_stack([np.sin(3 * x[:, 0]), np.cos(2 * x[:, 1])])
    F = ref @ a_true
    cm = ConsistentMass(solver=solver)
    op = cm.assemble(sf.indptr, sf.indices, sf.N, sim.mass, n)
    assert op.getSize() == (n, n)
    g = np.zeros_like(a_true) if guess is None else a_true + guess
    g0 = g.copy()
    a = cm.solve(F, g)
    res, err = SOLVE_TOL[solver]
    np.testing.assert_allclose(ref @ a, F, rtol=0, atol=res * np.abs(F).max())
    np.testing.assert_allclose(a, a_true, rtol=0, atol=err * np.abs(a_true).max())
    assert cm.iterations[-1] > 0
    np.testing.assert_array_equal(g, g0)      # the guess is not touched
    cm.destroy()


def test_factored_operator_is_the_shape_matrix(drop):
    """The factored solver's Mat holds N_kj = N_j(x_k) of an independent
    dense N, rows sorted, so N^T diag(rho W) N is (42)'s M.  To round-off:
    the dense N comes from another compiled kernel, which a fresh build can
    round differently (docs/known-problems.md 17)."""
    sim, x, rho, ev = drop
    sf = ev.shape_particles
    n = sim.n_fluid
    cm = ConsistentMass(solver="factored")
    A = cm.assemble(sf.indptr, sf.indices, sf.N, sim.mass, n)
    Nd = shape_matrix(sim, x, rho)
    ip, ind, val = A.getValuesCSR()
    got = np.zeros((n, n))
    for k in range(n):
        assert np.all(np.diff(ind[ip[k]:ip[k + 1]]) > 0)
        got[k, ind[ip[k]:ip[k + 1]]] = val[ip[k]:ip[k + 1]]
    np.testing.assert_allclose(got, Nd, rtol=0, atol=1e-15)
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


QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
CONSISTENT = ("-gsph_mass", "consistent")            # the defaults: polynomial, cubic
ITERATED = CONSISTENT + ("-gsph_mass_solver", "iterated")
FACTORED = ("-gsph_mass", "consistent", "-gsph_mass_solver", "factored", "-gsph_kernel",
            "wendland2", "-gsph_shape", "shepard", "-gsph_scheme", "leapfrog")
# each kind of case: (its options, what its summary must show)
KINDS = {
    "boundary_nodes": (("-gsph_case", "hydrostatic", "-gsph_hydrostatic_ny", "8",
                        "-gsph_wall_nodes", "freeslip"), {"n_fixed": lambda n: n > 0}),
    "boundary_nodes_free_surface": (("-gsph_case", "drop_impact", "-gsph_resolution", "0.5",
                                     "-gsph_wall_nodes", "freeslip"),
                                    {"n_fixed": lambda n: n > 0}),
    "periodic_channel": (("-gsph_case", "poiseuille", "-gsph_poiseuille_ny", "10"),
                         {"n_fixed": lambda n: n > 0}),
    "periodic_box": (("-gsph_case", "taylor_green", "-gsph_taylor_green_nx", "12"), {}),
    "two_fluids": (("-gsph_case", "two_fluid_dam_break", "-gsph_resolution", "0.5"), {}),
    "moving_walls": (("-gsph_case", "gate", "-gsph_gate_nx", "15"),
                     {"gate_lift": lambda y: y > 0}),
}


@pytest.mark.parametrize("solver", ["polynomial", "iterated", "factored"])
@pytest.mark.parametrize("kind", list(KINDS))
def test_consistent_mass_runs_every_kind_of_case(tmp_path, capfd, kind, solver):
    """A few steps with -gsph_mass consistent and its defaults (the
    polynomial solve in every evaluation), with the iterated solve's two
    iterations, and with the converged factored solve (Wendland C2): the run
    ends normally."""
    args, checks = KINDS[kind]
    mass = {"polynomial": CONSISTENT, "iterated": ITERATED, "factored": FACTORED}[solver]
    code, err = run_driver_in_process([*args, *mass, "-ts_max_steps", "3", *QUIET,
                                       "-gsph_output_dir", str(tmp_path)], capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["steps"] == 3 and s["final_time"] > 0
    assert (s["mass"], s["mass_solver"]) == ("consistent", solver)
    if solver != "factored":
        assert s["kernel"] == "cubic"
        assert s["mass_ksp_iterations_mean"] == (2 if solver == "iterated" else 1)
    else:
        assert s["mass_ksp_iterations_mean"] > 0
    for key, ok in checks.items():
        assert ok(s[key]), (key, s[key])


@pytest.mark.parametrize("solver", ["polynomial", "iterated", "factored"])
def test_consistent_mass_runs_across_an_inflow_resize(tmp_path, capfd, solver):
    """The mould at half resolution to 60 us: one row enters (a resize of
    the consistent mass system), the run goes on (measured 2026-12-15 with
    the factored solve: 203 steps, 10 particles injected)."""
    args = {"polynomial": CONSISTENT, "iterated": ITERATED, "factored": FACTORED}[solver]
    code, err = run_driver_in_process(["-gsph_case", "mould_filling", "-gsph_resolution",
                                       "0.5", "-ts_max_time", "6e-5", *args, *QUIET,
                                       "-gsph_output_dir", str(tmp_path)], capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["final_time"] == pytest.approx(6e-5) and s["resizes"] >= 1
    assert s["n_injected"] > 0 and s["n_fluid"] == s["n_fluid_initial"] + s["n_injected"]
    assert (s["mass"], s["mass_solver"]) == ("consistent", solver)
    assert s["mass_ksp_iterations_mean"] > 0
