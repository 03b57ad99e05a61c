"""No input ends in a traceback or a hang: every declared range refuses
the values outside it (exit status 2, one line naming the option, the
value and the range); an unknown PETSc type (-mass_ksp_type, -ts_type...)
is refused before anything is built, a bad PETSc value that only
setFromOptions finds ends with exit 2 naming the option; a restart file
with a non-finite value, fields of different lengths, an unknown kind, a
duplicated id or the wrong dimension is refused naming the field and the
particle, on one rank and on two; an exception on one rank of two, or
bad input given to one rank alone, ends every rank with one line naming
the rank and the cause."""
import math
import shutil

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

import cases
from conftest import run_driver_in_process, run_gsph, run_mpi
from gsph import options

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
TINY = ("-gsph_case", "hydrostatic", "-gsph_hydrostatic_ny", "6", "-ts_max_steps", "2")


def refused(args, capfd, tmp_path):
    """The driver in-process on ``args``: its one error line (exit 2, no
    traceback, the output directory not created)."""
    out = tmp_path / "new"
    code, err = run_driver_in_process([*args, "-gsph_output_dir", str(out), *QUIET], capfd)
    lines = [ln for ln in err.splitlines() if ln.startswith("gsph: error")]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert not out.exists()
    return lines[0]


# ------------------------------------------------------ declared ranges
def ranged():
    cases.declare_all()
    return [o for o in options.table().values() if o.low is not None or o.high is not None]


def test_the_ranges_are_declared():
    names = {o.name for o in ranged()}
    assert {"gsph_hdx", "gsph_lumped_min", "gsph_shift_surface", "gsph_xsph_eps",
            "gsph_mpi_imbalance"} <= names


@pytest.mark.parametrize("opt", ranged(), ids=lambda o: o.name)
def test_a_value_outside_the_declared_range_is_refused(opt, capfd, tmp_path):
    outside = ([opt.low - 0.25 * max(abs(opt.low), 1.0)] if opt.low is not None else []) + \
              ([opt.high + 0.25 * max(abs(opt.high), 1.0)] if opt.high is not None else [])
    for v in outside:
        if (opt.positive and v <= 0) or (opt.nonnegative and v < 0):
            continue            # the sign's own message (tests/test_errors.py)
        v = opt.type(v)
        line = refused(("-" + opt.name, repr(v)), capfd, tmp_path)
        assert f"-{opt.name} {v!r}: must be in {options.range_text(opt)}" in line, line
    assert not options.in_range(opt, outside[0])


def test_the_range_bounds_are_valid():
    """The bounds and the defaults themselves pass (a range must not refuse
    the default or the boundary value)."""
    db = PETSc.Options()
    for opt in ranged():
        for v in (opt.low, opt.high, opt.default):
            if v is None or (opt.positive and v <= 0):
                continue
            db.setValue(opt.name, repr(float(v)) if opt.type is float else str(v))
            try:
                assert options.get(opt.name) == v
            finally:
                db.delValue(opt.name)


@pytest.mark.parametrize("args, needle", [
    (("-gsph_case", "hydrostatic", "-gsph_hdx", "0.5"),
     "-gsph_hdx 0.5: must be in [1, 4] (below 1 the support 2h"),
    (("-gsph_dam_break_height", "0"), "-gsph_dam_break_height 0.0: must be > 0"),
    (("-gsph_dam_break_tank_length", "-1"), "-gsph_dam_break_tank_length -1.0: must be > 0"),
    (("-gsph_dam_break_height", "inf"), "-gsph_dam_break_height inf: must be a finite number"),
    (("-gsph_lumped_min", "1.5"), "-gsph_lumped_min 1.5: must be in [0, 1]"),
    (("-ts_max_time", "nan"), "-ts_max_time 'nan': must be a finite number"),
    (("-ts_max_time", "inf"), "-ts_max_time 'inf': must be a finite number"),
    # derived scalars: c0^2 overflows, or the Tait constant underflows to 0
    (("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_c0", "1e300"),
     "sound speed c0 1e+300 m/s (-gsph_c0 or the case's c0), rho0 1 kg/m^3"),
    (("-gsph_c0", "1e-300"), "the Tait constant rho0 c0^2/gamma is 0; valid: finite and > 0"),
    # a billion iterations per mass solve: a hang in all but name
    (("-gsph_mass", "consistent", "-gsph_mass_iterations", "1000000000"),
     "-gsph_mass_iterations 1000000000: must be in (0, 100] (the time step"),
    # another case's parameter: a bad value is bad input all the same
    (("-gsph_case", "hydrostatic", "-gsph_dam_break_3d_width", "nan"),
     "-gsph_dam_break_3d_width nan: must be a finite number"),
], ids=lambda a: " ".join(a) if isinstance(a, tuple) else "")
def test_meaningless_values_are_refused(args, needle, capfd, tmp_path):
    assert needle in refused(args, capfd, tmp_path)


