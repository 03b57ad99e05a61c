"""Periodic boundaries (image points) and no-slip walls (mirror nodes):
the periodic shape functions, forces, row-sum masses and rates equal those
of a tiled lattice, internal forces of a periodic cloud sum to zero, start-up Poiseuille flow against its series
solution, the Taylor-Green decay against exp(-8 pi^2 t/Re)."""
import json

import numpy as np
import pytest

from conftest import make_sim, run_gsph
from gsph.generated import forces2 as forces
from gsph.neighbors import neighbor_lists
from gsph.periodic import Periodic
from gsph.shape import shape_functions

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")


def dense(sf, n):
    A = np.zeros((sf.n_points, n))
    for k in range(sf.n_points):
        for p in range(sf.indptr[k], sf.indptr[k + 1]):
            A[k, sf.indices[p]] += sf.N[p]
    return A


@pytest.mark.parametrize("shape", ["mls", "shepard"])
def test_periodic_shape_functions_equal_a_tiled_lattice(shape):
    """N_j(x) with periodic images = N_j(x) of the 3 x 3 tiled cloud with the
    copies' columns added to their node, at every particle (those at the
    sides and corners included); rows sum to 1."""
    sim = make_sim("taylor_green", gsph_taylor_green_nx=12, gsph_shape=shape)
    try:
        x, _, rho = sim.unpack(sim.Y)
        x = np.array(x)
        rng = np.random.default_rng(3)
        x += rng.uniform(-0.2, 0.2, x.shape) * sim.case.dx     # not a lattice
        x = sim.evaluator.approx.wrap(x)
        n = len(x)
        sf = sim.shape_at(x, x, rho)
        L = 1.0
        tiles = [x + (i * L, j * L) for i in (-1, 0, 1) for j in (-1, 0, 1)]
        xs = np.concatenate(tiles)
        vol = np.tile(sim.mass / rho, 9)
        ip, ind = neighbor_lists(x, xs, sim.cfg.cutoff, sim.cfg.box)
        ref = shape_functions(x, xs, vol, ip, ind, sim.cfg.h, sim.cfg.kernel_id, shape,
                              sim.opts["weight"], sim.opts["mls_cond_max"])
        ref.indices = (ref.indices % n).astype(ref.indices.dtype)
        A, B = dense(sf, n), dense(ref, n)
        assert np.abs(A - B).max() < 1e-13
        assert np.abs(A.sum(1) - 1.0).max() < 1e-13
    finally:
        sim.destroy()


@pytest.mark.parametrize("shape, kernel", [("mls", "cubic"), ("shepard", "wendland2")])
def test_periodic_forces_and_rates_equal_a_tiled_lattice(shape, kernel):
    """The evaluation of a periodic cloud (jittered, random v and rho, bulk
    viscosity and a background pressure on) gives at every particle the
    internal forces (67), row-sum masses (56), accelerations, continuity
    rates (70) and interpolated velocities (75) of the centre tile of the
    3 x 3 tiled cloud evaluated without periodicity, with every tiled
    particle a quadrature point (docs/guide.md: to 1e-13; measured
    2026-12-15: 2.4e-15 of the largest entry, worst field)."""
    sim = make_sim("taylor_green", gsph_taylor_green_nx=12, gsph_shape=shape,
                   gsph_kernel=kernel, gsph_bulk_viscosity=0.1,
                   gsph_background_pressure=5.0,
                   # the Galerkin sums alone (the stabilisers: test_regularisation)
                   gsph_delta=0.0, gsph_shift=0.0, gsph_mls_grad_max=1e30)
    try:
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        rng = np.random.default_rng(5)
        x = sim.evaluator.approx.wrap(x + rng.uniform(-0.2, 0.2, x.shape) * sim.case.dx)
        v = v + 0.1 * rng.standard_normal(v.shape)
        rho = rho * (1.0 + 0.01 * rng.standard_normal(rho.shape))
        ev = sim.evaluate(x, v, rho, 0.0)
        c, n, L = sim.cfg, len(x), 1.0
        assert c.p_back == 5.0 and c.zeta_per_rho > 0 and sim.n_fixed == 0
        # the centre tile first: its rows are the first n of the tiled cloud
        shifts = [(0, 0)] + [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if i or j]
        xs = np.concatenate([x + L * np.array(s) for s in shifts])
        vs, rs, vol = np.tile(v, (9, 1)), np.tile(rho, 9), np.tile(sim.mass / rho, 9)
        ip, ind = neighbor_lists(xs, xs, c.cutoff, c.box)
        sf = shape_functions(xs, xs, vol, ip, ind, c.h, c.kernel_id, shape,
                             sim.opts["weight"], sim.opts["mls_cond_max"])
        g = sim.case.gravity
        f, lumped, _ = forces.galerkin_forces(sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy,
                                              vol, rs, vs, c.rho0, c.kappa, c.gamma, c.mu,
                                              g[0], g[1], 9 * n, c.zeta_per_rho, c.p_back)
        vhat, drho = forces.particle_rates(sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy,
                                           vs, rs)
        for name, got, want in (("force", ev.force, f[:n]), ("lumped", ev.lumped_mass,
                                                               lumped[:n]),
                                ("acceleration", ev.acceleration, f[:n] / lumped[:n, None]),
                                ("density rate", ev.density_rate, drho[:n]),
                                ("velocity", ev.interpolated_velocity, vhat[:n])):
            err = np.abs(got - want).max() / np.abs(want).max()
            assert err < 1e-13, f"{name}: {err:.2e}"
    finally:
        sim.destroy()


