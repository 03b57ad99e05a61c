"""The options that no other test sets, each shown to change what its help
says: the fluid's gamma, c0 and background pressure in the stress, XSPH's
epsilon, the wall spacing, the wall force's reach and switch, the viscous
and force time-step limits, the attached points per particle and the
background cells' Gauss order, and every case parameter in its set-up.
(-gsph_mpi_imbalance: tests/test_mpi.py.)  In-process and fast."""
import numpy as np
import pytest

import cases
from conftest import case_options, make_sim

METHOD = {"gsph_shape": "shepard", "gsph_kernel": "cubic", "gsph_scheme": "pc"}


def drop(**opts):
    return make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.2, **METHOD, **opts)


def evaluate_at(sim, v=None, rho=None):
    x, v0, rho0 = (np.array(a) for a in sim.unpack(sim.Y))
    return sim.evaluate(x, v0 if v is None else v, rho0 if rho is None else rho, 0.0)


# ----------------------------------------------------------------- fluid
def test_gamma_sets_the_tait_exponent():
    """(64): p = kappa ((rho/rho0)^gamma - 1), kappa = rho0 c0^2/gamma."""
    for gamma in (3.0, 7.0):
        sim = drop(gsph_gamma=gamma, gsph_c0=20.0)
        try:
            c = sim.cfg
            assert c.gamma == gamma and c.kappa == pytest.approx(c.rho0 * 400.0 / gamma,
                                                                 rel=1e-15)
            ev = evaluate_at(sim, rho=np.full(sim.n_fluid, 1.01 * c.rho0))
            np.testing.assert_allclose(ev.pressure_q, c.kappa * (1.01 ** gamma - 1.0),
                                       rtol=1e-12)
        finally:
            sim.destroy()


def test_c0_is_the_sound_speed():
    """dp/drho at rho0 is c0^2 (the case's own c0 unless given); the
    acoustic time-step limit C h/(c0 + max|v|) follows it."""
    dts = {}
    for c0 in (50.0, 100.0):
        sim = drop(gsph_c0=c0, gsph_gamma=7.0, gsph_cfl=0.125)
        try:
            assert sim.cfg.c0 == c0
            eps = 1e-7
            ev = evaluate_at(sim, rho=np.full(sim.n_fluid, (1.0 + eps) * sim.cfg.rho0))
            np.testing.assert_allclose(ev.pressure_q / (eps * sim.cfg.rho0), c0 ** 2,
                                       rtol=1e-6)
            vmax = float(np.sqrt((ev.move_velocity ** 2).sum(1)).max())
            dts[c0] = (sim.stepper.stable_dt(), vmax, sim.cfg.h)
        finally:
            sim.destroy()
    for c0, (dt, vmax, h) in dts.items():
        assert dt == pytest.approx(0.125 * h / (c0 + vmax), rel=1e-14)
    assert dts[50.0][0] > dts[100.0][0]


def test_background_pressure_shifts_the_stress_pressure():
    """p_b is added to the Tait pressure of every quadrature point."""
    p = {}
    for pb in (0.0, 7.0):
        sim = drop(gsph_background_pressure=pb, gsph_c0=20.0, gsph_gamma=7.0)
        try:
            assert sim.cfg.p_back == pb
            p[pb] = evaluate_at(sim, rho=np.full(sim.n_fluid, 1.01)).pressure_q
        finally:
            sim.destroy()
    np.testing.assert_allclose(p[7.0] - p[0.0], 7.0, rtol=1e-12)


def test_xsph_epsilon_scales_the_correction():
    """(84): v_i + eps sum_j ...: eps = 0 moves with the nodal parameters,
    the correction is linear in eps."""
    v, move = None, {}
    for eps in (0.0, 0.5, 1.0):
        sim = drop(gsph_move="xsph", gsph_xsph_eps=eps, gsph_shift=0.0)
        try:
            if v is None:
                v = np.random.default_rng(2).standard_normal((sim.n_fluid, 2))
            move[eps] = np.array(evaluate_at(sim, v=v).move_velocity)
        finally:
            sim.destroy()
    np.testing.assert_array_equal(move[0.0], v)
    d1, d2 = move[0.5] - v, move[1.0] - v
    assert np.abs(d1).max() > 0.1
    np.testing.assert_allclose(d2, 2.0 * d1, rtol=0, atol=1e-13 * np.abs(d2).max())


