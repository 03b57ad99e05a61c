"""Bad input gets one clear line and exit status 2 with nothing written;
a diverging run stops with exit status 3, names the step, time, cause and
worst particles, and writes failed_<step>.h5 next to intact outputs; a
particle planted behind a wall is counted, one outside the domain stops
the run."""
import contextlib
import hashlib
import json
import os
import shutil

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

import cases
from conftest import make_sim, run_driver_in_process, run_gsph
from gsph import options
from gsph.options import OptionError
from solvers import limits

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
# on the predictor-corrector, whose divergence at a fixed step the tests know
DROP = ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1", "-gsph_scheme", "pc")


@pytest.fixture(scope="module")
def previous_run(tmp_path_factory):
    """A finished dam-break run whose files the bad inputs must not touch."""
    d = tmp_path_factory.mktemp("previous")
    run_gsph("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-ts_max_steps", "5",
             "-gsph_output_dir", d, *QUIET)
    return d


def snapshot(d):
    out = {}
    for root, _, files in os.walk(d):
        for f in files:
            p = os.path.join(root, f)
            out[p] = (hashlib.sha256(open(p, "rb").read()).hexdigest(), os.stat(p).st_mtime_ns)
    return out


# (arguments, text the one-line message must contain); "{prev}" is a finished
# run's directory, "{new}" a fresh directory, "{file}" a regular file
BAD = [
    (("-gsph_mass", "diagonal"), "-gsph_mass 'diagonal': unknown value; valid choices: "
                                 "consistent, lumped, physical"),
    (("-gsph_case", "nope"), "-gsph_case 'nope': unknown value; valid choices: dam_break"),
    (("-gsph_quadrature", "gauss"), "-gsph_quadrature 'gauss': unknown value; valid choices: nodal"),
    (("-gsph_kernel", "gaussian"), "-gsph_kernel 'gaussian': unknown value; valid choices: cubic"),
    (("-gsph_shape", "rbf"), "-gsph_shape 'rbf': unknown value; valid choices: sph, shepard, mls"),
    (("-gsph_move", "euler"), "-gsph_move 'euler': unknown value"),
    (("-gsph_scheme", "rk4"), "-gsph_scheme 'rk4': unknown value; valid choices: pc, leapfrog"),
    (("-gsph_mass_solver", "lu"), "-gsph_mass_solver 'lu': unknown value; valid choices: "
                                  "polynomial, iterated, auto, factored, "
                                  "assembled"),
    (("-gsph_mass", "consistent", "-gsph_mass_solver", "factored", "-gsph_quadrature",
      "background"), "-gsph_mass_solver factored: needs -gsph_quadrature nodal"),
    (("-gsph_mass", "consistent", "-gsph_mass_solver", "factored", "-mass_pc_type", "icc"),
     "-mass_pc_type icc: the factored mass solve works with the shape matrix N"),
    (("-gsph_mass", "consistent", "-mass_pc_type", "icc"),
     "-mass_pc_type icc: the polynomial consistent mass is its own preconditioner"),
    (("-gsph_mass", "consistent", "-gsph_mass_solver", "iterated", "-mass_pc_type", "icc"),
     "-mass_pc_type icc: the iterated consistent mass is preconditioned by the row sums"),
    (("-gsph_mass_iterations", "0"), "-gsph_mass_iterations 0: must be > 0"),
    (("-gsph_hdx", "-1"), "-gsph_hdx -1.0: must be > 0"),
    (("-gsph_hdx", "0"), "-gsph_hdx 0.0: must be > 0"),
    (("-gsph_resolution", "abc"), "-gsph_resolution 'abc': expected a float"),
    (("-gsph_resolution", "0"), "-gsph_resolution 0.0: must be > 0"),
    (("-gsph_resolution", "0.01"), "-gsph_dam_break_nx x -gsph_resolution gives 0 particles"),
    (("-gsph_dam_break_a", "-0.1"), "-gsph_dam_break_a -0.1: must be > 0"),
    (("-gsph_dam_break_tank_length", "0.01"), "must hold the 0.05715 x 0.1143 m column"),
    (("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "5"),
     "no particle inside the drop"),
    (("-gsph_cfl", "0"), "-gsph_cfl 0.0: must be > 0"),
    (("-gsph_mls_cond_max", "nan"), "-gsph_mls_cond_max nan: must be a finite number"),
    (("-gsph_png", "maybe"), "-gsph_png 'maybe': expected a bool"),
    (("-gsph_checkpoint_every", "-1"), "-gsph_checkpoint_every -1.0: must be >= 0"),
    (("-gsph_dt_min", "-1"), "-gsph_dt_min -1.0: must be > 0"),
    (("-gsph_wall_strength", "strong"), "-gsph_wall_strength 'strong': expected a float"),
    (("-ts_max_time", "0"), "-ts_max_time '0': the final time must be after the start"),
    (("-ts_max_time", "-1"), "-ts_max_time '-1': the final time must be after the start"),
    (("-ts_max_steps", "0"), "-ts_max_steps '0': must be larger than 0"),
    (("-gsph_output_dir", "{file}/sub"), "-gsph_output_dir"),
    (("-gsph_restart", "{new}/missing.h5"), "-gsph_restart '{new}/missing.h5': no such file"),
    (("-gsph_restart", "{file}"), "not a gsph output file (not HDF5)"),
    (("-gsph_restart", "{foreign}"), "not a gsph output file (no format attribute"),
    (("-gsph_restart", "{prev}"), "is a directory"),
    (("-gsph_restart", "{prev}/particles_0001.h5", "-gsph_case", "hydrostatic"),
     "belongs to case 'dam_break', not to -gsph_case 'hydrostatic'"),
    (("-gsph_restart", "{prev}/particles_0001.h5", "-gsph_dam_break_nx", "8"),
     "holds 72 fluid particles but the case set-up has 128"),
    (("-gsph_restart", "{prev}/particles_0001.h5", "-ts_max_time", "1e-6"),
     "the final time must be after the restart time"),
    (("-gsph_restart", "{prev}/particles_0001.h5"), "-ts_max_steps '5': must be larger "
                                                    "than the restart step 5"),
    (("-gsph_output_every", "0"), "-gsph_output_every 0.0: must be > 0"),
    (("-gsph_output_every", "-0.5"), "-gsph_output_every -0.5: must be > 0"),
    (("-gsph_dam_break_nx", "100000"), "-gsph_dam_break_nx 100000: 20011200026 particles "
                                       "need an estimated"),
    (("-gsph_resolution", "5000"), "-gsph_resolution 5000: 20011200026 particles"),
    (("-gsph_cfl", "5", "-gsph_scheme", "pc"), "-gsph_cfl 5: above the stability limit 0.4 "
                                               "of -gsph_scheme pc; valid: 0 < C <= 0.4"),
    (("-gsph_cfl", "5"), "-gsph_cfl 5: above the stability limit 2 of -gsph_scheme leapfrog"),
    (("-gsph_cfl", "5", "-gsph_scheme", "leapfrog"), "-gsph_cfl 5: above the stability "
                                                     "limit 2 of -gsph_scheme leapfrog"),
    (("-gsph_cfl", "5", "-ts_type", "rk"), "-gsph_cfl 5: above the stability limit 2 of "
                                           "-ts_type rk"),
]


@pytest.mark.parametrize("args, needle", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_one_clear_line(tmp_path, previous_run, args, needle, capfd):
    new = tmp_path / "new"
    new.mkdir()
    (new / "keep.txt").write_text("x")
    regular = tmp_path / "regular.txt"
    regular.write_text("not hdf5")
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["data"] = np.arange(3)
    subst = {"prev": str(previous_run), "new": str(new), "file": str(regular),
             "foreign": str(foreign)}
    args = [a.format(**subst) for a in args]
    needle = needle.format(**subst)
    before = snapshot(previous_run), snapshot(new), snapshot(tmp_path)
    extra = [] if "-gsph_output_dir" in args else ["-gsph_output_dir", str(new)]
    code, stderr = run_driver_in_process([*args, *extra, "-gsph_monitor_every", "-1"],
                                         capfd)
    assert code == 2, stderr
    assert needle in stderr, stderr
    lines = [ln for ln in stderr.splitlines() if ln.startswith("gsph: error")]
    assert len(lines) == 1 and "Traceback" not in stderr
    assert (snapshot(previous_run), snapshot(new), snapshot(tmp_path)) == before


@pytest.mark.parametrize("args, needle", [BAD[0], BAD[12], BAD[-3]],
                         ids=lambda a: " ".join(a) if isinstance(a, tuple) else "")
def test_bad_input_exit_status_of_the_process(tmp_path, args, needle):
    """The same refusals as a separate process: exit status 2, one line."""
    new = tmp_path / "new"
    proc = run_gsph(*args, "-gsph_output_dir", new, "-gsph_monitor_every", "-1",
                    check=False)
    assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and not new.exists()


def _failed(d):
    return [f for f in os.listdir(d) if f.startswith("failed_")]


def test_time_step_ten_times_the_cfl_limit_stops_with_diagnostic(tmp_path):
    proc = run_gsph(*DROP, "-gsph_dt", "1e-4", "-gsph_output_dir", tmp_path, *QUIET,
                    check=False)
    assert proc.returncode == 3
    assert "run stopped at step" in proc.stderr and ", t = " in proc.stderr
    assert "particles (ids)" in proc.stderr and "Traceback" not in proc.stderr
    failed = _failed(tmp_path)
    assert len(failed) == 1
    with h5py.File(tmp_path / failed[0], "r") as f:
        assert "failed" in f.attrs and "position" in f and "restart" in f
    with h5py.File(tmp_path / "particles_0000.h5", "r") as f:
        assert f.attrs["time"] == 0.0 and np.isfinite(f["position"][...]).all()


def test_dt_min_stops_with_diagnostic(tmp_path):
    proc = run_gsph(*DROP, "-gsph_dt_min", "1", "-gsph_output_dir", tmp_path, *QUIET,
                    check=False)
    assert proc.returncode == 3
    assert "fell below -gsph_dt_min" in proc.stderr and "largest accelerations" in proc.stderr
    assert len(_failed(tmp_path)) == 1


def test_failed_mass_solve_stops_with_reason(tmp_path):
    proc = run_gsph(*DROP, "-gsph_mass", "consistent", "-gsph_mass_solver", "factored",
                    "-mass_ksp_max_it", "2",
                    "-gsph_output_dir", tmp_path, *QUIET, check=False)
    assert proc.returncode == 3
    assert "DIVERGED_MAX_IT" in proc.stderr and "run stopped at step " in proc.stderr
    assert len(_failed(tmp_path)) == 1


@pytest.mark.parametrize("spoil, cause, worst", [
    (lambda x, v, r: x.__setitem__((3, 0), np.nan), "non-finite position, velocity or density", 3),
    (lambda x, v, r: x.__setitem__((5, 1), 50.0), "particles outside the domain box", 5),
    (lambda x, v, r: r.__setitem__(7, 2.5), "density outside [0.5, 2] rho0", 7),
])
def test_check_state_names_cause_and_worst_particle(spoil, cause, worst):
    from gsph.simulation import SimulationDiverged
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.2)
    try:
        y = sim.Y.getArray()
        n = sim.n_fluid
        spoil(y[:2 * n].reshape(n, 2), y[2 * n:4 * n].reshape(n, 2), y[4 * n:])
        with pytest.raises(SimulationDiverged) as exc:
            sim.check_state(0.0)
        msg = str(exc.value)
        assert cause in msg
        assert msg.split("particles (ids) [")[1].startswith(f"{worst},")
    finally:
        sim.destroy()


def test_failed_run_keeps_outputs_and_restart_data(tmp_path):
    """The last good output of a diverging run stays readable and restartable:
    a copy of it continues with the adaptive step to the end, the run's own
    directory is left as it was."""
    out = tmp_path / "run"
    proc = run_gsph(*DROP, "-gsph_dt", "1e-4", "-gsph_elliptical_drop_output_every",
                    "0.0002", "-gsph_output_dir", out, *QUIET, check=False)
    assert proc.returncode == 3
    frames = sorted(p for p in os.listdir(out) if p.startswith("particles_"))
    with h5py.File(out / frames[-1], "r") as f:
        good_step, good_time = int(f.attrs["step"]), float(f.attrs["time"])
        assert np.isfinite(f["position"][...]).all() and "restart" in f
    assert good_step > 0
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = snapshot(out)
    # continue the last good state with the adaptive step: it runs
    run_gsph("-gsph_restart", copy / frames[-1], "-gsph_dt", "-1", "-ts_max_time",
             "0.001", *QUIET)
    s = json.loads((copy / "summary.json").read_text())
    assert s["restarted_from"] == str(copy / frames[-1])
    assert s["final_time"] == pytest.approx(0.001, abs=1e-12)
    assert s["steps"] > good_step and s["steps_this_run"] == s["steps"] - good_step
    last = sorted(p for p in os.listdir(copy) if p.startswith("particles_"))[-1]
    assert last > frames[-1]                       # it wrote on from the good frame
    with h5py.File(copy / last, "r") as f:
        assert f.attrs["time"] > good_time and np.isfinite(f["velocity"][...]).all()
    assert snapshot(out) == before                 # the failed run's files untouched


DAM = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-gsph_shape", "shepard",
       "-gsph_scheme", "pc", "-gsph_kernel", "cubic")


