"""Wall loads (gsph.wall_loads, gsph.sensors): exact answers and identities.

- At rest the sensors read rho0 g (H - y) and the side walls carry
  rho0 g H^2 / 2, the bottom the water's weight (hydrostatic, free-slip
  ghost nodes).
- The loads are the whole of what the walls apply: the fluid rows' forces
  minus their weight equal the sum of the loads over the walls, to
  round-off, for Lennard-Jones walls, free-slip and no-slip ghost nodes,
  periodic images, and in 3D.
- forces.csv on two ranks is the serial one; a restart continues it;
  bad sensors are refused with one line.
"""
import csv

import numpy as np
import pytest

from conftest import make_sim, run_gsph, run_mpi, warm_kernels

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
G = 9.81


def read(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_tank_at_rest_reads_hydrostatic(tmp_path):
    """The tank (ny 10, free-slip ghost nodes) to t = 0.2 s, sampled every
    step: a sensor at the bottom's centre and two on the left wall read
    rho0 g (H - y); the side walls carry rho0 g H^2/2 and the bottom the
    water's weight.  The tank rings acoustically about its rest state, so
    each reading is bounded over the run and its mean more tightly
    (measured: means within 0.47 %, every sample within 0.9 %; the side
    walls' mean 0.43 %, the bottom within 0.8 % of the weight)."""
    H, dx = 0.5, 0.05
    inset = max(0.5 * dx, 0.7 * 1.3 * dx) - 0.5 * dx
    bottom, left = inset, inset
    ys = (bottom + 0.1, bottom + 0.3)
    sensors = ";".join([f"0.5,{bottom},0.1"] + [f"{left},{y},0.1" for y in ys])
    run_gsph("-gsph_case", "hydrostatic", "-gsph_hydrostatic_ny", "10", "-ts_max_time",
             "0.2", "-gsph_output_every", "0.05", "-gsph_sensors", sensors,
             "-gsph_output_dir", tmp_path, *QUIET)
    head, p = read(tmp_path / "sensors.csv")
    assert head == ["t", "p_0", "p_1", "p_2"] and len(p) > 50
    exact = 1000.0 * G * (H - np.array([0.0, 0.1, 0.3]))
    err = p[:, 1:] / exact - 1.0
    assert np.abs(err).max() < 1.5e-2 and np.abs(err.mean(0)).max() < 7.5e-3
    head, F = read(tmp_path / "forces.csv")
    assert head == ["t", "Fx_xmin", "Fy_xmin", "Fx_ymin", "Fy_ymin", "Fx_xmax", "Fy_xmax"]
    assert len(F) == 5                                   # t = 0, 0.05, ..., 0.2
    side = 0.5 * 1000.0 * G * H ** 2
    assert abs(-F[:, 1].mean() / side - 1.0) < 7.5e-3         # pushed outwards: -x
    np.testing.assert_allclose(F[:, 5], -F[:, 1], rtol=1e-12)  # the mirror image
    import h5py
    with h5py.File(tmp_path / "particles_0000.h5") as f:
        weight = float(f["mass"][()].sum()) * G
    np.testing.assert_allclose(-F[:, 4], weight, rtol=1.5e-2)  # pushed down
    assert np.abs(F[:, [2, 3, 6]]).max() < 1e-9 * side        # free slip: no shear


@pytest.mark.parametrize("case, opts", [
    ("hydrostatic", {"gsph_hydrostatic_ny": 8}),
    ("dam_break", {"gsph_dam_break_nx": 8, "gsph_wall_nodes": "freeslip"}),
    ("dam_break", {"gsph_dam_break_nx": 8}),
    ("poiseuille", {"gsph_poiseuille_ny": 8}),
    ("hydrostatic_3d", {"gsph_hydrostatic_3d_nz": 6}),
    ("hydrostatic_3d", {"gsph_hydrostatic_3d_nz": 6, "gsph_wall_model": "planes"}),
    ("dam_break_3d", {"gsph_dam_break_3d_nx": 6}),        # its walls: planes
])
def test_loads_are_what_the_walls_apply(case, opts):
    """After 40 steps, at one state: the fluid rows' forces of an
    evaluation minus the weight their quadrature points carry, ``sum_i
    f_i - g sum_k m_k``, are the loads summed over every wall, to
    round-off (the wall model's whole action on the fluid), and the
    loads are not zero."""
    sim = make_sim(case, **opts)
    try:
        sim.setup_ts()
        sim.ts.setMaxSteps(40)
        sim.stepper.run_loop()
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        ev = sim.evaluate(x, v, rho)
        total = ev.force.sum(0) - np.asarray(sim.case.gravity) * sim.table.mass.sum()
        s = sim.stepper.sensors
        s.sample(sim.time, sensors=False, forces=False)
        on_walls = s.last_forces.sum(0)
        scale = np.abs(s.last_forces).max()
        assert scale > 0
        np.testing.assert_allclose(-on_walls, total, rtol=0, atol=1e-9 * scale)
    finally:
        sim.destroy()


def test_two_ranks_give_the_serial_forces(tmp_path):
    """The dam break (Lennard-Jones walls) and the tank (ghost nodes) on
    two ranks: forces.csv and sensors.csv as the serial run's to
    round-off."""
    for case, extra in (("dam_break", ["-gsph_dam_break_nx", "10", "-ts_max_time", "0.06",
                                       "-gsph_sensors", "0.03,0.0,0.01"]),
                        ("hydrostatic", ["-gsph_hydrostatic_ny", "10", "-ts_max_time",
                                         "0.05", "-gsph_sensors", "0.5,0.016,0.1"])):
        one, two = tmp_path / f"{case}1", tmp_path / f"{case}2"
        common = ["-gsph_case", case, *extra, "-gsph_output_every", "0.01", *QUIET]
        run_gsph(*common, "-gsph_output_dir", one)
        run_mpi(2, *common, "-gsph_output_dir", two)
        for name in ("forces.csv", "sensors.csv"):
            h1, a1 = read(one / name)
            h2, a2 = read(two / name)
            assert h1 == h2 and a1.shape == a2.shape
            np.testing.assert_allclose(a2, a1, rtol=1e-9, atol=1e-9 * np.abs(a1).max())
        assert np.abs(read(one / "forces.csv")[1][1:, 1:]).max() > 0


def test_restart_continues_the_series(tmp_path):
    """A restart from the frame at t = 0.04 s keeps forces.csv and
    sensors.csv up to it and appends: the rows are the uninterrupted run's."""
    common = ["-gsph_case", "dam_break", "-gsph_dam_break_nx", "8", "-gsph_output_every",
              "0.02", "-gsph_sensors", "0.03,0.0,0.01", *QUIET]
    whole, part = tmp_path / "whole", tmp_path / "part"
    run_gsph(*common, "-ts_max_time", "0.08", "-gsph_output_dir", whole)
    run_gsph(*common, "-ts_max_time", "0.08", "-gsph_output_dir", part)
    run_gsph("-gsph_restart", part / "particles_0002.h5", "-ts_max_time", "0.08", *QUIET)
    for name in ("forces.csv", "sensors.csv"):
        _, a = read(whole / name)
        _, b = read(part / name)
        assert a.shape == b.shape
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("value, words", [
    ("0.3,0.3,0.01", "lies on 0 walls"),
    ("0.3,0.02", "expected x,y,size"),
    ("0.3,0.02,0", "must be > 0"),
])
def test_bad_sensors_are_refused(tmp_path, value, words):
    proc = run_gsph("-gsph_case", "dam_break", "-gsph_sensors", value, "-gsph_output_dir",
                    tmp_path, *QUIET, check=False)
    assert proc.returncode == 2 and words in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_lobovsky_has_its_four_far_wall_sensors(tmp_path):
    """The wall-impact case's defaults: four sensors on the far wall (3,
    15, 30 and 80 mm), t sqrt(g/H) = 6 as its end; a few steps run."""
    run_gsph("-gsph_case", "lobovsky", "-gsph_lobovsky_nx", "20", "-ts_max_steps", "20",
             "-gsph_output_dir", tmp_path, *QUIET)
    head, p = read(tmp_path / "sensors.csv")
    assert head == ["t", "p_0", "p_1", "p_2", "p_3"] and len(p) == 21
    import json
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["case"] == "lobovsky" and set(s["wall_forces_final"]) == {"xmin", "ymin", "xmax"}


def test_momentum_balance_of_the_dam_break(tmp_path):
    """The default dam break to 0.15 s (the front hits the far wall at
    about 0.11 s), frames every 0.01 s, forces.csv every step: over each
    interval between frames the change of the fluid's momentum sum m v^
    less its weight's impulse is the impulse of the forces on the walls,
    to 1 % of rho g H^2 (measured: 0.52 % at worst over the whole run to
    0.3 s; at nx 10, 3.9 % during the impact: with a = f / M_L the
    momentum changes by sum_j dM_L,j/dt v_j besides the forces, a term
    that falls with the resolution)."""
    import glob
    import h5py
    run_gsph("-gsph_case", "dam_break", "-ts_max_time", "0.15", "-gsph_output_every",
             "0.01", "-gsph_force_every", "0", "-gsph_output_dir", tmp_path, *QUIET)
    P, T = [], []
    for name in sorted(glob.glob(str(tmp_path / "particles_*.h5"))):
        with h5py.File(name) as f:
            fl = f["kind"][()] == 0
            m = f["mass"][()][fl]
            P.append((m[:, None] * f["velocity"][()][fl]).sum(0))
            T.append(f.attrs["time"])
            weight = m.sum() * np.array([0.0, -G])
    P, T = np.array(P), np.array(T)
    _, F = read(tmp_path / "forces.csv")
    on_fluid = -np.stack([F[:, 1::2].sum(1), F[:, 2::2].sum(1)], axis=1)
    H = 2 * 0.05715
    scale = 1000.0 * G * H * H
    assert len(T) == 16 and np.abs(on_fluid).max() > 0.3 * scale
    for i in range(len(T) - 1):
        s = (F[:, 0] >= T[i] - 1e-12) & (F[:, 0] <= T[i + 1] + 1e-12)
        impulse = np.trapz(on_fluid[s], F[s, 0], axis=0)
        change = P[i + 1] - P[i] - weight * (T[i + 1] - T[i])
        assert np.abs(change - impulse).max() < 0.01 * scale * (T[i + 1] - T[i]), T[i]


def test_jet_impact_runs_and_reports_its_force(tmp_path):
    """The jet on a wall, coarse (8 particles across) to 0.1 s: the inflow
    enters and leaves, the wall takes about rho U^2 b over the run's last
    half (measured: the wall clear of the outlets -1.8 %, the whole wall
    -13 %; the stagnation sensor +39 % at this resolution; the default
    resolution's figures are the long lane's).  The first particles leave
    at about 0.08 s."""
    import json
    run_gsph("-gsph_case", "jet_impact", "-gsph_jet_impact_nb", "8", "-ts_max_time", "0.1",
             "-gsph_output_dir", tmp_path, *QUIET)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["n_injected"] > 0 and s["n_removed"] > 0
    assert s["wall_force_exact"] == pytest.approx(20.0)
    assert s["stagnation_pressure_exact"] == pytest.approx(500.0)
    assert abs(s["wall_force_central_error"]) < 0.05
    assert abs(s["wall_force_error"]) < 0.2 and 0.0 < s["stagnation_pressure"] < 2000.0
    head, F = read(tmp_path / "forces.csv")
    assert head[:3] == ["t", "Fx_ymax", "Fy_ymax"] and len(F) > 20


def test_sensor_and_force_cadence(tmp_path):
    """-gsph_sensor_every and -gsph_force_every: the rows land on the
    multiples of their intervals, t = 0 included."""
    run_gsph("-gsph_case", "hydrostatic", "-gsph_hydrostatic_ny", "8", "-ts_max_time",
             "0.05", "-gsph_sensors", "0.5,0.02,0.1", "-gsph_sensor_every", "0.01",
             "-gsph_force_every", "0.025", "-gsph_output_dir", tmp_path, *QUIET)
    _, p = read(tmp_path / "sensors.csv")
    np.testing.assert_allclose(p[:, 0], np.arange(6) * 0.01, atol=1e-12)
    _, F = read(tmp_path / "forces.csv")
    np.testing.assert_allclose(F[:, 0], [0.0, 0.025, 0.05], atol=1e-12)


def test_sensor_in_3d_reads_the_bottom_pressure(tmp_path):
    """The 3D tank at rest (nz 8, free-slip ghosts), 20 steps: a 4 cm square
    sensor at the bottom's centre reads rho0 g H within 1 % (measured
    0.004 % at t = 0, 0.36 % after 20 steps), and the bottom carries the
    water's weight within 1 % (measured 0.49 % at t = 0, 0.11 % after)."""
    import h5py
    dx = 0.2 / 8
    bottom = max(0.5 * dx, 0.7 * 1.3 * dx) - 0.5 * dx
    run_gsph("-gsph_case", "hydrostatic_3d", "-gsph_hydrostatic_3d_nz", "8",
             "-ts_max_steps", "20", "-gsph_sensors", f"0.1,0.1,{bottom},0.04",
             "-gsph_output_dir", tmp_path, *QUIET)
    _, p = read(tmp_path / "sensors.csv")
    np.testing.assert_allclose(p[:, 1], 1000.0 * G * 0.2, rtol=1e-2)
    head, F = read(tmp_path / "forces.csv")
    assert "Fz_zmin" in head
    with h5py.File(tmp_path / "particles_0000.h5") as f:
        weight = float(f["mass"][()][f["kind"][()] == 0].sum()) * G
    np.testing.assert_allclose(-F[:, head.index("Fz_zmin")], weight, rtol=1e-2)


@pytest.mark.parametrize("ranks", [1, 2])
def test_sampling_changes_nothing_of_the_run(tmp_path, ranks):
    """The dam break on free-slip ghost nodes (the leapfrog, whose drift
    reuses the last evaluation's functions), sensors and forces every step
    or not at all: the frames are the same, bit for bit."""
    import h5py
    common = ["-gsph_case", "dam_break", "-gsph_dam_break_nx", "10", "-gsph_wall_nodes",
              "freeslip", "-ts_max_time", "0.03", "-gsph_output_every", "0.01", *QUIET]
    runs = {"quiet": [], "sampled": ["-gsph_sensors", "0.03,0.0,0.01", "-gsph_force_every",
                                     "0"]}
    warm_kernels(tmp_path / "warm", *common, ranks=ranks)
    for name, extra in runs.items():
        args = [*common, *extra, "-gsph_output_dir", tmp_path / name]
        run_gsph(*args) if ranks == 1 else run_mpi(ranks, *args)
    for k in range(4):
        frame = f"particles_{k:04d}.h5"
        with h5py.File(tmp_path / "quiet" / frame) as a, \
                h5py.File(tmp_path / "sampled" / frame) as b:
            for key in ("position", "nodal_velocity", "density"):
                np.testing.assert_array_equal(a[key][()], b[key][()])
