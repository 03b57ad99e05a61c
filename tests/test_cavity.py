"""The lid-driven cavity (cases/cavity.py) at reduced size: its set-up (the
lid's boundary nodes carry U, no gravity, closed no-slip sides), the
centre-line measure against a field it must return exactly, the shift's
free-surface test along the walls, and short runs through the driver: the
summary's figures and files, and the steady-state stop ending the run as
its end time does.  The default run to its steady state is in the long
lane (test_long.py)."""
import json

import h5py
import numpy as np
import pytest

from conftest import case_options, make_sim, run_driver_in_process
from cases import cavity
from gsph import shifting

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")


def test_centerline_is_exact_for_a_linear_field():
    """A least-squares plane through a linear field returns the field: on a
    jittered cloud reaching past the walls (as the boundary nodes do), at
    every one of Ghia's points of both lines, the walls included; a
    window with too few points gives nan, not a number."""
    rng = np.random.default_rng(7)
    dx = 0.02
    g = np.arange(-3.5, 53.5) * dx
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x += rng.uniform(-0.3, 0.3, x.shape) * dx
    u = 0.3 - 1.7 * x[:, 0] + 2.9 * x[:, 1]
    u_ref, v_ref = cavity.ghia()
    half = cavity.WINDOW * dx
    ys, xs = u_ref[:, 0], v_ref[:, 0]
    got = cavity.centerline(x, u, 0, 0.5, ys, half)
    assert np.abs(got - (0.3 - 1.7 * 0.5 + 2.9 * ys)).max() < 1e-12
    got = cavity.centerline(x, u, 1, 0.5, xs, half)
    assert np.abs(got - (0.3 - 1.7 * xs + 2.9 * 0.5)).max() < 1e-12
    # the sums over two halves of the cloud (two ranks) give the same plane
    a, b = x[: len(x) // 2], x[len(x) // 2:]
    S = (cavity.centerline_sums(a, u[: len(x) // 2], 0, 0.5, ys, half)
         + cavity.centerline_sums(b, u[len(x) // 2:], 0, 0.5, ys, half))
    assert np.abs(cavity.centerline_solve(S) - (0.3 - 0.85 + 2.9 * ys)).max() < 1e-12
    assert np.isnan(cavity.centerline(x[:2], u[:2], 0, 0.5, [0.5], half)).all()


def test_ghia_table_is_the_papers():
    """17 points on each line, the walls' values the boundary conditions."""
    u_ref, v_ref = cavity.ghia()
    assert u_ref.shape == (17, 2) and v_ref.shape == (17, 2)
    assert tuple(u_ref[0]) == (1.0, 1.0) and tuple(u_ref[-1]) == (0.0, 0.0)
    assert tuple(v_ref[0]) == (1.0, 0.0) and tuple(v_ref[-1]) == (0.0, 0.0)
    assert u_ref[:, 1].min() == -0.21090 and v_ref[:, 1].max() == 0.17527


def test_setup_lid_nodes_carry_the_lid_speed():
    """No gravity, nu = U L / Re, a lattice filling the square, and boundary
    nodes behind all four sides and corners: those behind the lid (and
    only those) have v_w = (U, 0), those behind its corners (-U, 0), the
    others 0; each mirror point is the node's reflection across its side
    (through the corner at a corner)."""
    with case_options("cavity", gsph_cavity_nx=20, gsph_cavity_U=2.0,
                      gsph_cavity_Re=50.0) as (s, o):
        assert s.gravity == (0.0, 0.0) and s.wall_nodes == "noslip"
        assert s.mu == pytest.approx(2.0 * 1.0 / 50.0)
        assert s.c0 == pytest.approx(10 * 2.0)
        x, xd, xm, vw = (s.fluid_position, s.fixed_position, s.fixed_mirror,
                         s.fixed_velocity)
        assert len(x) == 400 and x.min() == pytest.approx(0.025) and x.max() == \
            pytest.approx(0.975)
        assert not len(s.wall_position)
        inside = (xd > 0) & (xd < 1)
        assert not inside.all(axis=1).any()              # every node is outside
        lid = (xd[:, 1] > 1) & inside[:, 0]
        corner = (xd[:, 1] > 1) & ~inside[:, 0]
        assert np.all(vw[lid] == (2.0, 0.0)) and np.all(vw[corner] == (-2.0, 0.0))
        assert not np.any(vw[~lid & ~corner])
        assert lid.sum() == 20 * 4 and corner.sum() == 2 * 4 * 4
        assert ((xm > 0) & (xm < 1)).all()                # mirrors inside
        mid = 0.5 * (xd + xm)                             # on a side or a corner
        on = np.isclose(mid, 0.0) | np.isclose(mid, 1.0)
        assert on.any(axis=1).all()
        assert cavity.particle_count(o) == len(x) + len(xd)


def test_lid_nodes_hold_the_no_slip_extension():
    """The fixed rows (-gsph_wall_nodes_layout rows; the ghosts' rules are
    tested in tests/test_ghost_nodes.py): at rest the lid's nodes hold the
    extension 2 U - v^(x_m) = 2 U and those behind its corners 2 (-U) +
    v^(x_m) = -2 U, the other nodes 0; the output's fluid velocities feel
    the lid alone; a stirred state's nodes hold the extension of the
    fluid's v^ at their mirror points."""
    sim = make_sim("cavity", gsph_cavity_nx=20, gsph_cavity_U=1.5,
                   gsph_wall_nodes_layout="rows")
    try:
        b = sim.boundary
        top = b.x[:, 1] > 1.0
        lid = top & (b.x[:, 0] > 0) & (b.x[:, 0] < 1)
        f = sim.frames.sync_swarm()
        assert np.abs(b.v[lid] - (3.0, 0.0)).max() < 1e-12
        assert np.abs(b.v[top & ~lid] - (-3.0, 0.0)).max() < 1e-12
        assert np.abs(b.v[~top]).max() < 1e-12
        fl = f["kind"].ravel() == 0
        x, v = f["position"][fl], f["velocity"][fl]
        top = x[:, 1] > 1.0 + 0.5 * sim.case.dx - sim.cfg.cutoff    # the lid nodes reach
        assert np.all(v[top, 0] > 0.0) and np.abs(v[~top]).max() < 1e-12
        assert np.abs(v[:, 1]).max() < 1e-12
        # a linear field u = a + c y, v = b x: its fluid-only interpolant is
        # exact at the mirror points (linear MLS), so the nodes hold exactly
        # 2 v_w -+ (a + c y_m, b x_m)
        x, _, rho = (np.array(a) for a in sim.unpack(sim.Y))
        vlin = np.column_stack([0.2 + 0.7 * x[:, 1], -0.4 * x[:, 0]])
        nodes = sim.layout.extend(x, vlin, rho, sim.table, sim.n_fluid_global)
        b.update_mirror(sim.evaluator.approx, x, nodes.mass / rho, rho, nodes.rho0,
                        nodes.kappa)
        b.nodal_velocity(vlin)
        xm = b.mirror
        at = np.column_stack([0.2 + 0.7 * xm[:, 1], -0.4 * xm[:, 0]])
        sign = np.where(b.corner, 1.0, -1.0)[:, None]
        assert np.abs(b.v - (2.0 * b.v_wall + sign * at)).max() < 1e-10
        assert b.corner.sum() == 4 * 4 * 4
    finally:
        sim.destroy()


def test_shift_sees_no_free_surface_along_the_walls():
    """With the boundary nodes in its sums the particle shift's surface
    test (div r / 2 < -gsph_shift_surface) flags no particle of the closed
    cavity, at the start and after the lid has stirred the particles."""
    sim = make_sim("cavity", gsph_cavity_nx=20, gsph_cavity_end_time=0.3,
                   gsph_cavity_output_every=0.3)
    try:
        def flagged():
            x, _, rho = (np.array(a) for a in sim.unpack(sim.Y))
            vol = sim.mass / rho
            sf = sim.particle_shape_functions(x, rho, gradients=False)
            xs, vs = sim.evaluator.approx.with_boundary_nodes(x, vol, sim.boundary)
            _, _, lam = shifting.concentration_gradient(
                sf, xs, vs, len(x), sim.cfg.h, sim.cfg.kernel_id, (0.0, 0.0),
                sim.case.dx)
            near = shifting.near_surface(sf, lam, len(x), sim.opts["shift_surface"])
            return int(near.sum()), float(lam.min())
        assert flagged() == (0, pytest.approx(1.0, abs=0.02))
        sim.run()
        n, lam_min = flagged()
        assert n == 0 and lam_min > 0.8, lam_min         # 0.89 measured
    finally:
        sim.destroy()


def test_short_run_reports_the_centre_lines(tmp_path, capfd):
    """A short run to its end time: not steady, no particle outside the
    square, the centre-line files with gsph's values beside Ghia's, and
    the kinetic energy at every output."""
    code, err = run_driver_in_process(
        ["-gsph_case", "cavity", "-gsph_cavity_nx", "16", "-gsph_cavity_end_time", "0.2",
         "-gsph_cavity_output_every", "0.1", "-gsph_output_dir", str(tmp_path), *QUIET],
        capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["final_time"] == pytest.approx(0.2) and s["steady"] is False
    assert s["steady_time"] is None and s["wall_crossings"] == 0
    # ghost nodes: the 5 rows within twice the support (5.2 dx) of each side
    # reflected, and the 5 x 5 of each corner, 420 on the initial lattice;
    # the lid's flow carries a few particles across that line (422 at 0.2 s)
    assert s["n_wall"] == 0 and s["wall_nodes_layout"] == "ghosts"
    assert abs(s["n_fixed"] - (4 * 5 * 16 + 4 * 5 * 5)) <= 8, s["n_fixed"]
    for key in ("u_max_deviation", "v_max_deviation", "error", "centerline_method",
                "steady_rate", "steady_tol", "kinetic_energy", "Re"):
        assert key in s, key
    assert s["error"] == max(s["u_max_deviation"], s["v_max_deviation"])
    u = np.genfromtxt(tmp_path / "centerline_u.csv", delimiter=",", names=True)
    v = np.genfromtxt(tmp_path / "centerline_v.csv", delimiter=",", names=True)
    u_ref, v_ref = cavity.ghia()
    assert np.array_equal(u["y"], u_ref[:, 0]) and np.array_equal(u["u_ghia"], u_ref[:, 1])
    assert np.array_equal(v["x"], v_ref[:, 0]) and np.array_equal(v["v_ghia"], v_ref[:, 1])
    assert np.max(np.abs(u["u_gsph"] - u["u_ghia"])) == pytest.approx(s["u_max_deviation"])
    assert np.max(np.abs(v["v_gsph"] - v["v_ghia"])) == pytest.approx(s["v_max_deviation"])
    assert np.isfinite(u["u_gsph"]).all() and np.isfinite(v["v_gsph"]).all()
    e = np.genfromtxt(tmp_path / "kinetic_energy.csv", delimiter=",", names=True)
    # the lid spins the fluid up; with ghost nodes an acoustic exchange
    # between kinetic and elastic energy dips it by 1.4 % at 0.2 s
    # (measured E = 0.00638, 0.00881, 0.00869; over the fixed rows 0.00638,
    # 0.00775, 0.00950)
    assert np.allclose(e["t"], [0.0, 0.1, 0.2]) and np.all(e["E"][1:] > 1.2 * e["E"][0])
    assert s["kinetic_energy"] == pytest.approx(e["E"][-1])


def test_steady_state_ends_the_run_like_its_end_time(tmp_path, capfd):
    """With a tolerance that the second output already meets, the run ends
    there (t = 0.1 of 5 s), exit status 0, that output its last frame, the
    summary and the centre lines written with the steady time."""
    code, err = run_driver_in_process(
        ["-gsph_case", "cavity", "-gsph_cavity_nx", "16", "-gsph_cavity_end_time", "5",
         "-gsph_cavity_output_every", "0.1", "-gsph_cavity_steady_tol", "1e3",
         "-gsph_cavity_steady_window", "0.1",
         "-gsph_output_dir", str(tmp_path), *QUIET], capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["steady"] is True and s["steady_time"] == pytest.approx(0.1)
    assert s["final_time"] == pytest.approx(0.1) and s["steady_rate"] < 1e3
    frames = sorted(tmp_path.glob("particles_*.h5"))
    assert len(frames) == 2
    with h5py.File(frames[-1]) as f:
        assert f.attrs["time"] == pytest.approx(0.1) and f.attrs["step"] == s["steps"]
    assert (tmp_path / "centerline_u.csv").exists()
