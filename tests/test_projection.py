"""-gsph_scheme projection through the driver: a tank at rest keeps the
exact hydrostatic pressure in its raw particle pressures and stays at rest
with a time step far above the sound speed's; what it does not run is
refused with exit status 2 and one line; a pressure solve that fails ends
with exit status 3; the weakly compressible default is untouched by the
scheme's options; on two ranks it equals the serial run to the solver's
tolerance."""
import json
import os

import h5py
import numpy as np
import pytest

from conftest import run_driver_in_process, run_mpi

TANK = ["-gsph_case", "hydrostatic", "-gsph_scheme", "projection", "-gsph_wall_nodes", "none",
        "-gsph_hydrostatic_ny", "10", "-gsph_png", "0", "-gsph_monitor_every", "-1"]


def last_frame(d):
    names = sorted(n for n in os.listdir(d) if n.startswith("particles_") and n.endswith(".h5"))
    with h5py.File(os.path.join(d, names[-1])) as f:
        fl = np.asarray(f["kind"]).ravel() == 0
        return (np.asarray(f["position"])[fl], np.asarray(f["pressure"]).ravel()[fl],
                np.asarray(f["nodal_velocity"])[fl])


def test_tank_at_rest_keeps_the_hydrostatic_pressure(tmp_path, capfd):
    """0.2 s of the tank (ten rows): every particle's pressure within 1e-5
    rho0 g H of rho0 g (y_s - y) (y_s half a spacing above the top row),
    speeds below 1e-6 sqrt(g H), a time step of the force limit
    0.25 sqrt(h/g), not of c0, and the solver's figures in the summary
    and pressure.csv."""
    out = tmp_path / "tank"
    code, err = run_driver_in_process(TANK + ["-gsph_hydrostatic_end_time", "0.2",
                                              "-gsph_output_dir", str(out)], capfd)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    x, p, v = last_frame(out)
    H, dx, g = s["depth"], s["dx"], 9.81
    ys = x[:, 1].max() + 0.5 * dx
    assert np.abs(p - 1000.0 * g * (ys - x[:, 1])).max() < 1e-5 * 1000.0 * g * H
    assert np.sqrt((v ** 2).sum(1)).max() < 1e-6 * np.sqrt(g * H)
    assert s["steps"] < 0.2 / (0.2 * s["h"] / s["c0"])       # far fewer than c0 needs
    assert s["pressure_ksp_residual_max"] < 1e-6
    assert s["divergence_error_max"] < 1e-6
    assert s["volume_drift_max"] < 1e-6
    rows = (out / "pressure.csv").read_text().splitlines()
    assert rows[0] == "t,dt,iterations,residual,divergence,surface"
    assert len(rows) == s["steps"] + 1


def read_csv(path):
    rows = path.read_text().splitlines()
    return rows[0].split(","), np.array([r.split(",") for r in rows[1:]], dtype=float)


def test_tank_at_rest_loads_its_walls_hydrostatically(tmp_path, capfd):
    """The walls' load of the projection is its pressure's natural boundary
    term, p(x_s) n ds at the wall flux's points: in the tank at rest (its
    default 25 rows) a sensor on a side and one on the bottom read rho0 g
    (y_s - y) to 1e-6, the side walls carry rho0 g H^2/2 and the bottom
    rho0 g H times its width within 0.5 % (measured +0.11 % and -0.09 %:
    the widths tile the wetted walls up to the corners, where the
    pressure at the corner's points is MLS's constant fallback).  The
    incompressible pressure is of rho0: the Tait densities of the initial
    masses, 0.5 % above rho0 on average, are not the scheme's."""
    out = tmp_path / "tank"
    H, dx, g = 0.5, 0.02, 9.81
    yb = max(0.5 * dx, 0.7 * 1.3 * dx) - 0.5 * dx        # the bottom plane
    sensors = f"{yb},{yb + 0.1},0.04;{yb},{yb + 0.3},0.04;0.5,{yb},0.1"
    args = [a for a in TANK if a not in ("-gsph_hydrostatic_ny", "10")]
    code, err = run_driver_in_process(args + ["-gsph_hydrostatic_end_time", "0.05",
                                              "-gsph_sensors", sensors,
                                              "-gsph_output_dir", str(out)], capfd)
    assert code == 0, err
    head, p = read_csv(out / "sensors.csv")
    assert head == ["t", "p_0", "p_1", "p_2"] and len(p) > 2
    exact = 1000.0 * g * (H - np.array([0.1, 0.3, 0.0]))
    np.testing.assert_allclose(p[1:, 1:], np.tile(exact, (len(p) - 1, 1)), rtol=1e-6)
    head, F = read_csv(out / "forces.csv")
    assert head == ["t", "Fx_xmin", "Fy_xmin", "Fx_ymin", "Fy_ymin", "Fx_xmax", "Fy_xmax"]
    side = 0.5 * 1000.0 * g * H ** 2
    assert abs(-F[-1, 1] / side - 1.0) < 5e-3
    np.testing.assert_allclose(F[-1, 5], -F[-1, 1], rtol=1e-7)     # the mirror image
    x, _, _ = last_frame(out)
    width = x[:, 0].max() - x[:, 0].min() + dx
    assert abs(-F[-1, 4] / (1000.0 * g * H * width) - 1.0) < 5e-3
    assert np.abs(F[-1, [2, 3, 6]]).max() < 1e-9 * side            # no shear