@pytest.fixture(scope="module")
def dam_frame(tmp_path_factory):
    """The last frame (step 5) of a dam break and its summary."""
    d = tmp_path_factory.mktemp("dam")
    run_gsph(*DAM, "-ts_max_steps", "5", "-gsph_output_dir", d, *QUIET)
    return d / "particles_0001.h5", json.loads((d / "summary.json").read_text())


def _planted(frame, tmp_path, x):
    """A copy of ``frame`` with one fluid particle moved to ``x`` at rest;
    (the copy, the particle's id)."""
    path = tmp_path / "planted.h5"
    shutil.copy(frame, path)
    with h5py.File(path, "r+") as f:
        row = int(np.flatnonzero(f["kind"][...].ravel() == 0)[17])
        for k, val in (("position", x), ("nodal_velocity", (0.0, 0.0))):
            a = f[k][...]
            a[row] = val
            f[k][...] = a
        return path, int(f["id"][row])


def test_planted_wall_crossing_is_counted(dam_frame, tmp_path, capfd):
    """One fluid particle put two spacings behind the left wall (beyond
    the wall force's reach, inside the domain box): the restarted run goes
    on and summary.json counts it, wall_crossings = 1 (fluid beyond a wall at
    any step, cases/dam_break.py; the unchanged frame's run: 0)."""
    frame, s0 = dam_frame
    assert s0["wall_crossings"] == 0 and s0["steps"] == 5
    dx = s0["dx"]
    path, _ = _planted(frame, tmp_path, (-2.0 * dx, 5.0 * dx))
    code, err = run_driver_in_process(["-gsph_restart", str(path), "-ts_max_steps", "10",
                                       "-gsph_output_dir", str(tmp_path / "out"), *QUIET],
                                      capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["steps"] == 10 and s["wall_crossings"] == 1


def test_planted_particle_outside_the_domain_stops_the_run(dam_frame, tmp_path, capfd):
    """One fluid particle put a tank length left of the tank (outside the
    domain box): exit status 3 at the first step, the message names the
    cause and that particle first, the failed state is written."""
    frame, s0 = dam_frame
    path, pid = _planted(frame, tmp_path, (-s0["tank_length"], 5.0 * s0["dx"]))
    out = tmp_path / "out"
    code, err = run_driver_in_process(["-gsph_restart", str(path), "-ts_max_steps", "10",
                                       "-gsph_output_dir", str(out), *QUIET], capfd)
    assert code == 3, err
    assert "gsph: run stopped at step 6, t = " in err
    assert "1 particles outside the domain box" in err
    assert f"farthest particles (ids) [{pid}," in err
    assert _failed(out) == ["failed_000006.h5"]


def test_documented_failure_is_only_the_documented_one():
    """The strict xfails expect DocumentedFailure: exit status 3 with the
    cause and a time in the window; a traceback, a refusal, another cause or
    another time is an AssertionError (a real failure); a finished run
    returns (the test's checks decide)."""
    from types import SimpleNamespace

    from conftest import DocumentedFailure, stopped_as_documented
    stop = ("gsph: case x\ngsph: run stopped at step 89, t = 0.000815248 s: density "
            "outside [0.5, 2] rho0 in 12 particles; worst particles (ids) [29]\n")
    cause = "density outside [0.5, 2] rho0"
    with pytest.raises(DocumentedFailure, match="step 89, t = 0.000815248 s"):
        stopped_as_documented(SimpleNamespace(returncode=3, stderr=stop), cause,
                              (0.0006, 0.0011))
    for rc, err, window in ((1, "Traceback (most recent call last):\n", (0.0006, 0.0011)),
                            (2, "gsph: error: -gsph_cfl 5: above the stability limit\n",
                             (0.0006, 0.0011)),
                            (3, stop.replace("density outside", "non-finite"), (0.0006, 0.0011)),
                            (3, stop, (0.001, 0.002)),
                            (1, stop, (0.0006, 0.0011))):
        with pytest.raises(AssertionError, match="not the documented failure"):
            stopped_as_documented(SimpleNamespace(returncode=rc, stderr=err), cause, window)
    assert stopped_as_documented(SimpleNamespace(returncode=0, stderr=""), cause,
                                 (0.0, 1.0)) is None


# ------------------------------------------------ refused before any output
@pytest.mark.parametrize("args, needle", [
    (("-gsph_output_every", "0"), "-gsph_output_every 0.0: must be > 0"),
    (("-gsph_dam_break_nx", "100000"), "of memory available (MemAvailable"),
    (("-gsph_cfl", "5"), "-gsph_cfl 5: above the stability limit"),
], ids=["output_every", "memory", "cfl"])
def test_refused_with_one_line_and_no_output_directory(tmp_path, args, needle):
    out = tmp_path / "out"
    proc = run_gsph(*args, "-gsph_output_dir", out, *QUIET, check=False)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("gsph: error: ") and needle in lines[0]
    assert not out.exists() and not proc.stdout.strip()


@contextlib.contextmanager
def given(**opts):
    """-gsph_* options in the database while the block runs."""
    db = PETSc.Options()
    for k, v in opts.items():
        db.setValue(k, str(v))
    try:
        yield db
    finally:
        for k in opts:
            db.delValue(k)


def general_options() -> dict:
    cases.declare_all()
    return options.read([k for k in options.table()
                         if not any(k.startswith(f"gsph_{c}_") for c in cases.CASES)])


def test_output_every_given_must_be_positive_not_given_is_the_cases():
    for bad in ("0", "-1"):
        with given(gsph_output_every=bad), pytest.raises(OptionError) as exc:
            options.get("gsph_output_every")
        assert str(exc.value) == f"-gsph_output_every {float(bad)!r}: must be > 0"
    assert options.get("gsph_output_every") == -1.0        # the case's interval
    with given(gsph_output_every="0.01"):
        assert options.get("gsph_output_every") == 0.01


@pytest.mark.parametrize("case", cases.CASES)
def test_particle_count_without_the_set_up(case):
    """Each case counts the particles of its set-up (fluid, walls, boundary
    nodes) from its options; the mould the most it holds, at the end."""
    for res in (1.0, 2.0):
        with given(gsph_case=case, gsph_resolution=res):
            opts = general_options()
            module = cases.load(case)
            n = module.particle_count(opts)
            s = module.setup(opts)
        built = len(s.fluid_position) + len(s.wall_position) + len(s.fixed_position)
        tol = 0.03
        if case == "mould_filling":      # the jet brings about 14280 by the end
            built += 14280 * res ** 2 - len(s.fluid_position)
            tol = 0.1
        if case == "jet_impact":         # and the sheets along the wall, once steady
            built += module.sheets(opts)
        assert abs(n - built) <= tol * built, (n, built)


def test_memory_estimate_refuses_before_allocating(monkeypatch):
    monkeypatch.setattr(limits, "mem_available", lambda: 8 * 1024 ** 3)
    with given(gsph_case="dam_break", gsph_dam_break_nx=100000):
        opts = general_options()
        n = cases.load("dam_break").particle_count(opts)
    nx = 100000      # fluid 2 nx^2, walls 48 nx + 1, four rows of nodes along 16 nx
    assert n == 2 * nx ** 2 + 48 * nx + 1 + 64 * nx + 25
    with pytest.raises(OptionError) as exc:
        limits.check_memory(n, opts, "-gsph_dam_break_nx 100000")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"-gsph_dam_break_nx 100000: {n} particles "
                                              f"need an estimated 37.3 TiB, more than the "
                                              f"8 GiB of memory available (MemAvailable")
    fit = (8 * 1024 ** 3 - limits.BASE_BYTES) / limits.BYTES_PER_PARTICLE
    assert f"at most about {fit:.3g} particles fit" in msg
    limits.check_memory(int(0.99 * fit), opts, "fits")     # below the estimate: runs
    consistent = dict(opts, mass="consistent", quadrature="stress_points")
    assert limits.bytes_per_particle(consistent) == 8 * limits.bytes_per_particle(opts)


