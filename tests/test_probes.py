"""Probes (-gsph_probes, -gsph_probe_every): probes.csv of real runs of a
small hydrostatic tank -- its layout, the hydrostatic pressure at mid-depth,
NaN outside the fluid, sample times, bad input, a restart that appends, and
a run with probes equal to one without."""
import shutil

import h5py
import numpy as np
import pytest

from conftest import make_sim, run_driver_in_process

G, RHO0 = 9.81, 1000.0
DEPTH, NY = 0.5, 10
TANK = ("-gsph_case", "hydrostatic", "-gsph_hydrostatic_depth", str(DEPTH),
        "-gsph_hydrostatic_ny", str(NY), "-gsph_hydrostatic_width", "0.4",
        "-gsph_monitor_every", "-1", "-gsph_png", "0")


def water():
    """The bottom and surface of the tank's water block (gsph/case.wall_gap)."""
    dx = DEPTH / NY
    bottom = max(0.5 * dx, 0.7 * 1.3 * dx) - 0.5 * dx
    return bottom, bottom + DEPTH


def run(capfd, out, *args):
    code, err = run_driver_in_process([*TANK, "-gsph_output_dir", str(out), *args], capfd)
    assert code == 0, err
    return out / "probes.csv"


def read(path):
    with open(path) as f:
        head = f.readline().strip()
    return head, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_rows_mid_depth_pressure_and_nan_outside(tmp_path, capfd):
    bottom, surface = water()
    y = 0.5 * (bottom + surface)
    path = run(capfd, tmp_path, "-ts_max_steps", "20", "-gsph_probe_every", "0",
               "-gsph_probes", f"0.2,{y!r};0.2,{surface + 0.3!r}")
    head, rows = read(path)
    assert head == "t,p_0,u_0,v_0,p_1,u_1,v_1"
    assert rows.shape == (21, 7) and rows[0, 0] == 0.0      # t = 0 and every step
    assert np.all(np.diff(rows[:, 0]) > 0)
    p_exact = RHO0 * G * (surface - y)
    assert abs(rows[0, 1] - p_exact) < 0.02 * p_exact, (rows[0, 1], p_exact)
    assert np.all(np.abs(rows[0, 2:4]) < 1e-9)
    assert np.all(np.abs(rows[:, 2:4]) < 1e-2)              # a fluid at rest
    assert np.isnan(rows[:, 4:]).all()                      # above the water


def test_sample_times(tmp_path, capfd):
    path = run(capfd, tmp_path, "-ts_max_time", "0.03", "-gsph_probe_every", "0.01",
               "-gsph_probes", "0.2,0.2")
    _, rows = read(path)
    assert np.allclose(rows[:, 0], [0.0, 0.01, 0.02, 0.03], rtol=0, atol=1e-12)
    assert np.isfinite(rows).all()


@pytest.mark.parametrize("value", ["0.1,0.2;0.3", "0.1;0.2", "a,b", "nan,0.1",
                                   "0.1,inf", "0.1,0.2,0.3"])
def test_bad_value_exits_2_naming_the_option(tmp_path, capfd, value):
    code, err = run_driver_in_process([*TANK, "-ts_max_steps", "2", "-gsph_output_dir",
                                       str(tmp_path / "o"), "-gsph_probes", value], capfd)
    lines = [ln for ln in err.splitlines() if ln.startswith("gsph: error")]
    assert code == 2 and len(lines) == 1 and "-gsph_probes" in lines[0], err
    assert "Traceback" not in err and not (tmp_path / "o").exists()


def test_several_ranks_refused():
    from gsph.config import refusal
    sim = make_sim("hydrostatic", gsph_hydrostatic_ny=4, gsph_wall_nodes="none",
                   gsph_probes="0.1,0.1")
    try:
        assert "-gsph_probes" in refusal(sim.case, sim.opts, 2)
        assert refusal(sim.case, {**sim.opts, "probes": ""}, 2) is None
    finally:
        sim.destroy()


def test_restart_appends_from_the_restart_time(tmp_path, capfd):
    """A restart from an earlier frame drops the later rows and writes the
    same ones again (the restart is exact): the file equals the full run's."""
    full, again = tmp_path / "full", tmp_path / "again"
    probes = ("-gsph_probes", "0.2,0.2;0.05,0.1", "-gsph_output_every", "0.002")
    path = run(capfd, full, "-ts_max_steps", "16", *probes)
    shutil.copytree(full, again)
    code, err = run_driver_in_process(["-gsph_restart", str(again / "particles_0001.h5"),
                                       "-ts_max_steps", "16"], capfd)
    assert code == 0, err
    assert (again / "probes.csv").read_text() == path.read_text()


def test_probes_leave_the_run_as_it_is(tmp_path, capfd):
    """Sampling every step changes no other output (the boundary nodes'
    parameters are put back after each sample)."""
    a, b = tmp_path / "a", tmp_path / "b"
    run(capfd, a, "-ts_max_steps", "8", "-gsph_scheme", "leapfrog")
    run(capfd, b, "-ts_max_steps", "8", "-gsph_scheme", "leapfrog", "-gsph_probes", "0.2,0.2")
    for name in ("particles_0000.h5", "particles_0001.h5"):
        with h5py.File(a / name) as fa, h5py.File(b / name) as fb:
            for k in ("position", "velocity", "nodal_velocity", "density", "pressure"):
                assert np.array_equal(fa[k][...], fb[k][...]), (name, k)
