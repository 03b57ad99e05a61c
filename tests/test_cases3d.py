"""The 3D cases through the driver, as a user runs them: the dam break to
its end at half resolution with 3D output (HDF5 with three columns, XDMF
``XYZ``, a PNG slice), its quasi-2D front against the 2D dam break's at the
same resolution, the hydrostatic tank, two ranks against one, and what 3D
refuses (one line, exit status 2)."""
import csv
import glob
import json
import os

import h5py
import numpy as np
import pytest

from conftest import run_gsph, run_mpi

QUIET = ("-gsph_monitor_every", "-1")


def summary(d):
    with open(os.path.join(d, "summary.json")) as f:
        return json.load(f)


def front(d):
    with open(os.path.join(d, "front.csv")) as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r["t"]), float(r["x_front"])] for r in rows])


@pytest.fixture(scope="module")
def dam3(tmp_path_factory):
    """The 3D dam break at half resolution to its end.  A step of it runs
    first, so that this run and the restart below use the same compiled
    kernels: the run that compiles them differs from the runs that load
    them at round-off (docs/known-problems.md)."""
    warm = tmp_path_factory.mktemp("dam3_warm")
    run_gsph("-gsph_case", "dam_break_3d", "-gsph_resolution", "0.5", "-ts_max_steps", "1",
             "-gsph_png", "0", "-gsph_output_dir", warm, *QUIET)
    out = tmp_path_factory.mktemp("dam3")
    run_gsph("-gsph_case", "dam_break_3d", "-gsph_resolution", "0.5",
             "-gsph_output_dir", out, *QUIET)
    return out


def test_dam_break_3d_runs_to_its_end_with_3d_output(dam3):
    s = summary(dam3)
    assert s["dim"] == 3 and s["case"] == "dam_break_3d"
    assert s["final_time"] == pytest.approx(0.3)
    assert s["wall_crossings"] == 0
    last = sorted(glob.glob(os.path.join(dam3, "particles_*.h5")))[-1]
    with h5py.File(last, "r") as f:
        assert f["position"].shape[1] == f["velocity"].shape[1] == 3
        assert f["normal"].shape[1] == 3
        assert f.attrs["dim"] == 3
        kind = f["kind"][...].ravel()
        wall_n = f["normal"][...][kind == 1]
        np.testing.assert_allclose(np.linalg.norm(wall_n, axis=1), 1.0, rtol=1e-12)
    xdmf = open(glob.glob(os.path.join(dam3, "*.xdmf"))[0]).read()
    assert 'GeometryType="XYZ"' in xdmf
    assert os.path.getsize(os.path.join(dam3, "last_frame.png")) > 10_000


def test_a_3d_restart_continues_bit_for_bit(dam3, tmp_path):
    """From the frame at 0.26 s to the end: the last frame equals the
    uninterrupted run's in every dataset."""
    frames = sorted(glob.glob(os.path.join(dam3, "particles_*.h5")))
    run_gsph("-gsph_restart", frames[-3], "-gsph_output_dir", tmp_path, "-gsph_png", "0",
             *QUIET)
    with h5py.File(frames[-1], "r") as a, \
            h5py.File(sorted(glob.glob(str(tmp_path / "particles_*.h5")))[-1], "r") as b:
        assert a.attrs["step"] == b.attrs["step"]
        for k in a:
            if isinstance(a[k], h5py.Dataset):
                np.testing.assert_array_equal(a[k][...], b[k][...], err_msg=k)


def test_quasi_2d_front_follows_the_2d_dam_break(dam3, tmp_path):
    """The column across the whole width: the front of the 3D run stays
    within 3 % of the 2D case's at the same resolution over the run (2.4 %
    measured at this half resolution, 10 layers across; 1.5 % at the
    default, in the long lane)."""
    run_gsph("-gsph_case", "dam_break", "-gsph_resolution", "0.5",
             "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    f2, f3 = front(tmp_path), front(dam3)
    t = np.linspace(0.05, 0.3, 26)
    x2 = np.interp(t, f2[:, 0], f2[:, 1])
    x3 = np.interp(t, f3[:, 0], f3[:, 1])
    assert np.abs(x3 / x2 - 1.0).max() < 0.03, np.abs(x3 / x2 - 1.0).max()


def test_two_ranks_equal_one_rank_in_3d(tmp_path):
    """The slabs along x serve 3D unchanged: every particle, by id, within
    1e-10 of the serial run (measured 2026-12-24: 3e-14 in v after 300 steps)."""
    args = ("-gsph_case", "dam_break_3d", "-gsph_resolution", "0.5", "-ts_max_steps",
            "300", "-gsph_png", "0", "-gsph_debug", *QUIET)
    run_gsph(*args, "-gsph_output_dir", tmp_path / "serial")
    run_mpi(2, *args, "-gsph_output_dir", tmp_path / "mpi")
    a = sorted(glob.glob(str(tmp_path / "serial" / "particles_*.h5")))[-1]
    b = sorted(glob.glob(str(tmp_path / "mpi" / "particles_*.h5")))[-1]
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert fa.attrs["step"] == fb.attrs["step"] == 300
        np.testing.assert_array_equal(fa["id"][...], fb["id"][...])
        for k in ("position", "nodal_velocity", "velocity", "density"):
            u, w = fa[k][...], fb[k][...]
            assert np.abs(u - w).max() <= 1e-10 * np.abs(u).max(), k
    s = summary(tmp_path / "mpi")
    assert s["ranks"] == 2 and s["migrations"] > 0, s["migrations"]


@pytest.mark.parametrize("option, value, why", [
    ("-gsph_quadrature", "background", "3D runs use nodal quadrature"),
])
def test_what_3d_does_not_have_is_refused(tmp_path, option, value, why):
    proc = run_gsph("-gsph_case", "hydrostatic_3d", option, value,
                    "-gsph_output_dir", tmp_path / "out", check=False)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("gsph: error")]
    assert len(lines) == 1 and option in lines[0] and why in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()


