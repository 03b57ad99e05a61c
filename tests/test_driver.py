"""End-to-end runs of the ``gsph`` driver: cases, output layout read back,
-help, bad input, divergence, other TS types."""
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from conftest import ROOT, run_gsph
from gsph.output import OUTPUT_FIELDS

QUIET = ("-gsph_monitor_every", "-1")


def summary(d):
    with open(os.path.join(d, "summary.json")) as f:
        return json.load(f)


def test_elliptical_drop_lumped_within_one_percent(tmp_path):
    """The target is 1 %; the check is 3x the measured error (+0.118 %)."""
    run_gsph("-gsph_case", "elliptical_drop", "-gsph_resolution", "0.5",
             "-gsph_mass", "lumped", "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert abs(s["final_time"] - 0.0076) < 1e-12
    assert abs(s["semi_major_axis"] - s["semi_major_axis_exact"]) < 0.0035 * s["semi_major_axis_exact"]
    assert s["semi_major_axis"] > 1.9          # it did deform (exact 1.9445)


def test_elliptical_drop_consistent_wendland_within_one_percent(tmp_path):
    """The converged consistent mass needs a positive definite kernel and a
    small CFL with nodal quadrature (known problems).  The target is 1 %;
    the check is 3x the measured error (-0.268 %)."""
    run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
             "-gsph_mass", "consistent", "-gsph_mass_solver", "factored",
             "-gsph_kernel", "wendland2", "-gsph_cfl", "0.05",
             "-gsph_scheme", "leapfrog", "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert s["mass"] == "consistent" and s["mass_ksp_iterations_mean"] > 10
    assert abs(s["semi_major_axis"] - s["semi_major_axis_exact"]) < 0.008 * s["semi_major_axis_exact"]


def test_elliptical_drop_consistent_within_one_percent(tmp_path):
    """The default consistent configuration: -gsph_mass consistent alone
    (cubic spline, the polynomial solve at the lumped time step, the drop's
    leapfrog at CFL 0.5).  The target is 1 %; the check is 3x the measured
    error at dx = 0.1 (-0.28 %; -0.22 % with -gsph_scheme pc in 713 steps)."""
    run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
             "-gsph_mass", "consistent", "-gsph_output_dir", tmp_path, "-gsph_png", "0",
             *QUIET)
    s = summary(tmp_path)
    assert (s["mass"], s["mass_solver"], s["kernel"]) == ("consistent", "polynomial", "cubic")
    assert s["mass_ksp_iterations_mean"] == 1 and 160 < s["steps"] < 200
    err = abs(s["semi_major_axis"] / s["semi_major_axis_exact"] - 1.0)
    assert err < 0.0085, err


def test_factored_and_assembled_mass_solves_give_the_same_run(tmp_path):
    """The factored solve (two solves with N, M never formed) and the assembled
    M are the same discretization (42): 200 leapfrog steps of the drop end in
    the same state up to the solver tolerance (measured, relative to the
    largest value: 2.4e-13 in the nodal velocities, 3.1e-14 in the
    interpolated ones, 2.9e-15 in the densities, 1.1e-15 in the positions;
    the checks are 3x these)."""
    out = {}
    for solver in ("factored", "assembled"):
        d = tmp_path / solver
        run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
                 "-gsph_mass", "consistent", "-gsph_mass_solver", solver,
                 "-gsph_kernel", "wendland2", "-gsph_cfl", "0.05", "-gsph_scheme", "leapfrog",
                 "-ts_max_steps", "200", "-gsph_elliptical_drop_output_every", "1",
                 "-gsph_output_dir", d, "-gsph_png", "0", *QUIET)
        assert summary(d)["mass_solver"] == solver
        last = sorted(p for p in os.listdir(d) if p.startswith("particles_"))[-1]
        with h5py.File(d / last, "r") as f:
            assert f.attrs["step"] == 200
            out[solver] = {k: f[k][...] for k in ("position", "velocity", "nodal_velocity",
                                                   "density")}
    tol = {"position": 3.5e-15, "velocity": 1e-13, "nodal_velocity": 7e-13,
           "density": 9e-15}
    for k, a in out["factored"].items():
        b = out["assembled"][k]
        assert np.abs(a - b).max() <= tol[k] * np.abs(b).max(), k
    assert not np.array_equal(out["factored"]["velocity"], out["assembled"]["velocity"])


