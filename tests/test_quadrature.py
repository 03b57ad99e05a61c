"""Quadrature variants (method.md section 4, (41)-(54)): the weights add up
to the fluid volume, linear fields integrate exactly, a uniform stress
leaves interior particles in equilibrium, the mass matrix takes any number of
quadrature rows, moving points survive a restart, and the elliptical drop
meets its 1 % check with every stable variant."""
import json

import numpy as np
import pytest

from conftest import DocumentedFailure, make_sim, run_gsph, stopped_as_documented
from gsph import options
from gsph.generated import forces2 as forces
from gsph.cells import dual_cloud, lattice_origin, occupied_cells
from gsph.mass import consistent_mass_csr
from gsph.quadrature_table import quadratures

QUADRATURES = quadratures()
VARIANTS = list(QUADRATURES)
MOVING = {"attached": {"gsph_quadrature_attached_motion": "interpolated"},
          "stress_points": {}, "nodal_stress": {}}


def quadrature_points(sim, x=None, rho=None):
    if x is None:
        x, _, rho = sim.unpack(sim.Y)
    return sim.quadrature.points(sim.view, x, rho, sim.mass,
                                 sim.particle_shape_functions(x, rho))


@pytest.fixture(scope="module", params=VARIANTS)
def drop(request):
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.1,
                   gsph_quadrature=request.param)
    yield sim
    sim.destroy()


@pytest.fixture(scope="module", params=VARIANTS)
def tank(request):
    sim = make_sim("hydrostatic", gsph_hydrostatic_ny=8, gsph_quadrature=request.param)
    yield sim
    sim.destroy()


def test_choices_match_registry():
    assert options.table()["gsph_quadrature"].choices == tuple(QUADRATURES)
    with pytest.raises(ValueError, match="valid choices: nodal, background"):
        from gsph.quadrature_table import make_quadrature
        make_quadrature("gauss")


def test_bad_variant_options_are_named():
    db = __import__("petsc4py").PETSc.Options()
    for name, bad in (("gsph_quadrature_background_order", "4"),
                      ("gsph_quadrature_attached_points", "3"),
                      ("gsph_quadrature_attached_motion", "affine")):
        db.setValue(name, bad)
        try:
            with pytest.raises(options.OptionError, match=f"-{name} '{bad}'.*valid choices"):
                options.get(name)
        finally:
            db.delValue(name)


def test_weights_sum_to_fluid_volume_drop(drop):
    """Every construction is exact on the initial lattice: the fluid region
    is the union of the particles' cells, area n dx^2 = sum V_i."""
    sim = drop
    x, _, rho = sim.unpack(sim.Y)
    q = quadrature_points(sim)
    V = (sim.mass / rho).sum()
    assert abs(q.weights.sum() - V) < 1e-13 * V
    assert np.all(q.weights > 0)
    # uniform initial density: the points carry the total mass exactly
    assert abs((q.weights * q.density).sum() - sim.mass.sum()) < 1e-12 * sim.mass.sum()


def test_linear_field_integrated_exactly_on_rectangle(tank):
    """Sum_k W_k f(x_k) = the integral of a + b x + c y over the rectangle
    of the tank's particles (x0, x1) x (y0, y1) = (lattice extent +- dx/2)."""
    sim = tank
    x, _, rho = sim.unpack(sim.Y)
    dx = sim.case.dx
    (x0, y0), (x1, y1) = x.min(0) - 0.5 * dx, x.max(0) + 0.5 * dx
    area = (x1 - x0) * (y1 - y0)
    q = quadrature_points(sim)
    assert abs(q.weights.sum() - area) < 1e-13 * area
    assert abs(q.weights.sum() - (sim.mass / rho).sum()) < 1e-13 * area
    inside = ((q.position >= np.array([x0, y0]) - 1e-12)
              & (q.position <= np.array([x1, y1]) + 1e-12)).all(1)
    assert inside.all()
    for a, b, c in ((0.3, 1.7, -2.1), (-1.0, 0.0, 5.0)):
        f = a + b * q.position[:, 0] + c * q.position[:, 1]
        exact = area * (a + b * 0.5 * (x0 + x1) + c * 0.5 * (y0 + y1))
        scale = area * (abs(a) + abs(b) * max(abs(x0), abs(x1)) + abs(c) * max(abs(y0), abs(y1)))
        assert abs((q.weights * f).sum() - exact) < 1e-13 * scale
    # the interpolated density (49) of the nonlinear (65) carries the mass
    # to the interpolation error (nodal: exactly)
    M = sim.mass.sum()
    assert abs((q.weights * q.density).sum() - M) < 1e-5 * M