# ------------------------------------------------------------------ walls
def dam(**opts):
    return make_sim("dam_break", gsph_dam_break_nx=6, **METHOD, **opts)


def test_wall_spacing_ratio_sets_the_wall_particle_spacing():
    for ratio in (1.0 / 3.0, 0.5):
        sim = dam(gsph_wall_spacing_ratio=ratio)
        try:
            w = np.array(sim.case.wall_position)
            bottom = np.sort(w[np.abs(w[:, 1]) < 1e-12, 0])
            np.testing.assert_allclose(np.diff(bottom), ratio * sim.case.dx, rtol=1e-6)
        finally:
            sim.destroy()


def test_wall_r0_sets_the_reach_and_the_first_particles_gap():
    """r0 = wall_r0 h (113); the first fluid particles sit at r0 from the
    walls, where the wall force vanishes (0.5 h here, the paper's 0.7 h)."""
    for r0 in (0.5, 0.7):
        sim = dam(gsph_wall_r0=r0)
        try:
            assert sim.cfg.r0 == pytest.approx(r0 * sim.cfg.h, rel=1e-15)
            x = np.array(sim.unpack(sim.Y)[0])
            np.testing.assert_allclose(x.min(0), sim.cfg.r0, rtol=1e-12)
            assert evaluate_at(sim).n_wall_contacts == 0
        finally:
            sim.destroy()


@pytest.mark.parametrize("switch", [True, False])
def test_wall_switch_applies_the_force_only_on_approach(switch):
    """f1 of (112): with the switch, particles within r0 of the left wall
    that move away from it feel no wall force; without it they do; moving
    towards the wall they do either way."""
    sim = dam(gsph_wall_switch=int(switch))
    try:
        x, _, rho = (np.array(a) for a in sim.unpack(sim.Y))
        x[:, 0] -= 0.3 * sim.cfg.r0                  # the first column within r0
        n = {}
        for sign in (1.0, -1.0):
            v = np.tile([sign, 0.0], (len(x), 1))
            n[sign] = sim.evaluate(x, v, rho, 0.0).n_wall_contacts
        assert n[-1.0] > 0
        assert n[1.0] == (0 if switch else n[-1.0])
    finally:
        sim.destroy()


# ------------------------------------------------------------------- time
@pytest.mark.parametrize("name", ["gsph_cfl_viscous", "gsph_cfl_force"])
def test_cfl_viscous_and_force_set_their_limits(name):
    """dt = C_v rho_min h^2/mu and dt = C_f sqrt(h/max|a|) when their
    constants make them the smallest of the three limits."""
    sim = dam(**{name: 1e-8})
    try:
        ev = evaluate_at(sim)
        rho = np.array(sim.unpack(sim.Y)[2])
        c = sim.cfg
        if name == "gsph_cfl_viscous":
            want = 1e-8 * rho.min() * c.h ** 2 / c.mu
        else:
            want = 1e-8 * np.sqrt(c.h / np.sqrt((ev.acceleration ** 2).sum(1)).max())
        assert sim.stepper.stable_dt() == pytest.approx(want, rel=1e-14)
    finally:
        sim.destroy()


# ------------------------------------------------------------- quadrature
def points(sim):
    x, _, rho = sim.unpack(sim.Y)
    return sim.quadrature.points(sim.view, x, rho, sim.mass,
                                 sim.particle_shape_functions(x, rho))


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_attached_points_per_particle(m):
    """m x m points in each particle's cell (1: the particle itself), their
    weights the cell's area: they add up to the fluid volume."""
    sim = drop(gsph_quadrature="attached", gsph_quadrature_attached_points=m * m)
    try:
        q = points(sim)
        x, _, rho = sim.unpack(sim.Y)
        V = sim.mass / rho
        assert len(q.weights) == m * m * sim.n_fluid
        assert abs(q.weights.sum() - V.sum()) < 1e-13 * V.sum()
        if m == 1:
            np.testing.assert_array_equal(q.position, x)
        # the points of each particle stay in its cell, centred on it
        d = np.abs(q.position - np.repeat(np.array(x), m * m, axis=0))
        dx = sim.case.dx
        assert d.max() == pytest.approx(0.5 * dx * (1.0 - 1.0 / m), abs=1e-12)
    finally:
        sim.destroy()