@pytest.mark.parametrize("extra, limit, scheme", [
    ({}, limits.CFL_LIMITS["pc"], "-gsph_scheme pc"),
    ({"gsph_scheme": "leapfrog"}, limits.CFL_LIMITS["leapfrog"], "-gsph_scheme leapfrog"),
    ({"ts_type": "ssp"}, limits.CFL_GENERIC, "-ts_type ssp"),
])
def test_cfl_above_the_schemes_stability_limit(extra, limit, scheme):
    with given(**extra, gsph_cfl=limit) as db:
        limits.check_cfl(general_options(), db)          # the limit itself runs
    with given(**extra, gsph_cfl=1.01 * limit) as db, pytest.raises(OptionError) as exc:
        limits.check_cfl(general_options(), db)
    assert str(exc.value) == (f"-gsph_cfl {1.01 * limit:g}: above the stability limit "
                              f"{limit:g} of {scheme}; valid: 0 < C <= {limit:g}")
    with given(**extra) as db:
        limits.check_cfl(general_options(), db)          # the default 0.125


@pytest.mark.parametrize("scheme", ["pc", "leapfrog"])
def test_cfl_above_the_measured_stable_range_warns(scheme):
    """Between the stable range measured on every case and the refusal
    limit the run starts, with a warning naming the value and the range."""
    safe = limits.CFL_SAFE[scheme]
    with given(gsph_scheme=scheme, gsph_cfl=safe) as db:
        assert limits.cfl_warning(general_options(), db) is None
    with given(gsph_scheme=scheme, gsph_cfl=1.2 * safe) as db:
        limits.check_cfl(general_options(), db)                 # not refused
        msg = limits.cfl_warning(general_options(), db)
    assert msg.startswith(f"-gsph_cfl {1.2 * safe:g}: above {safe:g}, the largest value")
    assert f"-gsph_scheme {scheme}" in msg
    with given(ts_type="rk", gsph_cfl=1.0) as db:
        assert limits.cfl_warning(general_options(), db) is None   # only refused above 2