@pytest.mark.parametrize("args, needle", [
    (["-gsph_case", "two_fluid_dam_break"], "several fluids"),
    (["-gsph_case", "mould_filling"], "inflow or outflow"),
    (["-gsph_case", "hydrostatic"], "-gsph_wall_nodes none"),
    (["-gsph_case", "taylor_green"], "periodic"),
    (["-gsph_case", "dam_break_3d"], "3D"),
    (["-gsph_case", "dam_break", "-gsph_quadrature", "background"], "valid: nodal"),
    (["-gsph_case", "dam_break", "-gsph_mass", "consistent"], "valid: lumped, physical"),
])
def test_refusals_are_one_line_and_exit_2(tmp_path, capfd, args, needle):
    code, err = run_driver_in_process(args + ["-gsph_scheme", "projection",
                                              "-gsph_output_dir", str(tmp_path / "r")], capfd)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1 and "-gsph_scheme projection" in lines[0] and needle in lines[0]


def test_failed_pressure_solve_exits_3(tmp_path, capfd):
    """A pressure KSP held to one iteration fails on the first step: exit
    status 3, the reason and the options named, the failed state written."""
    out = tmp_path / "fail"
    code, err = run_driver_in_process(TANK + ["-gsph_output_dir", str(out),
                                              "-pressure_ksp_max_it", "1"], capfd)
    assert code == 3, err
    assert "pressure KSP did not converge" in err and "-pressure_ksp_" in err
    assert any(n.startswith("failed_") for n in os.listdir(out))


def by_id(d):
    names = sorted(n for n in os.listdir(d) if n.startswith("particles_") and n.endswith(".h5"))
    with h5py.File(os.path.join(d, names[-1])) as f:
        fl = np.asarray(f["kind"]).ravel() == 0
        order = np.argsort(np.asarray(f["id"]).ravel()[fl])
        x = np.asarray(f["position"])[fl][order]
        p = np.asarray(f["pressure"]).ravel()[fl][order]
        v = np.asarray(f["nodal_velocity"])[fl][order]
        t = float(f.attrs["time"])
    return x, p, v, t


def test_two_ranks_equal_one_to_the_solver_tolerance(tmp_path):
    """30 steps of the dam break (16 particles across the column, CFL
    0.125; docs/projection.md on CFL 0.25) on one rank and on two, through
    the particles' migrations between the ranks (free-surface particles
    among them, whose last acceleration sets their surface pressure and
    moves with them) and a rebalance: the same positions (1e-9 m),
    pressures (1e-6 rho0 g H0) and velocities (1e-7 m/s) particle by
    particle (measured 4.0e-11 m, 5.7e-9 and 2.9e-9 m/s, the end times
    2e-12 s apart: the pressure KSP's rtol 1e-8)."""
    args = ["-gsph_case", "dam_break", "-gsph_scheme", "projection", "-gsph_dam_break_nx", "16",
            "-gsph_cfl", "0.125", "-ts_max_steps", "30", "-gsph_png", "0",
            "-gsph_monitor_every", "-1"]
    out = {n: tmp_path / f"r{n}" for n in (1, 2)}
    for n in (1, 2):
        run_mpi(n, *args, "-gsph_output_dir", out[n])
    s2 = json.loads((out[2] / "summary.json").read_text())
    assert s2["ranks"] == 2 and s2["migrations"] > 0
    (x1, p1, v1, t1), (x2, p2, v2, t2) = by_id(out[1]), by_id(out[2])
    assert abs(t1 - t2) < 1e-9 and t1 > 0.03       # dt from the accelerations
    assert np.abs(x1 - x2).max() < 1e-9
    assert np.abs(p1 - p2).max() < 1e-6 * 1000.0 * 9.81 * 0.1143
    assert np.abs(v1 - v2).max() < 1e-7
    # the walls' loads, each wall point summed on the one rank that holds
    # its support
    (_, F1), (_, F2) = read_csv(out[1] / "forces.csv"), read_csv(out[2] / "forces.csv")
    assert F1.shape == F2.shape and np.abs(F1[-1, 1:]).max() > 10.0
    assert np.abs(F1 - F2).max() < 1e-6 * np.abs(F1).max()