@pytest.mark.parametrize("order", [1, 2, 3])
def test_background_gauss_order(order):
    """order^2 Gauss points in each occupied cell (one per particle on the
    initial lattice), weights adding up to the cell's area; a quadratic
    field is integrated exactly from order 2 on (one point per cell misses
    dx^4/12 of x^2 in each cell)."""
    sim = drop(gsph_quadrature="background", gsph_quadrature_background_order=order)
    try:
        q = points(sim)
        dx = sim.case.dx
        cells = len(q.weights) // order ** 2
        assert len(q.weights) == cells * order ** 2 and cells == sim.n_fluid
        np.testing.assert_allclose(q.weights.reshape(cells, -1).sum(1), dx * dx, rtol=1e-13)
        # the integral of x^2 over the cells: sum over cells of dx^2 (xc^2 + dx^2/12)
        centres = q.position.reshape(cells, order ** 2, 2).mean(1)
        exact = dx * dx * (centres[:, 0] ** 2 + dx * dx / 12.0).sum()
        got = (q.weights * q.position[:, 0] ** 2).sum()
        if order == 1:
            assert abs(got - exact) == pytest.approx(dx ** 4 / 12.0 * cells, rel=1e-9)
        else:
            assert abs(got - exact) < 1e-13 * exact
    finally:
        sim.destroy()


# ------------------------------------------------------- case parameters
def case_setup(case, **opts):
    """The case's set-up (no simulation) with the given -gsph_* options."""
    with case_options(case, **opts) as (setup, _):
        return setup


def fluid_extent(s, d):
    """The fluid's extent along d over the particles' cells."""
    x = np.asarray(s.fluid_position)[:, d]
    return x.max() - x.min() + s.dx


def wall_max(s, d):
    """The walls' largest coordinate d: of the wall particles, else of the
    wall planes (the points and the ranges of their rectangles)."""
    if len(s.wall_position):
        return np.asarray(s.wall_position)[:, d].max()
    from gsph.wall_planes import corners
    return max(corners(p)[:, d].max() for p in s.wall_planes)


def in_drop(s):
    return np.asarray(s.fluid_velocity)[:, 1] != 0.0


def walls_where(s, cond):
    w = np.asarray(s.wall_position)
    return w[cond(w)]


def field_is(attr):
    """The set-up's ``attr`` is the value given (and not the default)."""
    return lambda d, s, v: getattr(s, attr) == v != getattr(d, attr)


def scaled(d, s, factor, mask=slice(None)):
    return np.allclose(np.asarray(s.fluid_mass)[mask],
                       factor * np.asarray(d.fluid_mass)[mask], rtol=1e-14)


