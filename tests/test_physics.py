"""Fluid model (60)-(65), Galerkin forces (67)-(68), continuity (70),
interpolated velocity (75), initial parameters (99), wall forces (111)-(113)
and their distribution (94)."""
import numpy as np
import pytest

from conftest import make_sim
from gsph import fluid
from gsph.generated import forces2 as forces
from gsph.interpolation import interpolate
from gsph.lennard_jones import distribute, wall_forces
from gsph.neighbors import neighbor_lists
from gsph.shape import shape_functions


@pytest.fixture(scope="module")
def drop():
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.1)
    yield sim
    sim.destroy()


def test_tait_and_hydrostatic_initialisation():
    rho0, c0, gamma, g, H = 1000.0, 20.0, 7.0, 9.81, 0.5
    kappa = fluid.tait_kappa(rho0, c0, gamma)
    z = np.linspace(0, H, 11)
    rho = fluid.hydrostatic_density(z, H, rho0, kappa, gamma, g)       # (65)
    p = fluid.tait_pressure(rho, rho0, kappa, gamma)                   # (64)
    np.testing.assert_allclose(p, rho0 * g * (H - z), rtol=1e-12, atol=1e-9)
    # sound speed: dp/drho at rho0 is c0^2
    e = 1e-6
    dp = (fluid.tait_pressure(rho0 * (1 + e), rho0, kappa, gamma)
          - fluid.tait_pressure(rho0 * (1 - e), rho0, kappa, gamma)) / (2 * e * rho0)
    assert abs(dp - c0 ** 2) < 1e-5 * c0 ** 2


def test_newtonian_stress_is_deviatoric():
    L = np.array([[0.3, 2.0], [0.0, -0.1]])
    s = fluid.newtonian_stress(L, 5.0, 0.2)                            # (60)-(62)
    d = 0.5 * (L + L.T)
    np.testing.assert_allclose(s, -5.0 * np.eye(2) + 0.4 * (d - np.trace(d) / 2 * np.eye(2)))
    assert abs(np.trace(s) + 2 * 5.0) < 1e-14       # deviatoric part is traceless


def test_linear_field_exact_rates_and_initial_parameters(drop):
    sim = drop
    x, _, rho = sim.unpack(sim.Y)
    G = np.array([[0.3, -1.2], [0.7, 0.4]])
    vhat0 = x @ G.T + np.array([0.5, -0.25])
    # (99) through the KSP from a zero guess: the parameters of a linear
    # field are the field (100)-(101), to the KSP tolerance times the
    # condition number of N (measured 6.4e-13 at rtol 1e-15)
    from petsc4py import PETSc
    PETSc.Options().setValue("init_ksp_rtol", "1e-15")
    try:
        v0 = sim.initial_velocity_parameters(vhat0, zero_guess=True)
    finally:
        PETSc.Options().delValue("init_ksp_rtol")
    assert min(sim.init_iterations) > 0
    np.testing.assert_allclose(v0, vhat0, rtol=0, atol=2e-12 * np.abs(vhat0).max())
    # a field N does not reproduce: from the default guess v^0 (not the
    # answer: the parameters differ from it by 0.021) the system (99) holds
    # to the KSP's rtol 1e-12 (measured residual 2.4e-12 of max |v^0|)
    sf = sim.particle_shape_functions(x, rho)
    w = np.column_stack([np.sin(2 * x[:, 1]), x[:, 0] ** 2])
    vw = sim.initial_velocity_parameters(w)
    assert min(sim.init_iterations) > 0 and np.abs(vw - w).max() > 0.01
    r = interpolate(sf.indptr, sf.indices, sf.N, vw) - w
    assert np.abs(r).max() < 7e-12 * np.abs(w).max()
    vhat, drho = forces.particle_rates(sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy,
                                       vhat0, rho)
    # (75), (70) of a linear field (measured 6.7e-16 and 1.4e-14 relative)
    np.testing.assert_allclose(vhat, vhat0, rtol=0, atol=2e-15)
    np.testing.assert_allclose(drho, -rho * np.trace(G), rtol=5e-14)