# ----------------------------------------------------- PETSc's options
@pytest.mark.parametrize("args, needle", [
    (("-gsph_mass", "consistent", "-mass_ksp_type", "foo"),
     "-mass_ksp_type 'foo': not a KSP type of this PETSc; valid: bcgs"),
    (("-mass_pc_type", "bar"), "-mass_pc_type 'bar': not a PC type of this PETSc; valid: "),
    (("-init_ksp_type", "nope"), "-init_ksp_type 'nope': not a KSP type"),
    (("-gsph_mass", "consistent", "-mass_sub_pc_type", "nope"), "-mass_sub_pc_type 'nope'"),
    (("-ts_type", "foo"), "-ts_type 'foo': not a TS type of this PETSc; valid: "),
    (("-ts_type", "rk", "-ts_rk_type", "9z"),
     "-ts_rk_type '9z': not valid in this PETSc: Unknown option 9z for -ts_rk_type. "
     "Available options:"),
    (("-ts_type", "ssp", "-ts_ssp_type", "zz"), "-ts_ssp_type 'zz': not valid in this PETSc"),
    (("-ts_adapt_type", "qq"), "-ts_adapt_type 'qq'"),
    # found by setFromOptions, the option named from the value PETSc quotes
    # (the iterated solve's Richardson reads tolerances; the polynomial's
    # preonly KSP reads none, so there the option is only reported unused)
    (("-gsph_mass", "consistent", "-gsph_mass_solver", "iterated", "-mass_ksp_rtol", "abc"),
     "a solver option: -mass_ksp_rtol 'abc': PETSc error 63"),
], ids=lambda a: " ".join(a) if isinstance(a, tuple) else "")
def test_bad_petsc_options_are_refused(args, needle, capfd, tmp_path):
    line = refused((*TINY, *args), capfd, tmp_path)
    assert needle in line, line
    if "valid: " in needle:         # the list is this PETSc's
        offered = line.split("valid: ")[1].split(", ")
        assert {"gmres", "jacobi", "rk"} & set(offered), offered


def test_valid_petsc_types_run(capfd, tmp_path):
    code, err = run_driver_in_process([*TINY, "-ts_type", "ssp", "-ts_ssp_type", "rks3",
                                       "-init_ksp_type", "gmres", "-gsph_output_dir",
                                       str(tmp_path / "o"), *QUIET], capfd)
    assert code == 0, err


def test_bad_petsc_type_is_a_clean_exit_of_the_process(tmp_path):
    """The reported input as a process: exit 2 and one line, no PETSc
    error stack, no segmentation fault."""
    p = run_gsph("-gsph_mass", "consistent", "-mass_ksp_type", "foo", *TINY[2:],
                 "-gsph_output_dir", tmp_path / "o", *QUIET, check=False)
    assert p.returncode == 2, p.stderr
    assert p.stderr.splitlines()[0].startswith("gsph: error: -mass_ksp_type 'foo'")
    assert "PETSC ERROR" not in p.stderr and "Traceback" not in p.stderr


# ------------------------------------------------------- restart files
@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    """A dam-break frame a few steps in (nx 6)."""
    d = tmp_path_factory.mktemp("frame")
    run_gsph("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-ts_max_steps", "4",
             "-gsph_output_every", "1e-4", "-gsph_output_dir", d, *QUIET)
    return sorted(d.glob("particles_*.h5"))[-1]


def _set(f, name, row, value):
    a = f[name][...]
    a[row] = value
    f[name][...] = a


def _replace(f, name, a):
    del f[name]
    f[name] = a


def _fluid_row(f, k=3):
    return int(np.flatnonzero(f["kind"][...] == 0)[k])