# (option, value, check(default set-up, set-up, value)); the case is the
# option's prefix
CASE_OPTIONS = [
    ("gsph_hydrostatic_rho0", 1200.0, lambda d, s, v: s.rho0 == v and scaled(d, s, 1.2)),
    ("gsph_standing_wave_rho0", 1200.0, lambda d, s, v: s.rho0 == v and scaled(d, s, 1.2)),
    ("gsph_standing_wave_mu", 0.01, field_is("mu")),
    ("gsph_standing_wave_output_every", 0.05, field_is("output_every")),
    ("gsph_lobovsky_a", 0.5, lambda d, s, v: fluid_extent(s, 0) == pytest.approx(v)),
    ("gsph_lobovsky_height", 0.2,
     lambda d, s, v: abs(fluid_extent(s, 1) - v) < s.dx and s.height_scale == v
     and s.end_time == pytest.approx(6.0 * np.sqrt(v / 9.81))),
    ("gsph_lobovsky_tank_length", 1.5, lambda d, s, v: wall_max(s, 0) == pytest.approx(v)),
    ("gsph_lobovsky_tank_height", 0.5, lambda d, s, v: wall_max(s, 1) == pytest.approx(v)),
    ("gsph_lobovsky_end_time", 0.5,
     lambda d, s, v: s.end_time == v and d.end_time == pytest.approx(6.0 * np.sqrt(0.3 / 9.81))),
    ("gsph_lobovsky_output_every", 0.05, field_is("output_every")),
    ("gsph_jet_impact_width", 0.025, lambda d, s, v: fluid_extent(s, 0) == pytest.approx(v)),
    ("gsph_jet_impact_speed", 2.0,
     lambda d, s, v: set(map(tuple, np.asarray(s.fluid_velocity))) == {(0.0, v)}
     and tuple(s.inlets[0].velocity) == (0.0, v)),
    ("gsph_jet_impact_gap", 0.08,
     lambda d, s, v: np.asarray(s.fluid_position)[:, 1].min() == pytest.approx(-v)),
    ("gsph_jet_impact_wall_half_length", 0.1,
     lambda d, s, v: wall_max(s, 0) == pytest.approx(v) and s.outlets[0].point[0] == v),
    ("gsph_jet_impact_end_time", 0.2, field_is("end_time")),
    ("gsph_jet_impact_output_every", 0.02, field_is("output_every")),
    ("gsph_dam_break_3d_a", 0.1, lambda d, s, v: fluid_extent(s, 0) == pytest.approx(v)),
    ("gsph_dam_break_3d_height", 0.2, lambda d, s, v: abs(fluid_extent(s, 2) - v) < s.dx),
    ("gsph_dam_break_3d_tank_length", 0.6, lambda d, s, v: wall_max(s, 0) == pytest.approx(v)),
    ("gsph_dam_break_3d_tank_height", 0.3, lambda d, s, v: wall_max(s, 2) == pytest.approx(v)),
    ("gsph_dam_break_3d_column_width", 0.03,
     lambda d, s, v: abs(fluid_extent(s, 1) - v) < s.dx < abs(fluid_extent(d, 1) - v)),
    ("gsph_dam_break_3d_end_time", 0.1, field_is("end_time")),
    ("gsph_dam_break_3d_output_every", 0.05, field_is("output_every")),
    ("gsph_dam_break_3d_rho0", 1200.0, lambda d, s, v: s.rho0 == v and scaled(d, s, 1.2)),
    ("gsph_dam_break_3d_mu", 0.01, field_is("mu")),
    ("gsph_drop_3d_dx", 0.1, field_is("dx")),
    ("gsph_drop_3d_omega", 50.0,
     lambda d, s, v: np.allclose(s.fluid_velocity, 0.5 * np.asarray(d.fluid_velocity))),
    ("gsph_drop_3d_c0", 900.0, field_is("c0")),
    ("gsph_drop_3d_end_time", 0.005, field_is("end_time")),
    ("gsph_drop_3d_output_every", 0.001, field_is("output_every")),
    ("gsph_hydrostatic_3d_length", 0.3, lambda d, s, v: abs(wall_max(s, 0) - v) < s.dx),
    ("gsph_hydrostatic_3d_width", 0.3, lambda d, s, v: abs(wall_max(s, 1) - v) < s.dx),
    ("gsph_hydrostatic_3d_depth", 0.1, lambda d, s, v: abs(fluid_extent(s, 2) - v) < s.dx),
    ("gsph_hydrostatic_3d_end_time", 0.5, field_is("end_time")),
    ("gsph_hydrostatic_3d_output_every", 0.05, field_is("output_every")),
    ("gsph_hydrostatic_3d_rho0", 1200.0, lambda d, s, v: s.rho0 == v and scaled(d, s, 1.2)),
    ("gsph_hydrostatic_3d_mu", 0.01, field_is("mu")),
    ("gsph_dam_break_tank_height", 0.5, lambda d, s, v: wall_max(s, 1) == pytest.approx(v)),
    ("gsph_dam_break_end_time", 0.1, field_is("end_time")),
    ("gsph_dam_break_rho0", 1200.0, lambda d, s, v: s.rho0 == v and scaled(d, s, 1.2)),
    ("gsph_dam_break_mu", 0.01, field_is("mu")),
    ("gsph_hydrostatic_width", 2.0,
     lambda d, s, v: abs(wall_max(s, 0) - v) < s.dx
     and abs(fluid_extent(s, 0) - 2 * fluid_extent(d, 0)) < 2 * s.dx),
    ("gsph_hydrostatic_depth", 0.25,
     lambda d, s, v: s.dx == pytest.approx(0.5 * d.dx) and fluid_extent(s, 1) == pytest.approx(v)),
    ("gsph_hydrostatic_end_time", 0.2, field_is("end_time")),
    ("gsph_hydrostatic_output_every", 0.05, field_is("output_every")),
    ("gsph_hydrostatic_mu", 0.01, field_is("mu")),
    ("gsph_elliptical_drop_end_time", 0.001, field_is("end_time")),
    ("gsph_elliptical_drop_c0", 700.0, field_is("c0")),
    ("gsph_taylor_green_L", 2.0,
     lambda d, s, v: s.periodic == ((0.0, v), (0.0, v)) and s.dx == 2.0 * d.dx),
    ("gsph_taylor_green_U", 2.0, lambda d, s, v: np.allclose(
        s.fluid_velocity, 2.0 * np.asarray(d.fluid_velocity), rtol=1e-14)),
    ("gsph_taylor_green_Re", 50.0, lambda d, s, v: s.mu == pytest.approx(2.0 * d.mu)),
    ("gsph_taylor_green_end_time", 0.5, field_is("end_time")),
    ("gsph_poiseuille_width", 2e-3, lambda d, s, v: fluid_extent(s, 1) == pytest.approx(v)),
    ("gsph_poiseuille_length", 1e-3,
     lambda d, s, v: s.periodic[0] == pytest.approx((0.0, v))
     and d.periodic[0] == pytest.approx((0.0, 0.5e-3))),
    ("gsph_poiseuille_force", 2e-4, lambda d, s, v: s.gravity == (v, 0.0) != d.gravity),
    ("gsph_poiseuille_nu", 2e-6, lambda d, s, v: s.mu == pytest.approx(s.rho0 * v)),
    ("gsph_poiseuille_rho0", 500.0, lambda d, s, v: s.rho0 == v and scaled(d, s, 0.5)),
    ("gsph_poiseuille_end_time", 0.5, field_is("end_time")),
    ("gsph_poiseuille_3d_width", 2e-3, lambda d, s, v: fluid_extent(s, 1) == pytest.approx(v)),
    ("gsph_poiseuille_3d_length", 1e-3,
     lambda d, s, v: s.periodic[0] == s.periodic[2] == pytest.approx((0.0, v))
     and d.periodic[2] == pytest.approx((0.0, 0.5e-3))),
    ("gsph_poiseuille_3d_force", 2e-4,
     lambda d, s, v: s.gravity == (v, 0.0, 0.0) != d.gravity),
    ("gsph_poiseuille_3d_nu", 2e-6, lambda d, s, v: s.mu == pytest.approx(s.rho0 * v)),
    ("gsph_poiseuille_3d_rho0", 500.0, lambda d, s, v: s.rho0 == v and scaled(d, s, 0.5)),
    ("gsph_poiseuille_3d_end_time", 0.5, field_is("end_time")),
    ("gsph_poiseuille_3d_output_every", 0.1, field_is("output_every")),
    ("gsph_two_fluid_dam_break_width", 0.25,
     lambda d, s, v: fluid_extent(s, 0) == pytest.approx(2 * v)),
    ("gsph_two_fluid_dam_break_height", 0.25,
     lambda d, s, v: fluid_extent(s, 1) == pytest.approx(v)),
    ("gsph_two_fluid_dam_break_tank_length", 1.5,
     lambda d, s, v: wall_max(s, 0) == pytest.approx(v)),
    ("gsph_two_fluid_dam_break_tank_height", 1.0,
     lambda d, s, v: wall_max(s, 1) == pytest.approx(v)),
    ("gsph_two_fluid_dam_break_dx", 0.025, field_is("dx")),
    ("gsph_two_fluid_dam_break_rho_light", 800.0,
     lambda d, s, v: s.materials[0]["rho0"] == v and s.materials[1] == d.materials[1]),
    ("gsph_two_fluid_dam_break_rho_heavy", 3000.0,
     lambda d, s, v: s.materials[1]["rho0"] == v and scaled(d, s, 1.5, d.fluid_id == 1)),
    ("gsph_two_fluid_dam_break_mu", 0.1,
     lambda d, s, v: [m["mu"] for m in s.materials] == [v, v]),
    ("gsph_two_fluid_dam_break_end_time", 0.5, field_is("end_time")),
    ("gsph_gate_width", 0.03, lambda d, s, v: fluid_extent(s, 0) == pytest.approx(v)),
    ("gsph_gate_height", 0.04, lambda d, s, v: fluid_extent(s, 1) == pytest.approx(v)),
    ("gsph_gate_tank_length", 0.5, lambda d, s, v: wall_max(s, 0) == pytest.approx(v)),
    ("gsph_gate_speed", 1.4,
     lambda d, s, v: set(np.asarray(s.wall_velocity)[:, 1]) == {0.0, v}),
    ("gsph_gate_nx", 15, lambda d, s, v: s.dx == pytest.approx(2.0 * d.dx)
     and 4 * len(s.fluid_position) == len(d.fluid_position)),
    ("gsph_gate_end_time", 0.1, field_is("end_time")),
    ("gsph_drop_impact_width", 0.2, lambda d, s, v: abs(wall_max(s, 0) - v) < s.dx),
    ("gsph_drop_impact_depth", 0.03,
     lambda d, s, v: wall_max(s, 1) == pytest.approx(2 * v)
     and np.ptp(np.asarray(s.fluid_position)[~in_drop(s), 1]) + s.dx == pytest.approx(v)),
    ("gsph_drop_impact_radius", 0.005,
     lambda d, s, v: abs(np.ptp(np.asarray(s.fluid_position)[in_drop(s), 0]) + s.dx
                         - 2 * v) <= s.dx),
    ("gsph_drop_impact_speed", 3.0,
     lambda d, s, v: set(np.asarray(s.fluid_velocity)[:, 1]) == {0.0, -v}),
    ("gsph_drop_impact_dx", 0.002, field_is("dx")),
    ("gsph_drop_impact_mu", 0.1, field_is("mu")),
    ("gsph_drop_impact_end_time", 0.02, field_is("end_time")),
    ("gsph_mould_filling_radius", 0.06,
     lambda d, s, v: s.domain[1] == pytest.approx(1.25 * v)),
    ("gsph_mould_filling_core_radius", 0.02,
     lambda d, s, v: np.hypot(*np.asarray(s.wall_position).T).min() == pytest.approx(v)),
    ("gsph_mould_filling_inlet_width", 0.008,
     lambda d, s, v: np.abs(walls_where(s, lambda w: w[:, 1] < -0.075)[:, 0]).max()
     == pytest.approx(0.5 * v)),
    ("gsph_mould_filling_inlet_y", -0.09,
     lambda d, s, v: np.asarray(s.fluid_position)[:, 1].min() == pytest.approx(v + 0.5 * s.dx)),
    ("gsph_mould_filling_vent_width", 0.004,
     lambda d, s, v: np.abs(walls_where(s, lambda w: w[:, 1] > 0.075)[:, 0]).max()
     == pytest.approx(0.5 * v)),
    ("gsph_mould_filling_outlet_y", 0.09,
     lambda d, s, v: tuple(s.outlets[0].point) == (0.0, v)
     and walls_where(s, lambda w: w[:, 1] > 0)[:, 1].max() == pytest.approx(v)),
    ("gsph_mould_filling_speed", 20.0,
     lambda d, s, v: set(map(tuple, np.asarray(s.fluid_velocity))) == {(0.0, v)}
     and tuple(s.inlets[0].velocity) == (0.0, v)),
    ("gsph_mould_filling_dx", 0.0006, field_is("dx")),
    ("gsph_mould_filling_mu", 0.02, field_is("mu")),
    ("gsph_mould_filling_c0", 900.0, field_is("c0")),
    ("gsph_mould_filling_end_time", 0.01, field_is("end_time")),
]


def case_of(name):
    return max((c for c in cases.CASES if name.startswith(f"gsph_{c}_")), key=len)


@pytest.mark.parametrize("name, value, check", CASE_OPTIONS,
                         ids=[n[5:] for n, _, _ in CASE_OPTIONS])
def test_case_parameter_changes_its_set_up(name, value, check):
    case = case_of(name)
    default = case_setup(case)
    changed = case_setup(case, **{name: value})
    assert check(default, changed, value)