def test_hydrostatic_tank_stays_at_rest(tmp_path):
    """The tank at rest with the default configuration (linear MLS, lumped,
    free-slip ghost nodes) to 0.25 s: max speed under 1 % of sqrt(gH),
    bottom pressure within 2 % (the long lane runs it to 1 s: 0.031 % and
    +0.73 %)."""
    run_gsph("-gsph_case", "hydrostatic", "-gsph_mass", "lumped", "-ts_max_time", "0.25",
             "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert s["max_speed"] < 0.01 * s["sqrt_gH"]
    assert abs(s["bottom_pressure"] - s["bottom_pressure_exact"]) < 0.02 * s["bottom_pressure_exact"]


def test_hydrostatic_tank_at_rest_shepard_configuration(tmp_path):
    """The issue's check (max speed < 1 % of sqrt(gH) after 0.5 s, bottom
    pressure within 2 % of rho g H) with the paper's walls alone
    (-gsph_wall_nodes none): Shepard functions, no-slip wall penalty,
    leapfrog, bulk viscosity, stiffer walls (measured: 0.37 % and +0.9 %)."""
    run_gsph("-gsph_case", "hydrostatic", "-ts_max_time", "0.5", "-gsph_shape", "shepard",
             "-gsph_wall_nodes", "none", "-gsph_wall_friction", "3000", "-gsph_scheme", "leapfrog",
             "-gsph_bulk_viscosity", "1", "-gsph_wall_strength", "2000",
             "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert s["max_speed"] < 0.01 * s["sqrt_gH"]
    assert abs(s["bottom_pressure"] - s["bottom_pressure_exact"]) < 0.02 * s["bottom_pressure_exact"]
    assert abs(s["pressure_gradient"] / s["pressure_gradient_exact"] - 1) < 0.02


def test_hydrostatic_tank_with_wall_friction_stays_bounded(tmp_path):
    """Regression guard, the paper's walls alone (-gsph_wall_nodes none):
    with the no-slip penalty the MLS tank runs 0.5 s,
    speeds stay below 10 % of sqrt(gH) (measured 6.7 %) and the bottom
    pressure within 10 % of rho g H (measured 2.9 % low)."""
    run_gsph("-gsph_case", "hydrostatic", "-ts_max_time", "0.5", "-gsph_wall_friction", "3000",
             "-gsph_wall_nodes", "none", "-gsph_scheme", "leapfrog", "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert s["max_speed"] < 0.1 * s["sqrt_gH"]
    assert abs(s["bottom_pressure"] - s["bottom_pressure_exact"]) < 0.1 * s["bottom_pressure_exact"]


@pytest.fixture(scope="module")
def dam_break(tmp_path_factory):
    d = tmp_path_factory.mktemp("db")
    proc = run_gsph("-gsph_case", "dam_break", "-gsph_dam_break_nx", "10",
                    "-gsph_mass", "lumped", "-ts_max_time", "0.06",
                    "-gsph_dam_break_output_every", "0.02", "-gsph_output_dir", d,
                    "-gsph_monitor_every", "0")
    return d, proc


def test_dam_break_runs_and_stays_in_the_tank(dam_break):
    d, proc = dam_break
    s = summary(d)
    for key in ("case", "dim", "n_fluid", "n_wall", "steps", "final_time", "wall_seconds",
                "particle_steps_per_second", "mass", "quadrature", "shape",
                "total_mass_initial", "total_mass_final", "mass_ksp_iterations_mean",
                "max_rss_mb", "a"):
        assert key in s, key
    assert s["case"] == "dam_break" and s["mass"] == "lumped" and s["a"] == 0.05715
    assert s["n_fluid"] == 200 and s["steps"] > 10
    assert abs(s["final_time"] - 0.06) < 1e-12
    assert s["wall_crossings"] == 0
    # (57): the row sums of the final evaluation carry the physical mass
    # (measured 0; the round-off of the sum allowed)
    assert abs(s["mass_drift"]) < 1e-15
    assert "step" in proc.stdout and "ETA" in proc.stdout     # progress line
    front = np.loadtxt(os.path.join(d, "front.csv"), delimiter=",", skiprows=1)
    with open(os.path.join(d, "front.csv")) as f:
        assert f.readline().strip() == "t,x_front,h_wall"
    assert front[-1, 1] > front[0, 1]                  # the front advanced
    assert os.path.getsize(os.path.join(d, "last_frame.png")) > 1000


def test_hdf5_layout_and_xdmf(dam_break):
    d, _ = dam_break
    files = sorted(f for f in os.listdir(d) if f.startswith("particles_") and f.endswith(".h5"))
    assert len(files) == 4                             # t = 0, 0.02, 0.04, 0.06
    times = []
    for name in files:
        with h5py.File(os.path.join(d, name), "r") as f:
            assert set(OUTPUT_FIELDS) <= set(f.keys())
            n = f["id"].shape[0]
            assert np.array_equal(f["id"][...], np.arange(n))   # ordered by id
            assert f["position"].shape == (n, 2) and f["velocity"].shape == (n, 2)
            assert set(np.unique(f["kind"][...])) == {0, 1}
            assert (f["mass"][...][f["kind"][...] == 0] > 0).all()
            times.append(f.attrs["time"])
            assert "step" in f.attrs and "dt" in f.attrs
    np.testing.assert_allclose(times, [0, 0.02, 0.04, 0.06], atol=1e-12)
    root = ET.parse(os.path.join(d, "particles.xdmf")).getroot()
    grids = root.find("Domain").find("Grid").findall("Grid")
    assert [float(g.find("Time").get("Value")) for g in grids] == pytest.approx(times)
    for g in grids:
        ref = g.find("Geometry").find("DataItem").text
        assert os.path.exists(os.path.join(d, ref.split(":")[0]))


def test_help_lists_every_option():
    from gsph import options
    import cases
    cases.declare_all()
    out = run_gsph("-help").stdout
    for name, opt in options.table().items():
        assert f"-{name} <" in out, name
        if opt.choices:
            assert "|".join(opt.choices) in out


# the general default scheme, the predictor-corrector (the drop's own is the leapfrog)
DROP20 = ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
          "-gsph_scheme", "pc", "-ts_max_steps", "20", "-gsph_png", "0", *QUIET)


def final_frame(d):
    with h5py.File(os.path.join(d, "particles_0001.h5"), "r") as f:
        assert f.attrs["step"] == 20
        return {k: f[k][...] for k in ("position", "velocity", "nodal_velocity", "density")}


@pytest.fixture(scope="module")
def drop_default(tmp_path_factory):
    """20 steps of the drop with the general defaults (MLS, RKPM weights,
    cubic spline, lumped mass, interpolated motion, predictor-corrector):
    what each variant must differ from (a later -gsph_scheme wins)."""
    d = tmp_path_factory.mktemp("drop_default")
    run_gsph(*DROP20, "-gsph_output_dir", d)
    s = summary(d)
    assert (s["shape"], s["weight"], s["kernel"], s["mass"], s["move"], s["scheme"]) == (
        "mls", "rkpm", "cubic", "lumped", "interpolated", "pc")
    return final_frame(d)


def differs_from(frame, ref):
    """The largest relative change of the interpolated velocity; every field
    finite.  Round-off cannot make it: the runs are deterministic, an option
    without effect gives exactly 0 (the smallest variant measured:
    -gsph_weight mls, 3.2e-8)."""
    for k, a in frame.items():
        assert a.shape == ref[k].shape and np.isfinite(a).all(), k
    return np.abs(frame["velocity"] - ref["velocity"]).max() / np.abs(ref["velocity"]).max()


@pytest.mark.parametrize("ts", [("-ts_type", "rk", "-ts_rk_type", "2b"),
                                ("-ts_type", "ssp"), ("-ts_type", "euler"),
                                ("-gsph_scheme", "leapfrog")])
def test_other_ts_types_run_the_drop(tmp_path, drop_default, ts):
    """Each TS steps the drop 20 steps to a state of its own (measured
    change of v^ against the default predictor-corrector: rk 2b 7.8e-6,
    ssp 1.2e-5, euler 4.6e-4, leapfrog 2.9e-4)."""
    run_gsph(*DROP20, "-gsph_mass", "lumped", "-gsph_output_dir", tmp_path, *ts)
    s = summary(tmp_path)
    assert s["steps"] == 20
    assert s["ts_type"] == (ts[1] if ts[0] == "-ts_type" else "python")
    assert s["scheme"] == (ts[1] if ts[0] == "-gsph_scheme" else "pc")
    assert differs_from(final_frame(tmp_path), drop_default) > 1e-6


def test_consistent_mass_run_uses_ksp(tmp_path):
    run_gsph("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-gsph_mass", "consistent",
             "-ts_max_steps", "5", "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert s["mass"] == "consistent" and s["mass_ksp_iterations_mean"] == 1
    assert s["mass_solver"] == "polynomial"     # the default: one preonly solve
    run_gsph("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-gsph_mass", "consistent",
             "-gsph_mass_solver", "auto", "-ts_max_steps", "5", "-gsph_output_dir",
             tmp_path / "auto", "-gsph_png", "0", *QUIET)
    s = summary(tmp_path / "auto")
    assert s["mass_solver"] == "factored" and s["mass_ksp_iterations_mean"] > 0


@pytest.mark.parametrize("solver, used", [("polynomial", "polynomial"), ("iterated", "iterated"),
                                          ("auto", "assembled")])
def test_consistent_mass_where_quadrature_is_not_nodal(tmp_path, solver, used):
    """Background cells: N is rectangular (quadrature points x nodes); the
    polynomial and iterated solves apply it, auto takes the assembled M."""
    run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.2",
             "-gsph_mass", "consistent", "-gsph_kernel", "wendland2", "-gsph_mass_solver",
             solver, "-gsph_quadrature", "background", "-ts_max_steps", "3",
             "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert s["mass_solver"] == used and s["mass_ksp_iterations_mean"] > 0


def test_dam_break_full_run_never_crosses_a_wall(tmp_path):
    """Shepard functions, coarse, to the end: the front reaches the far wall
    and no particle ever leaves the tank."""
    run_gsph("-gsph_case", "dam_break", "-gsph_dam_break_nx", "10", "-gsph_shape", "shepard",
             "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert abs(s["final_time"] - 0.3) < 1e-12
    assert s["wall_crossings"] == 0
    assert s["x_front_final"] > 0.9 * s["tank_length"]


def test_dam_break_defaults_at_half_resolution_run_to_the_end(tmp_path):
    """Linear MLS at nx 10 (5 particles per support width) with the case's
    leapfrog at CFL 0.5: to the end, the front at the far wall.  With the
    predictor-corrector at CFL 0.125 it stopped at t = 0.128 s at the foot
    of the left wall (a strict xfail here until 2026-12-15)."""
    run_gsph("-gsph_case", "dam_break", "-gsph_dam_break_nx", "10",
             "-gsph_output_dir", tmp_path, "-gsph_png", "0", *QUIET)
    s = summary(tmp_path)
    assert s["scheme"] == "leapfrog" and s["shape"] == "mls"
    assert abs(s["final_time"] - 0.3) < 1e-12
    assert s["wall_crossings"] == 0
    assert s["x_front_final"] > 0.9 * s["tank_length"]


def test_misspelled_option_is_reported(tmp_path):
    proc = run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.2",
                    "-gsph_mas", "consistent", "-ts_max_steps", "2", "-gsph_output_dir", tmp_path,
                    "-gsph_png", "0", *QUIET)
    # reported at the start and again at the end of the run
    assert proc.stderr.count("unknown option -gsph_mas (ignored); did you mean -gsph_mass?") == 2
    assert summary(tmp_path)["mass"] == "lumped"       # the misspelling changed nothing


# each variant: its options, what summary.json names (where it does) and
# the measured change of v^ after 20 steps against the default run
VARIANTS = [
    (("-gsph_move", "xsph"), {"move": "xsph"}, 2.0e-4),
    (("-gsph_move", "nodal"), {"move": "nodal"}, 8.8e-6),
    (("-gsph_shape", "sph", "-gsph_init_solve", "0", "-gsph_mass", "physical"),
     {"shape": "sph", "mass": "physical"}, 0.45),
    (("-gsph_shape", "shepard"), {"shape": "shepard"}, 0.015),
    (("-gsph_kernel", "cubic_tensor"), {"kernel": "cubic_tensor"}, 7.4e-5),
    (("-gsph_weight", "mls"), {"weight": "mls"}, 3.2e-8),
    (("-gsph_bulk_viscosity", "0.5"), {}, 1.4e-3),      # not in summary.json
]


@pytest.mark.parametrize("args, named, measured", VARIANTS,
                         ids=[" ".join(a) for a, _, _ in VARIANTS])
def test_method_variants_run(tmp_path, drop_default, args, named, measured):
    """Each option takes effect: summary.json names it and the state after
    20 steps differs from the default run's (checked at a tenth of the
    measured change)."""
    run_gsph(*DROP20, "-gsph_output_dir", tmp_path, *args)
    s = summary(tmp_path)
    assert s["steps"] == 20
    for k, v in named.items():
        assert s[k] == v, k
    assert differs_from(final_frame(tmp_path), drop_default) > 0.1 * measured


def test_setup_failure_is_reported(tmp_path):
    # SPH functions on a lattice: N_j(x_i) is near-singular, (99) cannot converge
    proc = run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
                    "-gsph_shape", "sph", "-init_ksp_max_it", "5", "-gsph_output_dir", tmp_path,
                    *QUIET, check=False)
    assert proc.returncode == 3
    assert "initial velocity solve (99) did not converge" in proc.stderr
    assert "-gsph_init_solve 0" in proc.stderr and "Traceback" not in proc.stderr


def test_front_csv_matches_the_frames(dam_break):
    """front.csv's x_front at each output time is the largest fluid x of
    that frame."""
    d, _ = dam_break
    front = np.loadtxt(os.path.join(d, "front.csv"), delimiter=",", skiprows=1)
    for name in sorted(f for f in os.listdir(d) if f.startswith("particles_")):
        with h5py.File(os.path.join(d, name), "r") as f:
            t = f.attrs["time"]
            fluid = f["kind"][...] == 0
            xmax = f["position"][...][fluid, 0].max()
        row = np.argmin(np.abs(front[:, 0] - t))
        assert abs(front[row, 0] - t) < 1e-12
        assert front[row, 1] == pytest.approx(xmax, rel=1e-12)


def test_output_every_option_and_log_view(tmp_path):
    proc = run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.2",
                    "-gsph_output_every", "0.002", "-ts_max_time", "0.006",
                    "-gsph_output_dir", tmp_path, "-gsph_png", "0", "-log_view", *QUIET)
    frames = sorted(f for f in os.listdir(tmp_path) if f.startswith("particles_"))
    times = [h5py.File(os.path.join(tmp_path, f), "r").attrs["time"] for f in frames]
    np.testing.assert_allclose(times, [0.0, 0.002, 0.004, 0.006], atol=1e-12)
    for event in ("gsph.neighbors", "gsph.shape", "gsph.nodal", "gsph.rates",
                  "gsph.output", "gsph.timestepping"):
        assert event in proc.stdout, event
    # the three passes timed apart; the same frames to round-off
    sep = tmp_path / "separate"
    proc = run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.2",
                    "-gsph_output_every", "0.002", "-ts_max_time", "0.006",
                    "-gsph_output_dir", sep, "-gsph_png", "0", "-log_view",
                    "-gsph_fused", "0", *QUIET)
    for event in ("gsph.shape", "gsph.forces", "gsph.rates"):
        assert event in proc.stdout, event
    assert "gsph.nodal" not in proc.stdout
    for name in frames:
        with h5py.File(os.path.join(tmp_path, name)) as a, h5py.File(sep / name) as b:
            for key in ("position", "nodal_velocity", "velocity", "density"):
                np.testing.assert_allclose(a[key][...], b[key][...], rtol=0,
                                           atol=1e-12 * np.abs(b[key][...]).max())


def test_library_run_without_destroy_exits_cleanly(tmp_path):
    """A script that runs a case through the library and never calls
    ``destroy()`` exits with status 0: the simulations still alive are
    destroyed before PETSc's finalize (a TS alive at finalize crashed the
    interpreter with SEGV)."""
    script = tmp_path / "run.py"
    (tmp_path / "out").mkdir()
    script.write_text(
        "import sys\n"
        f"sys.path[:0] = [{os.path.join(ROOT, 'tests')!r}, {ROOT!r}]\n"
        "import petsc4py; petsc4py.init(sys.argv[:1])\n"
        "from petsc4py import PETSc\n"
        "from conftest import make_sim\n"
        "PETSc.Options().setValue('ts_max_steps', '2')\n"
        f"sim = make_sim('dam_break', output_dir={str(tmp_path / 'out')!r}, "
        "gsph_dam_break_nx=6, gsph_monitor_every=-1, gsph_png=0)\n"
        "print('steps', sim.run()['steps'])\n")
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "steps 2" in proc.stdout
    assert "SEGV" not in proc.stderr and "MPI_ABORT" not in proc.stderr