PLANTS = {
    "density_nan": (lambda f: _set(f, "density", _fluid_row(f), np.nan),
                    "density of particle id {id} (row {row} of the file) is not finite (nan)"),
    "position_inf": (lambda f: _set(f, "position", _fluid_row(f), [0.01, np.inf]),
                     "position of particle id {id} (row {row} of the file) is not finite "
                     "(0.01, inf)"),
    "wall_velocity_nan": (lambda f: _set(f, "nodal_velocity", int(np.flatnonzero(
        f["kind"][...] == 1)[0]), np.nan), "nodal_velocity of particle id"),
    "mass_negative": (lambda f: _set(f, "mass", _fluid_row(f), -1e-3),
                      "mass of fluid particle id {id} (row {row} of the file) is -0.001; "
                      "valid: > 0"),
    "short_field": (lambda f: _replace(f, "density", f["density"][:-1]),
                    "field 'density' has {nm1} rows, 'id' has {n}"),
    "unknown_kind": (lambda f: _set(f, "kind", _fluid_row(f), 7),
                     "particle id {id} (row {row} of the file) has the unknown kind 7; "
                     "valid: 0 fluid, 1 wall, 2 boundary node"),
    "duplicate_id": (lambda f: _set(f, "id", _fluid_row(f), f["id"][_fluid_row(f, 0)]),
                     "appears twice"),
    "dimension": (lambda f: f.attrs.__setitem__("dim", 3), "in a file of dimension 3"),
    "history_nan": (lambda f: _set(f, "restart/acceleration", 5, np.nan),
                    "restart/acceleration of fluid particle id"),
    "time_nan": (lambda f: f.attrs.__setitem__("time", np.nan), "is not a finite"),
}


def planted(frame, tmp_path, name):
    path = tmp_path / f"{name}.h5"
    shutil.copy(frame, path)
    with h5py.File(path, "r+") as f:
        row = _fluid_row(f)
        subst = {"id": int(f["id"][row]), "row": row, "n": len(f["id"]),
                 "nm1": len(f["id"]) - 1}
        PLANTS[name][0](f)
    return str(path), PLANTS[name][1].format(**subst)


@pytest.mark.parametrize("name", list(PLANTS))
def test_bad_restart_file_is_refused_before_anything_runs(frame, tmp_path, name, capfd):
    path, needle = planted(frame, tmp_path, name)
    line = refused(("-gsph_restart", path, "-ts_max_steps", "8"), capfd, tmp_path)
    assert f"-gsph_restart '{path}': " in line and needle in line, line


def test_the_frame_itself_restarts(frame, tmp_path, capfd):
    """The checks pass a sound file (the planted faults are what fails)."""
    path = tmp_path / "sound.h5"
    shutil.copy(frame, path)
    code, err = run_driver_in_process(["-gsph_restart", str(path), "-ts_max_steps", "6",
                                       "-gsph_output_dir", str(tmp_path / "o"), *QUIET],
                                      capfd)
    assert code == 0, err


def test_nan_in_a_case_record_is_no_fault(tmp_path, capfd):
    """The cavity records NaN as its energy rate before a whole window: its
    frames restart (only the particles and the integrator must be finite)."""
    d = tmp_path / "cavity"
    run_gsph("-gsph_case", "cavity", "-gsph_cavity_nx", "8", "-ts_max_steps", "3",
             "-gsph_output_every", "1e-4", "-gsph_output_dir", d, *QUIET)
    path = sorted(d.glob("particles_*.h5"))[-1]
    with h5py.File(path, "r") as f:
        assert np.isnan(f["restart/case/energy"][...]).any()
    code, err = run_driver_in_process(["-gsph_restart", str(path), "-ts_max_steps", "5",
                                       *QUIET], capfd)
    assert code == 0, err


def test_bad_restart_file_on_two_ranks(frame, tmp_path):
    """Every rank reads the file and refuses it alike: exit 2, the one line,
    no rank left waiting (the timeout guards against a hang)."""
    path, needle = planted(frame, tmp_path, "density_nan")
    p = run_mpi(2, "-gsph_restart", path, "-ts_max_steps", "8", "-gsph_output_dir",
                tmp_path / "o", *QUIET, check=False, timeout=30)
    assert p.returncode == 2 and needle in p.stderr, p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "o").exists()
    # both ranks failed alike: a clean exit, no rank ended the others
    assert "MPI_ABORT" not in p.stderr and "went on" not in p.stderr


# ------------------------------------------------------ a rank's failure
@pytest.mark.parametrize("rank", [0, 1])
def test_an_exception_on_one_rank_ends_every_rank(tmp_path, rank):
    """-gsph_fault_rank raises inside that rank's first evaluation while the
    other goes on into a collective: after solvers/ending.py's grace the
    failing rank ends both by MPI_Abort (the timeout guards against the
    hang), one line names the rank and the cause."""
    p = run_mpi(2, *TINY, "-gsph_fault_rank", str(rank), "-gsph_output_dir",
                tmp_path / "o", *QUIET, check=False, timeout=30)
    assert p.returncode == 3, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if "internal error" in ln]
    assert len(lines) == 1 and lines[0].startswith(
        f"gsph: rank {rank} of 2: internal error: RuntimeError: planted fault on rank "
        f"{rank} (-gsph_fault_rank) (at evaluation.py:"), p.stderr
    assert f"gsph: rank {rank} of 2: the other ranks went on; ending every rank" in p.stderr
    assert "Traceback" not in p.stderr


