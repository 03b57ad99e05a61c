"""The general dam break: -gsph_dam_break_height sets the column's height
(default 2a), front.csv records the water height at the left wall."""
import json

import numpy as np

from conftest import run_driver_in_process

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
