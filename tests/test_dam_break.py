"""The general dam break: -gsph_dam_break_height sets the column's height
(default 2a), front.csv records the water height at the left wall, probes on a wall
record the impact, -gsph_dam_break_gate_speed holds the column by a rising gate."""
import json

import h5py
import numpy as np

from conftest import case_options, run_driver_in_process

A = 0.05715
QUIET = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "10", "-gsph_monitor_every",
         "-1", "-gsph_png", "0")


def test_half_a_column_starts_at_its_height(tmp_path, capfd):
    code, err = run_driver_in_process([*QUIET, "-gsph_dam_break_height", str(0.5 * A),
                                       "-ts_max_steps", "5", "-gsph_output_dir",
                                       str(tmp_path)], capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["height"] == 0.5 * A and s["n_fluid"] == 10 * 5 and s["steps"] == 5
    with open(tmp_path / "front.csv") as f:
        assert f.readline().strip() == "t,x_front,h_wall"
    front = np.loadtxt(tmp_path / "front.csv", delimiter=",", skiprows=1)
    dx = A / 10
    assert front.shape == (6, 3) and front[0, 0] == 0.0
    # the top of the column's cells, above the gap of the first row to the bottom
    assert abs(front[0, 2] - 0.5 * A) < dx, front[0]
    assert np.all(np.abs(front[:, 2] - front[0, 2]) < 0.1 * dx)   # 5 steps: still there


def test_the_tank_must_hold_the_column(tmp_path, capfd):
    code, err = run_driver_in_process([*QUIET, "-gsph_dam_break_height", str(5 * A),
                                       "-gsph_output_dir", str(tmp_path / "o")], capfd)
    assert code == 2 and "-gsph_dam_break_height" in err, err


def test_a_taller_column_hits_the_right_wall_probe(tmp_path, capfd):
    """A 0.15 m column (2.6 a) to 0.3 s with two probes on the right wall, a
    quarter spacing inside the outer column of particles: the lower one is
    empty until the front comes within a support (2h) of it, then records
    the impact (measured, nx 10: fluid from t = 0.2850 s, when front.csv puts
    the front 2h from it; peak 33 kPa = 22 rho0 g H), the upper one (0.02 m)
    is reached later (0.2922 s)."""
    dx = A / 10
    x = 8 * A - max(0.5, 0.7 * 1.3) * dx - 0.25 * dx
    code, err = run_driver_in_process([*QUIET, "-gsph_dam_break_height", "0.15",
                                       "-gsph_probes", f"{x},{0.91 * dx + dx};{x},0.02",
                                       "-gsph_output_dir", str(tmp_path)], capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert abs(s["final_time"] - 0.3) < 1e-12 and s["wall_crossings"] == 0
    assert s["height"] == 0.15
    with open(tmp_path / "probes.csv") as f:
        assert f.readline().strip() == "t,p_0,u_0,v_0,p_1,u_1,v_1"
    p = np.genfromtxt(tmp_path / "probes.csv", delimiter=",", names=True)
    front = np.genfromtxt(tmp_path / "front.csv", delimiter=",", names=True)
    wet = ~np.isnan(p["p_0"])
    t_wet = p["t"][wet][0]
    t_reach = front["t"][np.argmax(front["x_front"] >= x - 2 * 1.3 * dx)]
    assert abs(t_wet - t_reach) < 0.002, (t_wet, t_reach)
    assert np.all(np.isnan(p["p_0"][p["t"] < t_reach - 0.002]))
    assert np.nanmax(p["p_0"]) > 3 * 1000 * 9.81 * 0.15        # the impact
    wet1 = ~np.isnan(p["p_1"])
    assert wet1.any() and p["t"][wet1][0] > t_wet


def test_the_gate_stands_at_the_column_face_and_rises(tmp_path, capfd):
    """-gsph_dam_break_gate_speed: a plate one wall spacing thick, r0 from the
    column's last particles (as the left wall is from its first), from the
    bottom to the tank's top, lifted at the speed from t = 0 while the tank
    stays; the particle count of the set-up counts it."""
    from cases import dam_break
    U, dx = 1.5, A / 10
    ws, gap = dx / 3, 0.7 * 1.3 * dx
    with case_options("dam_break", gsph_dam_break_nx=10) as (s0, o):
        n0 = dam_break.particle_count(o)
    with case_options("dam_break", gsph_dam_break_nx=10, gsph_dam_break_gate_speed=U) as (s, o):
        n = dam_break.particle_count(o)
        gate = s.wall_velocity[:, 1] != 0
        assert n - n0 == gate.sum() == len(s.wall_position) - len(s0.wall_position)
        assert np.all(s.wall_velocity[gate, 1] == U) and not np.any(s.wall_velocity[:, 0])
        xg = s.fluid_position[:, 0].max() + gap
        assert abs(xg - (gap + A - dx + gap)) < 1e-12
        g = s.wall_position[gate]
        assert np.allclose([g[:, 0].min(), g[:, 0].max()], [xg, xg + ws])
        assert np.allclose([g[:, 1].min(), g[:, 1].max()], [0.0, 4 * A])
        assert len(g) == 2 * round(4 * A / ws) + 2
    code, err = run_driver_in_process([*QUIET, "-gsph_dam_break_gate_speed", str(U),
                                       "-ts_max_time", "0.03", "-gsph_dam_break_output_every",
                                       "0.015", "-gsph_output_dir", str(tmp_path)], capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["wall_crossings"] == 0 and s["gate_speed"] == U
    assert abs(s["gate_lift"] - U * 0.03) < 1e-12 and abs(s["gate_x"] - xg) < 1e-12
    with h5py.File(tmp_path / "particles_0000.h5") as f0, \
            h5py.File(tmp_path / "particles_0002.h5") as f2:
        k = f0["kind"][()].ravel() == 1
        w0, w2 = f0["position"][()][k], f2["position"][()][k]
        moved = np.abs(w2 - w0).max(1) > 0
        assert moved.sum() == len(g)                       # the gate, not the tank
        assert np.allclose(w2[moved] - w0[moved], [0.0, U * f2.attrs["time"]])
        fl = f2["kind"][()].ravel() == 0
        x = f2["position"][()][fl]
    # the lift, 45 mm, lets the bottom rows out under the plate
    assert x[:, 0].max() > xg + ws and x[x[:, 0] > xg, 1].max() < U * 0.03


def test_without_a_gate_the_walls_are_the_tank(tmp_path):
    with case_options("dam_break", gsph_dam_break_nx=10) as (s, o):
        assert s.wall_velocity is None and len(s.wall_position) == 48 * 10 + 1


def test_a_negative_gate_speed_is_refused(tmp_path, capfd):
    code, err = run_driver_in_process([*QUIET, "-gsph_dam_break_gate_speed", "-1",
                                       "-gsph_output_dir", str(tmp_path)], capfd)
    assert code == 2 and "-gsph_dam_break_gate_speed -1.0: must be >= 0" in err, err