def test_periodic_images_and_wrap():
    per = Periodic(((0.0, 1.0), (0.0, 2.0)), 0.1)
    x = np.array([[0.05, 0.05], [0.5, 1.0], [0.95, 1.97], [-0.02, 2.01]])
    w = per.wrap(x)
    assert np.allclose(w[3], [0.98, 0.01]) and (w >= 0).all()
    xi, src = per.images(w)
    # corner particle 0: images at +x, +y and +x+y; particle 2 likewise
    assert sorted(src.tolist()) == [0, 0, 0, 2, 2, 2, 3, 3, 3]
    for i in (0, 2, 3):
        for p in xi[src == i]:
            shift = (p - w[i]) / (1.0, 2.0)          # whole periods
            assert np.allclose(shift, np.round(shift)) and np.abs(np.round(shift)).max() == 1
    with pytest.raises(ValueError, match="must exceed twice the kernel support"):
        Periodic(((0.0, 0.15), None), 0.1)


def test_internal_forces_of_a_periodic_cloud_sum_to_zero():
    """sum_i f_i^int = -sum_k sigma_k sum_i grad N_i(x_k) W_k = 0 (partition
    of unity of the periodic cloud): total momentum is conserved."""
    sim = make_sim("taylor_green", gsph_taylor_green_nx=16)
    try:
        x, v, rho = sim.unpack(sim.Y)
        ev = sim.evaluate(np.array(x), np.array(v), np.array(rho))
        scale = np.abs(ev.force).sum()
        assert np.abs(ev.force.sum(0)).max() < 1e-12 * scale
    finally:
        sim.destroy()


def test_poiseuille_body_and_viscous_forces_in_the_channel():
    """At rest at rho0 the channel's interior particles (six spacings from
    the walls) accelerate by the body force F (68) over the row-sum mass
    (56); u = ((y - d/2)^2, 0) adds 2 nu along x (the viscous term of (67),
    exact on the lattice's interior rows).  Periodic: the three passes
    (measured 4.4e-16 and 2.4e-14 relative)."""
    sim = make_sim("poiseuille")
    try:
        x, _, rho = (np.array(a) for a in sim.unpack(sim.Y))
        assert not sim.evaluator.fused() and np.all(rho == sim.cfg.rho0)
        F, nu, dx = sim.case.gravity[0], sim.cfg.mu / sim.cfg.rho0, sim.case.dx
        assert F > 0 and sim.case.gravity[1] == 0
        inner = (x[:, 1] > x[:, 1].min() + 6 * dx) & (x[:, 1] < x[:, 1].max() - 6 * dx)
        assert inner.sum() >= 40
        a0 = sim.evaluate(x, np.zeros_like(x), rho).acceleration
        np.testing.assert_allclose(a0[inner, 0], F, rtol=1.5e-15)
        assert not a0[:, 1].any()
        u = np.column_stack([(x[:, 1] - 0.5e-3) ** 2, np.zeros(len(x))])
        da = sim.evaluate(x, u, rho).acceleration - a0
        np.testing.assert_allclose(da[inner, 0], 2.0 * nu, rtol=7e-14)
        assert np.abs(da[inner, 1]).max() < 7e-14 * 2.0 * nu
    finally:
        sim.destroy()