def test_uniform_pressure_internal_force(drop):
    sim = drop
    x, v, rho = sim.unpack(sim.Y)
    rho = np.full_like(rho, 1.01 * sim.cfg.rho0)          # uniform p != 0
    sf = sim.particle_shape_functions(x, rho)
    W = sim.mass / rho
    f, lumped, pq = forces.galerkin_forces(
        sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy, W, rho, np.zeros_like(v),
        sim.cfg.rho0, sim.cfg.kappa, sim.cfg.gamma, 0.0, 0.0, 0.0, sim.n_fluid)
    p = pq[0]
    assert p > 0
    scale = p * W.sum() / sim.cfg.h
    # sums to zero, to the round-off of the sum (measured 3e-17; 1.2e-16
    # when the stress rounds differently)
    assert np.abs(f.sum(0)).max() < 1e-15 * scale
    # interior particles of the regular lattice feel no force (measured
    # 8.4e-16 p dx); the boundary rows do (2.1 p dx)
    interior = np.hypot(*x.T) < 1.0 - 4.0 * sim.cfg.h - 0.5 * sim.case.dx
    assert interior.sum() > 20
    assert np.abs(f[interior]).max() < 2.5e-15 * p * sim.case.dx
    assert np.abs(f).max() > p * sim.case.dx


def test_body_force_total(drop):
    sim = drop
    x, v, rho = sim.unpack(sim.Y)
    sf = sim.particle_shape_functions(x, rho)
    W = sim.mass / rho
    g = (0.3, -9.81)
    f, _, _ = forces.galerkin_forces(
        sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy, W, rho, np.zeros_like(v),
        sim.cfg.rho0, 0.0, sim.cfg.gamma, 0.0, g[0], g[1], sim.n_fluid)
    np.testing.assert_allclose(f.sum(0), sim.mass.sum() * np.array(g), rtol=1e-12)  # (68)


@pytest.fixture(scope="module")
def viscous_drop():
    """The drop with a viscosity: the run's evaluation (the fused nodal pass)
    on its lattice, whose interior rows are translation invariant."""
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.1, gsph_viscosity=0.5)
    x, _, rho = (np.array(a) for a in sim.unpack(sim.Y))
    interior = np.hypot(*x.T) < 1.0 - 4.0 * sim.cfg.h - 0.5 * sim.case.dx
    assert sim.evaluator.fused() and interior.sum() > 20
    yield sim, x, rho, interior
    sim.destroy()


def test_evaluation_uniform_pressure_is_p_times_the_geometry(viscous_drop):
    """v = 0, uniform rho: the evaluation's force is -sigma grad N_i W = p
    sum_k grad N_i(x_k) W_k (67) with p of (64) and the geometric sums from
    gsph.shape, apart from the run (measured 4.4e-16 of the largest)."""
    sim, x, _, _ = viscous_drop
    rho = np.full(len(x), 1.01 * sim.cfg.rho0)
    ev = sim.evaluate(x, np.zeros_like(x), rho)
    p = fluid.tait_pressure(rho[0], sim.cfg.rho0, sim.cfg.kappa, sim.cfg.gamma)
    vol = sim.mass / rho
    ip, ind = neighbor_lists(x, x, sim.cfg.cutoff, sim.cfg.box)
    sf = shape_functions(x, x, vol, ip, ind, sim.cfg.h, sim.cfg.kernel_id, sim.opts["shape"],
                         sim.opts["weight"], sim.opts["mls_cond_max"])
    G = np.zeros_like(x)
    for k in range(len(x)):
        s = slice(sf.indptr[k], sf.indptr[k + 1])
        np.add.at(G, sf.indices[s], np.column_stack([sf.dNx[s], sf.dNy[s]]) * vol[k])
    assert np.abs(G).max() > sim.case.dx          # the boundary rows (2.1 dx)
    np.testing.assert_allclose(ev.force, p * G, rtol=0, atol=1.5e-15 * np.abs(p * G).max())


def test_evaluation_quadratic_shear_viscous_force(viscous_drop):
    """u = (y^2, 0) at rho0 (p = 0): the viscous stress mu du/dy = 2 mu y
    is exact at the interior points, so the interior force (67) is
    mu laplace(u) V_i = 2 mu V_i along x and the acceleration 2 mu/rho0
    (measured 2.6e-15 relative)."""
    sim, x, _, interior = viscous_drop
    rho = np.full(len(x), sim.cfg.rho0)
    u = np.column_stack([x[:, 1] ** 2, np.zeros(len(x))])
    ev = sim.evaluate(x, u, rho)
    mu = sim.cfg.mu
    expect = 2.0 * mu * sim.mass[interior] / rho[interior]
    np.testing.assert_allclose(ev.force[interior, 0], expect, rtol=8e-15)
    assert np.abs(ev.force[interior, 1]).max() < 8e-15 * expect.max()
    np.testing.assert_allclose(ev.acceleration[interior, 0], 2.0 * mu / sim.cfg.rho0,
                               rtol=8e-15)


