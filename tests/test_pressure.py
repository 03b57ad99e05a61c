"""The pressure Poisson matrix K = G^T diag(W/rho) G of the Galerkin MLS
functions (gsph.pressure) as a PETSc Mat, its Dirichlet rows and KSP solve,
and one projection (gsph.projection): against a dense assembly, SPD on a
jittered block, the exact pressure of a hydrostatic column, a projected
field that a second projection leaves unchanged, a failed solve's report."""
import numpy as np
import pytest
from petsc4py import PETSc

from gsph import pressure as P
from gsph.case import lattice
from gsph.kernels import KERNELS, SUPPORT
from gsph.neighbors import neighbor_lists
from gsph.projection import project
from gsph.shape import shape_functions

RHO0, G = 1000.0, 9.81


def block(nx=16, jitter=0.0, seed=0, dx=0.05):
    """Shape functions (linear MLS, cubic spline, h = 1.3 dx) of a square
    block of particles at themselves (nodal quadrature)."""
    x = lattice(0.0, nx * dx, 0.0, nx * dx, dx)
    x = x + jitter * dx * np.random.default_rng(seed).uniform(-1, 1, x.shape)
    vol = np.full(len(x), dx * dx)
    h = 1.3 * dx
    ip, ind = neighbor_lists(x, x, SUPPORT * h)
    sf = shape_functions(x, x, vol, ip, ind, h, KERNELS["cubic"], "mls", "rkpm", 20.0,
                         grad_max=2.0)
    return x, vol, sf


def dense(sf, n):
    rows = np.repeat(np.arange(sf.n_points), np.diff(sf.indptr))
    Gx, Gy = np.zeros((sf.n_points, n)), np.zeros((sf.n_points, n))
    Gx[rows, sf.indices] = sf.dNx
    Gy[rows, sf.indices] = sf.dNy
    return Gx, Gy


def mat_dense(A):
    ip, ind, val = A.getValuesCSR()
    n = A.getSize()[0]
    out = np.zeros((n, n))
    out[np.repeat(np.arange(n), np.diff(ip)), ind] = val
    return out


def test_poisson_matrix_matches_dense_assembly():
    """K from the CSR routine against G^T diag(W/rho) G of dense G built
    entry by entry from the same gradients: equal to round-off, symmetric,
    the constants in its null space (16) (sum_j grad N_j = 0)."""
    x, vol, sf = block(jitter=0.2)
    n = len(x)
    rho = RHO0 * (1 + 0.01 * np.random.default_rng(1).uniform(-1, 1, n))
    solver = P.PressureSolver()
    solver.assemble(sf, vol / rho, np.zeros(n, bool), n)
    K = mat_dense(solver.mat)
    Gx, Gy = dense(sf, n)
    ref = Gx.T @ np.diag(vol / rho) @ Gx + Gy.T @ np.diag(vol / rho) @ Gy
    scale = np.abs(ref).max()
    assert np.abs(K - ref).max() < 1e-13 * scale
    assert np.abs(K - K.T).max() < 1e-14 * scale
    assert np.abs(K @ np.ones(n)).max() < 1e-12 * scale
    solver.destroy()


def test_dirichlet_rows_make_it_spd_on_a_jittered_block():
    """With the top row Dirichlet, K (a PETSc Mat) is symmetric positive
    definite on a block jittered by 0.25 dx: every eigenvalue > 0, and CG
    with GAMG converges; without Dirichlet rows the smallest is the
    constants' 0."""
    x, vol, sf = block(jitter=0.25, seed=3)
    n = len(x)
    top = x[:, 1] > x[:, 1].max() - 0.5 * 0.05
    solver = P.PressureSolver()
    solver.assemble(sf, vol / RHO0, top, n)
    K = mat_dense(solver.mat)
    assert np.abs(K - K.T).max() < 1e-14 * np.abs(K).max()
    ev = np.linalg.eigvalsh(K)
    assert ev.min() > 1e-8 * ev.max()
    p = solver.solve(np.ones(n), np.zeros(n))
    assert np.abs(K @ p - 1).max() < 1e-8
    solver.assemble(sf, vol / RHO0, np.zeros(n, bool), n)
    ev0 = np.linalg.eigvalsh(mat_dense(solver.mat))
    assert abs(ev0[0]) < 1e-12 * ev0[-1] < ev0[1]
    solver.destroy()