def summary(d):
    with open(d / "summary.json") as f:
        return json.load(f)


@pytest.mark.parametrize("layout", ["ghosts", "rows"])
def test_poiseuille_steady_profile_is_nearly_balanced_at_the_walls(layout):
    """The velocity parameters set to the steady parabola F y (d - y)/(2 nu):
    the accelerations vanish inside and stay small at the walls, because
    the body force behind a no-slip wall balances the extended fields (with
    no pressure gradient along the channel: odd along the wall, as the
    extended velocity is).  Measured a/F over the rows from the wall: 0.21, 0.14,
    0.017, 0.001 with ghosts, 0.27, 0.14, 0.017, 0.001 over fixed rows
    (with the body force kept even behind the wall: 0.83 and 0.89 in the
    first row, which drove it 30 % fast)."""
    sim = make_sim("poiseuille", gsph_wall_nodes_layout=layout, gsph_init_solve="0")
    try:
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        d, F, nu = 1e-3, 1e-4, 1e-6           # the case's defaults
        y = x[:, 1]
        v[:, 0] = F / (2.0 * nu) * y * (d - y)
        v[:, 1] = 0.0
        a = sim.evaluate(x, v, rho, 0.0).acceleration
        row = np.round(np.minimum(y, d - y) / sim.case.dx - 0.5).astype(int)
        ratio = [np.abs(a[row == r, 0]).max() / F for r in range(4)]
        assert ratio[0] < 0.35 and ratio[1] < 0.2 and ratio[3] < 0.005, ratio
    finally:
        sim.destroy()


def test_poiseuille_start_up_against_the_series(tmp_path):
    """L2 error of u (over the particles, relative to the steady u_max) at
    t = 0.2 s below 1.1 % at 10 particles across and 0.4 % at 20 (measured
    0.70 % and 0.19 % on 2026-12-24; 1.77 % and 0.52 % with the body force
    behind the walls kept even), converging at order 1.6 or more (measured
    1.86)."""
    errs = []
    for ny in (10, 20):
        d = tmp_path / f"ny{ny}"
        run_gsph("-gsph_case", "poiseuille", "-gsph_poiseuille_ny", ny, "-ts_max_time", "0.2",
                 "-gsph_output_dir", d, *QUIET)
        s = summary(d)
        assert s["n_fixed"] > 0 and s["n_wall"] > 0
        errs.append(s["error"])
        prof = np.loadtxt(d / "profile.csv", delimiter=",", skiprows=1)
        assert prof[-1, 0] == pytest.approx(0.2)
    assert errs[0] < 0.011 and errs[1] < 0.004, errs
    assert errs[1] < 2 ** -1.6 * errs[0]


def test_taylor_green_decay_until_the_lattice_distorts(tmp_path):
    """To t = 0.15 s (30 x 30): the maximum speed within 1 % of
    exp(-8 pi^2 t/Re), the L2 error of v^ below 2 %."""
    run_gsph("-gsph_case", "taylor_green", "-gsph_taylor_green_nx", "30", "-ts_max_time",
             "0.15", "-gsph_taylor_green_output_every", "0.05", "-gsph_output_dir", tmp_path,
             *QUIET)
    s = summary(tmp_path)
    assert s["error"] < 0.01 and s["l2_velocity_error"] < 0.02
    decay = np.loadtxt(tmp_path / "decay.csv", delimiter=",", skiprows=1)
    assert len(decay) == 4
    assert np.all(np.abs(decay[:, 1] / decay[:, 2] - 1) < 0.01)