def test_uniform_stress_interior_equilibrium(drop):
    """A uniform pressure (v = 0): f_i = p sum_k grad N_i(x_k) W_k vanishes
    at interior particles of the lattice (symmetric point sets) and sums to
    zero over all particles (sum_i grad N_i = 0)."""
    sim = drop
    x, v, rho = sim.unpack(sim.Y)
    rho = np.full_like(rho, 1.01 * sim.cfg.rho0)
    q = quadrature_points(sim, x, rho)
    f, lumped, pq = forces.galerkin_forces(
        q.shape.indptr, q.shape.indices, q.shape.N, q.shape.dNx, q.shape.dNy,
        q.weights, q.density, np.zeros_like(v), sim.cfg.rho0, sim.cfg.kappa, sim.cfg.gamma,
        0.0, 0.0, 0.0, sim.n_fluid)
    p = sim.cfg.kappa * (1.01 ** sim.cfg.gamma - 1.0)
    # measured over the variants: (49) of a constant to 2.1e-13, the sum
    # 1.1e-16 of the scale (checked at the round-off of the sum), the
    # interior forces 8.4e-16 (nodal) to 1.7e-14 (stress_points) p dx
    np.testing.assert_allclose(pq, p, rtol=6e-13)         # (49) of a constant
    scale = p * q.weights.sum() / sim.cfg.h
    assert np.abs(f.sum(0)).max() < 1e-15 * scale
    interior = np.hypot(*x.T) < 1.0 - 4.0 * sim.cfg.h - 0.5 * sim.case.dx
    assert interior.sum() > 20
    assert np.abs(f[interior]).max() < 5e-14 * p * sim.case.dx
    # boundary particles do feel the pressure (the test can fail)
    assert np.abs(f).max() > 1e-3 * p * sim.case.dx


def test_consistent_mass_with_quadrature_rows(drop):
    """(42)/(45) M = N^T diag(rho W) N with N (quadrature points x nodes):
    the CSR matches the dense product and its row sums are the lumped (56)."""
    sim = drop
    x, v, rho = sim.unpack(sim.Y)
    q = quadrature_points(sim)
    n, nq = sim.n_fluid, len(q.weights)
    N = np.zeros((nq, n))
    for k in range(nq):
        s = slice(q.shape.indptr[k], q.shape.indptr[k + 1])
        N[k, q.shape.indices[s]] = q.shape.N[s]
    ref = N.T @ np.diag(q.density * q.weights) @ N
    mp, mi, mv = consistent_mass_csr(q.shape.indptr, q.shape.indices, q.shape.N,
                                     q.density * q.weights, n)
    M = np.zeros((n, n))
    for i in range(n):
        assert np.all(np.diff(mi[mp[i]:mp[i + 1]]) > 0)
        M[i, mi[mp[i]:mp[i + 1]]] = mv[mp[i]:mp[i + 1]]
    np.testing.assert_allclose(M, ref, atol=1e-14 * np.abs(ref).max())
    _, lumped, _ = forces.galerkin_forces(
        q.shape.indptr, q.shape.indices, q.shape.N, q.shape.dNx, q.shape.dNy,
        q.weights, q.density, np.zeros_like(v), sim.cfg.rho0, 0.0, sim.cfg.gamma,
        0.0, 0.0, 0.0, n)
    np.testing.assert_allclose(ref.sum(1), lumped, rtol=1e-11, atol=1e-15)


def test_dual_cloud_inside_and_exact():
    """The dual cloud of a lattice: points inside the cells' union, weights
    dx^2/4 per adjacent cell; an L-shaped set of cells keeps the sums."""
    dx = 0.2
    cells = np.array([[0, 0], [1, 0], [2, 0], [0, 1], [0, 2]])
    xs, area, corners = dual_cloud(cells, np.zeros(2), dx)
    assert len(corners) == 12 and abs(area.sum() - 5 * dx * dx) < 1e-15
    # each point lies in the union of the cells, off the boundary corners
    lo = cells * dx
    inside = ((xs[:, None, :] >= lo[None] - 1e-15)
              & (xs[:, None, :] <= lo[None] + dx + 1e-15)).all(-1).any(1)
    assert inside.all()
    assert not np.isin(np.round(xs / dx, 12), np.round(corners / dx, 12)).all(1)[area < dx * dx].any()
    # first moment: the midpoint rule of the clipped dual cells
    mom = (area[:, None] * xs).sum(0)
    exact = (dx * dx * (cells + 0.5) * dx).sum(0)
    np.testing.assert_allclose(mom, exact, rtol=1e-14)