@pytest.mark.parametrize("jitter", [0.0, 0.2])
def test_hydrostatic_column_pressure_is_exact(jitter):
    """A column at rest under gravity, its surface row Dirichlet at the
    exact p = rho0 g (y_s - y), the walls (sides, bottom) the weak form's
    natural condition: CG + GAMG gives every particle's p to the solver's
    tolerance and the corrected velocity is zero (linear MLS reproduces
    the linear field, and K = D rho^-1 G)."""
    x, vol, sf = block(nx=20, jitter=jitter, seed=5)
    n = len(x)
    dx = 0.05
    top = x[:, 1] > 20 * dx - 1.2 * dx           # the surface row
    ys = 20 * dx
    exact = RHO0 * G * (ys - x[:, 1])
    gvec = np.tile([0.0, -G], (n, 1))
    dt = 1e-3
    solver = P.PressureSolver(rtol=1e-12)
    res = project(sf, vol, np.full(n, RHO0), dt * gvec, dt, top, exact, solver)
    err = np.abs(res.pressure - exact).max() / (RHO0 * G * ys)
    assert err < 1e-8, err
    assert np.abs(res.velocity).max() < 1e-8 * G * dt
    solver.destroy()


def test_projected_field_is_unchanged_by_a_second_projection():
    """A random field projected once has D u = 0 on the free rows (to the
    KSP's tolerance); projecting it again gives p = 0 and leaves it
    unchanged; the projection never adds kinetic energy."""
    x, vol, sf = block(jitter=0.2, seed=7)
    n = len(x)
    top = x[:, 1] > x[:, 1].max() - 0.025
    rho = np.full(n, RHO0)
    u0 = np.random.default_rng(8).normal(size=(n, 2))
    solver = P.PressureSolver(rtol=1e-12)
    dt = 1e-3
    first = project(sf, vol, rho, u0, dt, top, np.zeros(n), solver)
    assert first.divergence < 1e-9 * dt * np.abs(u0).max() / 0.05
    energy = lambda u: float((vol * (u ** 2).sum(1)).sum())   # noqa: E731
    assert energy(first.velocity) < energy(u0)
    second = project(sf, vol, rho, first.velocity, dt, top, np.zeros(n), solver,
                     guess=np.zeros(n))
    scale = np.abs(first.velocity).max()
    assert np.abs(second.velocity - first.velocity).max() < 1e-8 * scale
    assert np.abs(second.pressure).max() < 1e-8 * np.abs(first.pressure).max()
    solver.destroy()


def test_failed_solve_names_the_reason():
    """A KSP that stops before converging (-pressure_ksp_max_it 2) raises
    PressureSolveError with PETSc's reason and the options to tune."""
    x, vol, sf = block(jitter=0.2)
    n = len(x)
    db = PETSc.Options()
    db.setValue("pressure_ksp_max_it", 2)
    try:
        solver = P.PressureSolver()
    finally:
        db.delValue("pressure_ksp_max_it")
    top = x[:, 1] > x[:, 1].max() - 0.025
    solver.assemble(sf, vol / RHO0, top, n)
    with pytest.raises(P.PressureSolveError, match=r"DIVERGED_MAX_IT.*-pressure_ksp_"):
        solver.solve(np.random.default_rng(0).normal(size=n), np.zeros(n))
    solver.destroy()


def test_corrected_operator_matches_dense_assembly():
    """The Petrov-Galerkin operator with the value penalty, K + diag(xi)
    N^T W rho^-1 G + beta (I - N)^T diag(c) (I - N), from the one-pass
    CSR routine against dense matrices built from the same functions."""
    x, vol, sf = block(jitter=0.2, seed=4)
    n = len(x)
    rho = np.full(n, RHO0)
    xi = np.random.default_rng(5).normal(size=(n, 2)) * 20.0
    ptr, ind, val, sym = P.operator_csr(sf, vol / rho, n, n, xi, 0.7)
    rows = np.repeat(np.arange(n), np.diff(ptr))
    A, S = np.zeros((n, n)), np.zeros((n, n))
    A[rows, ind], S[rows, ind] = val, sym
    Gx, Gy = dense(sf, n)
    N = np.zeros((n, n))
    N[np.repeat(np.arange(n), np.diff(sf.indptr)), sf.indices] = sf.N
    c = vol / rho
    K = Gx.T @ np.diag(c) @ Gx + Gy.T @ np.diag(c) @ Gy
    cr = c * (Gx ** 2 + Gy ** 2).sum(1)
    R = (np.eye(n) - N).T @ np.diag(cr) @ (np.eye(n) - N)
    C = np.diag(xi[:, 0]) @ N.T @ np.diag(c) @ Gx + np.diag(xi[:, 1]) @ N.T @ np.diag(c) @ Gy
    scale = np.abs(K).max()
    assert np.abs(S - (K + 0.7 * R)).max() < 1e-13 * scale
    assert np.abs(A - (K + 0.7 * R + C)).max() < 1e-12 * scale