def test_bad_input_on_one_rank_alone_ends_every_rank(tmp_path):
    """Two ranks started with different options (mpiexec's colon form):
    rank 1 refuses -gsph_hdx 0.5 while rank 0 goes on to the set-up's
    barrier; rank 1 names itself and the cause and ends both, exit 2."""
    import subprocess

    from conftest import GSPH, ROOT, clean_env
    common = [*TINY, "-gsph_output_dir", str(tmp_path / "o"), *QUIET]
    p = subprocess.run(["mpiexec", "-n", "1", GSPH, *common, ":", "-n", "1", GSPH, *common,
                        "-gsph_hdx", "0.5"], capture_output=True, text=True, timeout=30,
                       cwd=ROOT, env=clean_env(NUMBA_NUM_THREADS="1",
                                               OMPI_MCA_mpi_yield_when_idle="1"))
    assert p.returncode == 2, p.stderr
    assert "gsph: rank 1 of 2: error: -gsph_hdx 0.5: must be in [1, 4]" in p.stderr, p.stderr
    assert "gsph: rank 1 of 2: the other ranks went on; ending every rank" in p.stderr
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize("traceback", [False, True])
def test_an_exception_is_one_line_and_exit_3(tmp_path, capfd, traceback):
    code, err = run_driver_in_process([*TINY, "-gsph_fault_rank", "0", "-gsph_traceback",
                                       str(int(traceback)), "-gsph_output_dir",
                                       str(tmp_path / "o"), *QUIET], capfd)
    assert code == 3
    assert "gsph: rank 0 of 1: internal error: RuntimeError: planted fault" in err, err
    assert ("Traceback" in err) == traceback


def test_nan_and_inf_of_every_number_option_are_refused():
    """Every declared number option refuses nan and inf (read directly)."""
    cases.declare_all()
    db = PETSc.Options()
    for opt in options.table().values():
        if opt.type not in (int, float):
            continue
        for raw in ("nan", "inf", "-inf"):
            db.setValue(opt.name, raw)
            try:
                with pytest.raises(options.OptionError, match=f"-{opt.name} "):
                    options.get(opt.name)
            finally:
                db.delValue(opt.name)
    assert math.isfinite(options.get("gsph_hdx"))


def test_a_write_failure_loses_nothing(tmp_path, capfd, monkeypatch):
    """The disk fills at the third frame (an OSError from the writer): one
    line and exit 3; the frames before it are readable, and the restart
    from the last of them ends where the uninterrupted run does."""
    import errno

    import h5py
    import numpy as np

    from conftest import run_driver_in_process, warm_kernels
    from gsph import output

    common = ["-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-ts_max_time", "0.06",
              "-gsph_output_every", "0.02", "-gsph_monitor_every", "-1", "-gsph_png", "0"]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    warm_kernels(tmp_path / "warm", *common)
    code, err = run_driver_in_process([*common, "-gsph_output_dir", str(whole)], capfd)
    assert code == 0, err
    real, calls = output.write_particles, []

    def full_disk(path, *a, **k):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, "No space left on device", path)
        return real(path, *a, **k)

    monkeypatch.setattr(output, "write_particles", full_disk)
    code, err = run_driver_in_process([*common, "-gsph_output_dir", str(cut)], capfd)
    monkeypatch.setattr(output, "write_particles", real)
    lines = [ln for ln in err.splitlines() if ln.startswith("gsph:")]
    assert code == 3 and "Traceback" not in err and len(lines) == 1, err
    assert "No space left on device" in lines[0] and "particles_0001.h5" in lines[0]
    for name in ("particles_0000.h5", "particles_0001.h5"):
        with h5py.File(cut / name) as f:
            assert f["density"].shape[0] > 0
    assert not (cut / "particles_0002.h5").exists()
    code, err = run_driver_in_process(["-gsph_restart", str(cut / "particles_0001.h5"),
                                       "-gsph_monitor_every", "-1", "-gsph_png", "0"], capfd)
    assert code == 0, err
    with h5py.File(whole / "particles_0003.h5") as a, h5py.File(cut / "particles_0003.h5") as b:
        for key in ("position", "nodal_velocity", "density"):
            np.testing.assert_array_equal(a[key][()], b[key][()])