def test_lattice_origin_centres_particles():
    dx = 0.07
    x = (np.array([[3, 4], [5, -2], [0, 0]]) + 0.5) * dx + np.array([0.011, -0.023])
    o = lattice_origin(x, dx)
    c = (x - o) / dx
    np.testing.assert_allclose(c - np.floor(c), 0.5, atol=1e-12)
    assert len(occupied_cells(x, o, dx)) == 3


@pytest.mark.parametrize("variant", list(MOVING))
def test_moving_points_state_round_trip(variant):
    """A few steps, then a fresh simulation loaded with state() reproduces
    the points; the points did move with (48)."""
    opts = dict(gsph_elliptical_drop_dx=0.2, gsph_quadrature=variant,
                gsph_monitor_every=-1, gsph_shift=0.0,   # the particles follow the flow,
                gsph_mls_grad_max=1e30, gsph_mls_cond_max=1e6,  # MLS, exact for it
                **MOVING[variant])
    sim = make_sim("elliptical_drop", **opts)
    sim.output_dir = None
    q0 = quadrature_points(sim).position.copy()
    ts = sim.setup_ts()
    ts.setMaxSteps(5)
    sim.run()
    st = sim.quadrature.state()
    x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
    q1 = quadrature_points(sim)
    # displaced like the flow u = -100 x, v = 100 y (not left behind)
    t = sim.ts.getTime()
    moved = q1.position - q0
    expect = t * np.column_stack([-100 * q0[:, 0], 100 * q0[:, 1]])
    assert np.abs(moved - expect).max() < 0.05 * np.abs(expect).max()
    other = make_sim("elliptical_drop", **opts)
    other.Y.getArray()[:] = sim.Y.getArray()
    other.quadrature.load_state({k: np.array(a) for k, a in st.items()})
    q2 = quadrature_points(other, x, rho)
    np.testing.assert_allclose(q2.position, q1.position, atol=1e-14)
    np.testing.assert_allclose(q2.weights, q1.weights, rtol=1e-13)
    summary = sim.quadrature.summary()
    assert summary["quadrature_points"] == len(q1.weights)
    if variant == "attached":
        assert 0.0 < summary["attached_distortion"] < 1.0
    sim.destroy()
    other.destroy()


# the documented stop of unstable variants (reason, window of simulated time
# of the density check): none since the stabilisers (2026-12-15: background
# and nodal_stress stopped the drop at t = 0.0008 s and 0.0069 s before)
DROP_XFAIL: dict = {}


def _drop_case(variant, extra, tol=None):
    return pytest.param(variant, extra, tol, id=variant + "".join(
        f"-{v}" for v in extra.values()), marks=(
        [pytest.mark.xfail(strict=True, raises=DocumentedFailure,
                           reason=DROP_XFAIL[variant][0])]
        if variant in DROP_XFAIL else []))


@pytest.mark.parametrize("variant,extra,tol", [
    _drop_case("background", {}, 0.0101),   # the 1 % target; measured +0.82 %
    # tolerances: 3x the measured error of the semi-major axis (2026-12-15)
    _drop_case("attached", {}, 0.001),                 # measured -0.032 %
    _drop_case("attached", {"gsph_quadrature_attached_motion": "interpolated"},
               0.009),                                 # measured +0.30 %
    _drop_case("stress_points", {}, 0.0035),           # measured -0.11 %
    _drop_case("nodal_stress", {}, 0.007),             # measured -0.23 %
])
def test_elliptical_drop(variant, extra, tol, tmp_path):
    """Monaghan's drop (316 particles) to t = 0.0076 s: the semi-major axis
    within ``tol`` of the exact one (the target: 1 %).  Run by the driver (a
    failed run ends its own process)."""
    args = ["-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
            "-gsph_scheme", "pc",      # the scheme the tolerances were measured on
            "-gsph_quadrature", variant, "-gsph_output_dir", tmp_path,
            "-gsph_png", "0", "-gsph_monitor_every", "-1"]
    for k, v in extra.items():
        args += [f"-{k}", v]
    proc = run_gsph(*args, check=False)
    if variant in DROP_XFAIL:
        stopped_as_documented(proc, "density outside [0.5, 2] rho0", DROP_XFAIL[variant][1])
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["quadrature"] == variant
    assert abs(s["semi_major_axis"] - s["semi_major_axis_exact"]) < tol * s["semi_major_axis_exact"]
    assert s["semi_major_axis"] > 1.9