def test_evaluation_uniform_compression_density_rate(viscous_drop):
    """v = -eps x: div v = -2 eps everywhere (a linear field), so the
    evaluation's continuity rate (70) is 2 eps rho at every particle and
    v^ = v (75) (measured 8.8e-15 and 6.2e-16 relative)."""
    sim, x, rho, _ = viscous_drop
    eps = 3.0
    ev = sim.evaluate(x, -eps * x, rho)
    np.testing.assert_allclose(ev.density_rate, 2.0 * eps * rho, rtol=3e-14)
    np.testing.assert_allclose(ev.interpolated_velocity, -eps * x, rtol=0,
                               atol=2e-15 * eps * np.abs(x).max())


@pytest.mark.parametrize("shape", ["sph", "shepard", "mls"])
def test_fused_nodal_pass_equals_the_three_passes(shape):
    """The fused nodal_pass against shape_functions + galerkin_forces_materials
    + particle_rates, on a disordered cloud with extra (fixed) nodes after the
    particles, varying densities, viscosity and bulk viscosity, two fluids'
    materials: the same sums to round-off, the values alone or with the
    gradients, and the gradients themselves."""
    from gsph.neighbors import neighbor_lists
    from gsph.generated.nodal2 import nodal_pass
    from gsph.shape import shape_functions
    rng = np.random.default_rng(3)
    dx, h = 0.1, 0.13
    g = np.arange(16) * dx
    X, Y = np.meshgrid(g, g, indexing="ij")
    xs = np.column_stack([X.ravel(), Y.ravel()]) + 0.2 * dx * rng.uniform(-1, 1, (256, 2))
    n = 200                                     # the last 56 are fixed nodes
    vol = dx * dx * (1 + 0.1 * rng.uniform(-1, 1, 256))
    v = rng.normal(size=(256, 2))
    rho = 1000 * (1 + 0.01 * rng.uniform(-1, 1, n))
    r0q = np.where(np.arange(n) % 2, 1000.0, 800.0)
    kq = np.where(np.arange(n) % 2, 5e4, 3e4)
    muq = np.where(np.arange(n) % 2, 1e-3, 0.05)
    grav = (0.2, -9.81)
    ip, ind = neighbor_lists(xs[:n], xs, 2 * h)
    sf = shape_functions(xs[:n], xs, vol, ip, ind, h, 1, shape, "rkpm", 1e4, grad_max=2.0)
    from gsph import diffusion, shifting
    slope = diffusion.hydrostatic_slopes(rho, r0q, kq, 7.0)
    G = diffusion.density_gradients(sf, xs, rho, r0q, slope, grav, (0.0, 0.0))
    L = shifting.velocity_gradients(sf, v, n)
    f, lumped, pq = forces.galerkin_forces_materials(
        ip, ind, sf.N, sf.dNx, sf.dNy, vol[:n], rho, v, r0q, kq, 7.0, muq,
        grav[0], grav[1], 256, 0.3, 10.0)
    vhat, drho = forces.particle_rates(ip, ind, sf.N, sf.dNx, sf.dNy, v, rho)
    for gradients in (False, True):
        s2, f2, l2, p2, vh2, dr2, G2, L2 = nodal_pass(
            xs, vol, ip, ind, h, 1, shape, "rkpm", 1e4, v, rho, r0q, kq, 7.0, muq, grav,
            0.3, 10.0, gradients=gradients, slope=slope, grad_v=True, grad_max=2.0)
        # the regularisation's field gradients (gsph.regularisation)
        np.testing.assert_allclose(G2, G, rtol=0, atol=1e-12 * np.abs(G).max())
        np.testing.assert_allclose(L2, L, rtol=0, atol=1e-12 * np.abs(L).max())
        np.testing.assert_allclose(s2.N, sf.N, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(s2.fallback, sf.fallback)
        if gradients:
            np.testing.assert_allclose(s2.dNx, sf.dNx, rtol=0, atol=1e-12 / h)
            np.testing.assert_allclose(s2.dNy, sf.dNy, rtol=0, atol=1e-12 / h)
        else:
            assert s2.dNx is None and s2.dNy is None
        scale = np.abs(f).max()
        assert scale > 0 and f2.shape == (256, 2)
        np.testing.assert_allclose(f2, f, rtol=0, atol=1e-12 * scale)      # (67)-(68)
        np.testing.assert_allclose(l2, lumped, rtol=1e-13, atol=0)          # (56)
        np.testing.assert_allclose(p2, pq, rtol=1e-14)                      # (64)
        np.testing.assert_allclose(vh2, vhat, rtol=0, atol=1e-13 * np.abs(v).max())  # (75)
        np.testing.assert_allclose(dr2, drho, rtol=0, atol=1e-12 * np.abs(drho).max())  # (70)


def test_wall_force_law_switch_and_distribution(drop):
    sim = drop
    r0, A = 0.05, 3.0
    xw = np.array([[0.0, 0.0]])
    nw = np.array([[0.0, 1.0]])
    vw = np.zeros((1, 2))
    xf = np.array([[0.0, 0.03], [0.0, 0.06], [0.0, 0.02]])
    vf = np.array([[0.0, -1.0], [0.0, -1.0], [0.0, 1.0]])   # approach, approach (out of range), recede
    mass = np.array([2.0, 2.0, 2.0])
    ip = np.array([0, 1, 2, 3], dtype=np.int32)
    ind = np.zeros(3, dtype=np.int32)
    F, count, _ = wall_forces(ip, ind, xf, vf, mass, xw, nw, vw, r0, A, True, 0.0, False)
    r = 0.03
    expect = 2.0 * A / r * ((r0 / r) ** 4 - (r0 / r) ** 2)            # (113)
    np.testing.assert_allclose(F[0], [0.0, expect])
    assert count == 1 and not F[1].any() and not F[2].any()           # (112)
    F2, _, _ = wall_forces(ip, ind, xf, vf, mass, xw, nw, vw, r0, A, False, 0.0, False)
    assert F2[2, 1] > 0                                               # switch off
    # (94): spreading through a partition of unity keeps the total force
    x, _, rho = sim.unpack(sim.Y)
    sf = sim.particle_shape_functions(x, rho)
    Fb = np.random.default_rng(4).normal(size=(sim.n_fluid, 2))
    f = np.zeros_like(Fb)
    distribute(sf.indptr, sf.indices, sf.N, Fb, f, sim.n_fluid)
    np.testing.assert_allclose(f.sum(0), Fb.sum(0), rtol=1e-11, atol=1e-11)


def test_run_walls_lennard_jones_by_hand():
    """The dam break's own walls (WallSet of the run, r0 = 0.7 h and
    A = 0.1 c0^2 by default): particles approaching the bottom and the
    left wall get the sum of (113) over the wall particles within r0,
    written out here; receding ones nothing (112); with -gsph_wall_distribute
    0 the force stays on the particle."""
    sim = make_sim("dam_break", gsph_dam_break_nx=6, gsph_wall_distribute=0)
    try:
        walls, dx = sim.walls, sim.case.dx
        r0, A = 0.7 * sim.cfg.h, 0.1 * sim.case.c0 ** 2
        lo = walls.x.min(0)
        x = np.array([[0.5 * dx + lo[0] + 3 * dx, lo[1] + 0.6 * r0],    # above the bottom
                      [lo[0] + 0.5 * r0, lo[1] + 5 * dx],               # right of the left wall
                      [lo[0] + 6 * dx, lo[1] + 0.6 * r0]])              # receding
        v = np.array([[0.1, -1.0], [-2.0, 0.3], [0.0, 0.5]])
        mass = np.array([2.0, 3.0, 5.0])
        f = np.zeros_like(x)
        contacts = walls.add_forces(x, v, mass, len(x), None, f)
        expect = np.zeros_like(x)
        for j in range(2):
            r = np.hypot(*(x[j] - walls.x).T)
            near = (r < r0) & (((v[j] - walls.v) * walls.normal).sum(1) < 0)
            q2 = (r0 / r[near]) ** 2
            expect[j] = (mass[j] * A / r[near] * (q2 * q2 - q2)) @ walls.normal[near]  # (113)
        assert contacts == 9 and expect[0, 1] > 0 and expect[1, 0] > 0   # into the fluid
        # measured 4.9e-17 of the largest; the round-off of a few terms allowed
        np.testing.assert_allclose(f, expect, rtol=0, atol=1e-15 * np.abs(expect).max())
    finally:
        sim.destroy()


def test_wall_friction_is_tangential():
    """The no-slip penalty acts on the tangential relative velocity only."""
    r0 = 0.05
    xw = np.array([[0.0, 0.0]]); nw = np.array([[0.0, 1.0]]); vw = np.array([[0.5, 0.0]])
    xf = np.array([[0.0, 0.04]]); vf = np.array([[2.0, 0.3]])       # receding: no LJ
    ip = np.array([0, 1], dtype=np.int32); ind = np.zeros(1, dtype=np.int32)
    F, _, _ = wall_forces(ip, ind, xf, vf, np.array([3.0]), xw, nw, vw, r0, 1.0, True, 10.0, False)
    np.testing.assert_allclose(F[0], [-3.0 * 10.0 * (2.0 - 0.5), 0.0])