def test_taylor_green_runs_to_half_a_second(tmp_path):
    """30 x 30 to t = 0.5 s: past t = 0.28 s, where the stagnation-point
    strain stopped the Lagrangian lattice before the particle shift
    (docs/guide.md, stabilisers); the decay within 6.9 % (2.3 % measured
    2026-12-15, L2 error of v^ 1.7 %)."""
    run_gsph("-gsph_case", "taylor_green", "-gsph_taylor_green_nx", "30",
             "-ts_max_time", "0.5", "-gsph_output_dir", tmp_path, *QUIET)
    s = summary(tmp_path)
    assert s["final_time"] == pytest.approx(0.5) and s["shift"] > 0
    assert s["error"] < 0.069 and s["l2_velocity_error"] < 0.05


@pytest.mark.parametrize("layout", ["ghosts", "rows"])
def test_no_slip_tank_starts_in_equilibrium_at_its_side_walls(layout):
    """The tank with no-slip nodes: gravity runs along the side walls and
    is balanced there by the pressure, not by viscosity, so the mirror
    region's body force must stay g (measured 0.012 g in the column along
    a side wall with either layout; reversing the component along the
    wall, right for the Poiseuille channel, gave 0.80 g)."""
    sim = make_sim("hydrostatic", gsph_wall_nodes="noslip", gsph_wall_nodes_layout=layout)
    try:
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        a = sim.evaluate(x, v, rho, 0.0).acceleration
        dx = sim.case.dx
        side = ((x[:, 0] < x[:, 0].min() + 1.5 * dx) | (x[:, 0] > x[:, 0].max() - 1.5 * dx)) \
            & (x[:, 1] < x[:, 1].max() - 2.5 * dx)
        assert np.abs(a[side]).max() < 0.05 * 9.81, np.abs(a[side]).max() / 9.81
    finally:
        sim.destroy()


@pytest.mark.parametrize("nodes", ["freeslip", "none"])
def test_tank_rows_at_the_walls_start_in_equilibrium(nodes):
    """Hydrostatic tank at t = 0 (MLS, cubic kernel, nodal quadrature): with
    boundary nodes and mirror quadrature the rows along the walls are in
    equilibrium, |a| < 0.05 g (docs/guide.md; measured 2026-12-15: 0.016 g),
    below the two rows at the free surface, where the surface sets |a| at
    the walls as inside (measured 0.093 g at the walls, 0.13 g inside); with
    the Lennard-Jones walls alone they are not (measured up to 30 g)."""
    sim = make_sim("hydrostatic", gsph_wall_nodes=nodes, gsph_shape="mls",
                   gsph_kernel="cubic", gsph_mls_cond_max=1e6)
    try:
        x, v, rho = sim.unpack(sim.Y)
        ev = sim.evaluate(np.array(x), np.array(v), np.array(rho))
        a = np.sqrt((ev.acceleration ** 2).sum(1)) / 9.81
        dx = sim.case.dx
        surface = x[:, 1] > x[:, 1].max() - 1.5 * dx
        walls = ((x[:, 1] < x[:, 1].min() + 1.5 * dx) | (x[:, 0] < x[:, 0].min() + 1.5 * dx)
                 | (x[:, 0] > x[:, 0].max() - 1.5 * dx))
        assert (sim.boundary.n > 0) == (nodes != "none")
        assert sim.evaluator.stats.fallback_fraction == 0.0       # linear MLS everywhere
        if nodes == "none":
            assert a[walls & ~surface].max() > 10.0
        else:
            assert a[walls & ~surface].max() < 0.05
            # ghost nodes (the default) stop at the free surface as the fluid
            # does: 0.171 g at the walls' surface row, 0.130 g inside
            # (measured 2026-12-24; the fixed rows, -gsph_wall_nodes_layout
            # rows, reach above the surface and gave no more than inside)
            assert a[walls & surface].max() <= 1.5 * a[surface & ~walls].max()
            assert a[surface & ~walls].max() < 0.4
    finally:
        sim.destroy()
