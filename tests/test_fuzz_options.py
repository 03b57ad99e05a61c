"""Options drawn at random from the declaration table (gsph/options.py,
the cases' parameters included), a few PETSc ones beside them: each draw
runs two steps of a tiny case as a process, which must end with exit
status 0, 2 or 3, with no traceback, no internal error and no PETSc error
stack, within the timeout (a hang fails).  The generator is seeded and the
budget fixed, so a run draws the same options every time; the draws that
found faults are kept as regular cases below (:data:`FOUND`)."""
import random

import pytest

import cases
from conftest import run_gsph
from gsph import options

SEED = 34
DRAWS = 12          # the quick lane's budget
LONG_DRAWS = 120    # the long lane's (make test-long)
QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0", "-ts_max_steps", "2")
#: cheap cases at a tiny size (the size options are not drawn)
TINY = {"hydrostatic": ("-gsph_hydrostatic_ny", "6"),
        "dam_break": ("-gsph_dam_break_nx", "6"),
        "elliptical_drop": ("-gsph_elliptical_drop_dx", "0.1"),
        "poiseuille": ("-gsph_poiseuille_ny", "6"),
        "cavity": ("-gsph_cavity_nx", "8")}
#: not drawn: where the run goes, what it reads, how large it is, the
#: planted fault (an internal error by design)
SKIP = ("gsph_case", "gsph_output_dir", "gsph_restart", "gsph_fault_rank",
        "gsph_resolution", "gsph_traceback")
#: PETSc's options beside gsph's, with values good and bad
PETSC = {"mass_ksp_type": ("gmres", "cg", "foo", ""), "mass_pc_type": ("jacobi", "bar"),
         "ts_type": ("rk", "euler", "ssp", "foo"), "mass_ksp_rtol": ("1e-8", "abc", "-1"),
         "init_ksp_max_it": ("5", "x", "-3"), "ts_rk_type": ("2a", "zz")}
NUMBERS = ("0", "-1", "1", "0.5", "2", "1e300", "-1e300", "1e-300", "nan", "inf", "-inf",
           "abc", "", "1,2", "1000000000")
STRINGS = ("", "x", "1;2", "0,0;1", "a,b", "' '")


def _size_options():
    return {n for m in cases.CASES for n in getattr(cases.load(m), "SIZE", ())}


def value_for(opt, rng) -> str:
    """A value of the kind that breaks things: the bounds and beyond, the
    default, zero, signs, NaN, Inf, huge and tiny, not a number at all."""
    if opt.choices:
        return rng.choice([*opt.choices, "nope", ""])
    if opt.type is bool:
        return rng.choice(["0", "1", "true", "maybe"])
    if opt.type is str:
        return rng.choice(STRINGS)
    near = [str(b) for b in (opt.low, opt.high) if b is not None]
    near += [repr(b * s) for b in (opt.low, opt.high) if b for s in (0.98, 1.02)]
    return rng.choice([*NUMBERS, str(opt.default), *near])


def draw(rng):
    """One draw: a case at its tiny size and one to three options."""
    cases.declare_all()
    case = rng.choice(sorted(TINY))
    pool = sorted(n for n in options.table() if n not in SKIP and n not in _size_options()
                  and (not any(n.startswith(f"gsph_{c}_") for c in cases.CASES)
                       or n.startswith(f"gsph_{case}_")))
    args = ["-gsph_case", case, *TINY[case]]
    for _ in range(rng.randint(1, 3)):
        if rng.random() < 0.2:
            name = rng.choice(sorted(PETSC))
            args += [f"-{name}", rng.choice(PETSC[name])]
        else:
            name = rng.choice(pool)
            args += [f"-{name}", value_for(options.table()[name], rng)]
    return args


def check(args, out, timeout=60):
    # the draw after QUIET: PETSc takes the last of a repeated option
    proc = run_gsph(*QUIET, *args, "-gsph_output_dir", out, check=False, timeout=timeout)
    err = proc.stderr
    assert proc.returncode in (0, 2, 3), (args, proc.returncode, err[-2000:])
    assert "Traceback" not in err and "internal error" not in err, (args, err[-2000:])
    assert "PETSC ERROR" not in err, (args, err[-2000:])
    if proc.returncode == 2:
        assert len([ln for ln in err.splitlines() if ln.startswith("gsph: error")]) == 1, err
    return proc.returncode


def draws(seed=SEED, n=LONG_DRAWS):
    rng = random.Random(seed)
    return [draw(rng) for _ in range(n)]


@pytest.mark.parametrize("k", range(DRAWS))
def test_random_options_end_cleanly(k, tmp_path):
    check(draws()[k], tmp_path / "o")


@pytest.mark.long
@pytest.mark.parametrize("k", range(DRAWS, LONG_DRAWS))
def test_more_random_options_end_cleanly(k, tmp_path):
    check(draws()[k], tmp_path / "o")


#: draws of larger budgets (other seeds, one of them on two ranks) that
#: found faults, kept as drawn: c0 1e-300 gave NaN densities and an internal
#: error in the neighbour search, c0 1e300 an OverflowError in the set-up
#: (now both refused: the Tait constant is 0 or inf); a bad -gsph_probes
#: found inside the set-up of a consistent mass left its KSP to the garbage
#: collector after PETSc's finalize, a segmentation fault at exit
FOUND = [
    ["-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-ts_rk_type", "2a",
     "-gsph_c0", "1e-300"],
    ["-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1", "-gsph_probes",
     "1;2", "-gsph_shift", "1", "-gsph_mass", "consistent"],
    ["-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
     "-gsph_elliptical_drop_c0", "1e300", "-gsph_shift", "1e300", "-gsph_wall_distribute",
     "1"],
]


@pytest.mark.parametrize("args", FOUND, ids=lambda a: " ".join(a[2:]))
def test_found_by_the_fuzz(args, tmp_path):
    assert check(args, tmp_path / "o") == 2