def test_the_ellipsoid_ode_is_monaghans_in_2d_and_keeps_the_volume():
    """drop_3d's exact solution: with two axes its ODE is the 2D drop's
    (RK4 of both to 1e-9), and the semi-axes' product, the volume over
    4 pi / 3, stays R^3 (incompressibility)."""
    from cases.drop_3d import exact_semi_axes, integrate_ellipsoid
    from cases.elliptical_drop import exact_semi_major_axis
    _, a = integrate_ellipsoid([-100.0, 100.0], np.ones(2), 0.0076)
    assert a[1] == pytest.approx(exact_semi_major_axis(0.0076), rel=1e-9)
    s = exact_semi_axes(0.0076, 100.0)
    assert np.prod(s) == pytest.approx(1.0, rel=1e-9)
    assert s[2] > 1.1          # the pressure stretches the drop along z too


def test_drop_3d_follows_its_exact_semi_axes(tmp_path):
    """Half resolution (1018 particles) to the end: each semi-axis (second
    moments) within 0.8 % of the ODE's (measured 2026-12-24: 0.63 %,
    0.092 %, 0.095 %; 0.18 %, 0.081 %, 0.033 % at the default 8217
    particles, 0.073 %, 0.051 %, 0.046 % at 27,574)."""
    run_gsph("-gsph_case", "drop_3d", "-gsph_resolution", "0.5", "-gsph_png", "0",
             "-gsph_output_dir", tmp_path, *QUIET)
    s = summary(tmp_path)
    assert s["dim"] == 3 and s["final_time"] == pytest.approx(0.0076)
    assert max(s["semi_axis_errors"]) < 0.008, s["semi_axis_errors"]
    assert s["semi_axes"][2] > 1.1       # stretched along z, as the ODE says


def test_the_memory_check_counts_3d_particles_twice(tmp_path):
    """A 3D run's estimate takes twice the 2D figure per particle (measured
    2078 B at 1M), and refuses before anything is written."""
    proc = run_gsph("-gsph_case", "dam_break_3d", "-gsph_dam_break_3d_nx", "400",
                    "-gsph_output_dir", tmp_path / "out", check=False)
    assert proc.returncode == 2, proc.stderr
    assert "4 KiB per particle" in proc.stderr and "-gsph_dam_break_3d_nx 400" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_poiseuille_3d_is_the_2d_channel_and_its_series(tmp_path):
    """The 3D channel, periodic in x and z, at half resolution (10 across)
    to its end: u against the start-up series within 0.65 % of the steady
    u_max (L2 over the particles), the centre-line speed within 1 %, no
    flow along z, and the error within a fifth of the 2D channel's at the
    same resolution (the flow does not depend on z)."""
    run_gsph("-gsph_case", "poiseuille_3d", "-gsph_resolution", "0.5", "-gsph_png", "0",
             "-gsph_output_dir", tmp_path / "3d", *QUIET)
    run_gsph("-gsph_case", "poiseuille", "-gsph_resolution", "0.5", "-gsph_png", "0",
             "-gsph_output_dir", tmp_path / "2d", *QUIET)
    s3, s2 = summary(tmp_path / "3d"), summary(tmp_path / "2d")
    assert s3["dim"] == 3 and s3["final_time"] == pytest.approx(1.0)
    assert s3["error"] < 0.0065, s3["error"]
    assert abs(s3["u_max"] / s3["u_max_exact"] - 1.0) < 0.01
    assert s3["w_max"] < 1e-3 * s3["u_max"], s3["w_max"]
    assert abs(s3["error"] - s2["error"]) < 0.2 * s2["error"], (s3["error"], s2["error"])


def test_probes_in_3d_read_the_hydrostatic_pressure(tmp_path):
    """``-gsph_probes "x,y,z"`` in the 3D tank: rows ``t, p, u, v, w`` per
    point; between a point at mid-depth and one near the bottom the
    pressure grows by rho0 g dz within 3 %, the velocity far below
    sqrt(g H)."""
    run_gsph("-gsph_case", "hydrostatic_3d", "-gsph_resolution", "0.5", "-ts_max_time",
             "0.05", "-gsph_probes", "0.1,0.1,0.1;0.1,0.1,0.04", "-gsph_probe_every", "0.01",
             "-gsph_png", "0", "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "probes.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["t", "p_0", "u_0", "v_0", "w_0", "p_1", "u_1", "v_1", "w_1"]
    H = summary(tmp_path)["depth"]
    last = rows[-1]
    assert float(last["t"]) == pytest.approx(0.05)
    p0, p1 = float(last["p_0"]), float(last["p_1"])
    assert 0 < p0 < p1
    assert p1 - p0 == pytest.approx(1000.0 * 9.81 * (0.1 - 0.04), rel=0.03), (p0, p1)
    for k in (0, 1):
        speed = max(abs(float(last[f"{c}_{k}"])) for c in "uvw")
        assert speed < 0.01 * (9.81 * H) ** 0.5
