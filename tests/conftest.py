"""Shared test helpers.  petsc4py is initialised once with no options."""
import contextlib
import os
import re
import subprocess
import sys

import petsc4py

petsc4py.init([sys.argv[0]])

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")


def clean_env(**extra):
    """This process's environment without the variables of an MPI job
    (``PMIX_*``, ``OMPI_*``): the MPI singleton of ``petsc4py.init`` adds
    them, processes started from this one (the test workers of
    ``pytest -n``) inherit them, and an ``mpiexec`` run with them takes
    itself for a child of a running job and exits."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PMIX_", "OMPI_"))}
    env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", **extra)
    return env


#: options whose effect is at PETSc's initialisation or finalisation (or
#: on the whole process): a run with one of them needs a process of its own
PROCESS_OPTIONS = ("-log", "-help", "-h", "-malloc", "-options_left", "-on_error",
                   "-info", "-fp_trap", "-no_signal_handler")


def run_gsph(*args, check=True, timeout=600):
    """Run the ``gsph`` driver: in this process when the run must succeed
    (:func:`run_in_process`), in a subprocess (fresh process, exit status,
    stdout and stderr of its own) when the test looks at a failure or an
    option acts on the whole process."""
    args = tuple(map(str, args))
    if check and not any(a.startswith(PROCESS_OPTIONS) for a in args):
        proc = run_in_process(args)
        if proc.returncode != 0:
            raise AssertionError(f"gsph {' '.join(args)} exited "
                                 f"{proc.returncode}\n{proc.stdout}\n{proc.stderr}")
        return proc
    env = clean_env()
    proc = subprocess.run([GSPH, *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(f"gsph {' '.join(map(str, args))} exited "
                             f"{proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


class DocumentedFailure(Exception):
    """A run stopped the way docs/known-problems.md says.  The strict xfails
    expect this class only (``xfail(strict=True, raises=DocumentedFailure)``):
    a traceback, a refusal, another cause or another time is a real failure."""


_STOPPED = re.compile(r"^gsph: run stopped at step (\d+), t = (\S+) s: (.*)$", re.M)


def stopped_as_documented(proc, cause, t_window):
    """Raise :class:`DocumentedFailure` if the run ``proc`` ended with exit
    status 3, the check's message ``cause`` and a time in ``t_window``
    (s, inclusive); an AssertionError if it failed in any other way.  A run
    that ends normally returns: the test's own checks decide then (a strict
    xfail that passes is reported)."""
    if proc.returncode == 0:
        return
    m = _STOPPED.search(proc.stderr)
    if proc.returncode == 3 and m is not None and cause in m.group(3):
        step, t = int(m.group(1)), float(m.group(2))
        if t_window[0] <= t <= t_window[1]:
            raise DocumentedFailure(f"step {step}, t = {t:g} s: {m.group(3)}")
    raise AssertionError(f"not the documented failure ({cause!r} at t in {t_window} s): "
                         f"exit status {proc.returncode}\n{proc.stderr[-3000:]}")


def run_mpi(n, *args, check=True, timeout=600):
    """Run ``mpiexec -n n gsph ...`` (one numba thread per rank; more ranks
    than cores allowed, idle ranks yield the core)."""
    env = clean_env(NUMBA_NUM_THREADS="1", OMPI_MCA_mpi_yield_when_idle="1")
    proc = subprocess.run(["mpiexec", "-n", str(n), GSPH, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(f"mpiexec -n {n} gsph {' '.join(map(str, args))} exited "
                             f"{proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def warm_kernels(directory, *args, ranks=1):
    """A few steps of a run and its restart, before a test compares two
    runs bit for bit: then both take every kernel as this process (or, on
    several ranks, the cache) already has it.  A kernel this process
    compiles differs at round-off from one it loads (docs/known-problems.md
    17), and under ``-n 2`` the other worker may write the cache between the
    two compared runs."""
    import glob
    quiet = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
    run = run_gsph if ranks == 1 else (lambda *a: run_mpi(ranks, *a))
    run(*args, *quiet, "-ts_max_steps", "2", "-ts_max_time", "1e9",
        "-gsph_output_dir", directory)
    frame = sorted(glob.glob(os.path.join(str(directory), "particles_*.h5")))[-1]
    run("-gsph_restart", frame, *quiet, "-ts_max_steps", "3")


@contextlib.contextmanager
def _captured_fds():
    """stdout and stderr of this process, the C level's too (PETSc
    prints there), into files read back on leaving: yields a dict that
    gets ``out`` and ``err``."""
    import tempfile
    got = {}
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    streams = sys.stdout, sys.stderr       # pytest's capture, not fd 1 and 2
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
        os.dup2(fo.fileno(), 1)
        os.dup2(fe.fileno(), 2)
        sys.stdout = open(1, "w", closefd=False)
        sys.stderr = open(2, "w", closefd=False)
        try:
            yield got
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            sys.stdout, sys.stderr = streams
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            fo.seek(0)
            fe.seek(0)
            got["out"], got["err"] = fo.read(), fe.read()


@contextlib.contextmanager
def options_restored():
    """The PETSc options database as it was on entry, on leaving: the
    options added meanwhile removed, the ones changed set back (a run sets
    defaults of its own there, e.g. -ts_adapt_type none, which a later
    run's -ts_adapt_type would otherwise overwrite for good)."""
    from petsc4py import PETSc
    db = PETSc.Options()
    had = dict(db.getAll())
    try:
        yield db
    finally:
        now = db.getAll()
        for k in set(now) - set(had):
            db.delValue(k)
        for k, v in had.items():
            if now.get(k) != v:
                db.setValue(k, v)


def run_in_process(args):
    """The driver's main() on ``args`` in this process, from the
    repository root as a subprocess would run: its exit status, stdout and
    stderr as a ``CompletedProcess``.  The options go into the database
    for the call and the database is restored after
    (:func:`options_restored`), as are the signal handlers.  It spares a
    process start and the compiled functions' loading per run."""
    import signal

    from solvers.run import main
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    cwd = os.getcwd()
    code = None
    try:
        os.chdir(ROOT)
        with options_restored() as db, _captured_fds() as got:
            db.insertString(" ".join(f"'{a}'" if (" " in a or not a) else a for a in args))
            try:
                code = main(["gsph", *args])
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
    finally:
        os.chdir(cwd)
        for sig, h in handlers.items():
            signal.signal(sig, h)
    return subprocess.CompletedProcess(["gsph", *args], code, got["out"], got["err"])


def run_driver_in_process(args, capfd):
    """The driver's main() on ``args`` in this process (its exit status and
    stderr): the options go into the database for the call and the
    database is restored after (:func:`options_restored`), so the next call
    starts clean.  The
    exit statuses of a real process are checked by subprocess tests
    (test_errors.py); this spares a process start and the compiled
    functions' loading per call."""
    from solvers.run import main
    capfd.readouterr()
    with options_restored() as db:
        db.insertString(" ".join(f"'{a}'" if " " in a else a for a in args))
        code = main(["gsph", *args])
    return code, capfd.readouterr().err


@contextlib.contextmanager
def case_options(case, **opts):
    """The case's set-up and the general options with the given -gsph_*
    options in the database, removed again on leaving."""
    from petsc4py import PETSc

    import cases
    from gsph import options

    cases.declare_all()
    db = PETSc.Options()
    opts = {"gsph_case": case, **opts}
    for k, v in opts.items():
        db.setValue(k, str(v))
    try:
        general = [k for k in options.table()
                   if not any(k.startswith(f"gsph_{c}_") for c in cases.CASES)]
        o = options.read(general)
        yield cases.load(case).setup(o), o
    finally:
        for k in opts:
            db.delValue(k)


def make_sim(case="elliptical_drop", output_dir=None, **opts):
    """Build a Simulation with the given -gsph_* options (removed after)."""
    from gsph.simulation import Simulation

    with case_options(case, **opts) as (setup, o):
        return Simulation(setup, o, output_dir=output_dir)


def pytest_addoption(parser):
    parser.addoption("--long", action="store_true", default=False,
                     help="run the long lane too: every case with its defaults to "
                          "its own end (tests marked long; make test-long)")


def pytest_configure(config):
    config.addinivalue_line("markers", "long: a case run to its own end (make test-long)")


#: the quick lane's longest tests (``pytest --durations``), started first so
#: that ``pytest -n 2 --maxschedchunk 2`` (make test) hands them out before
#: the short ones and no worker is left with a long test at the end
LONGEST_FIRST = (
    "test_validate.py::test_quick_level",
    "test_mpi.py::test_two_ranks_equal_one_rank[dam_break_lumped]",
    "test_cases3d.py::test_dam_break_3d_runs_to_its_end_with_3d_output",
    "test_mpi.py::test_two_ranks_equal_one_rank[gate_leapfrog]",
    "test_wall_loads.py::test_two_ranks_give_the_serial_forces",
    "test_cases3d.py::test_two_ranks_equal_one_rank_in_3d",
    "test_benchmark.py::test_bench_dam_break_tiny",
    "test_benchmark.py::test_compare_pysph_script_runs_gsph_side_tiny",
    "test_mpi.py::test_two_ranks_equal_one_rank",
    "test_wall_loads.py::test_jet_impact_runs_and_reports_its_force",
    "test_study.py",
)


def pytest_collection_modifyitems(config, items):
    """The longest tests first; the long lane's skipped without --long."""
    import pytest

    def rank(item):
        name = item.nodeid.split("/")[-1]
        return next((i for i, p in enumerate(LONGEST_FIRST) if name.startswith(p)),
                    len(LONGEST_FIRST))
    items.sort(key=rank)            # stable: the rest keep their order
    # the tests of a module-scoped fixture on one worker (make test's
    # --dist loadgroup), which then computes it once instead of on each
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        shared = [name for name in (info.names_closure if info else ())
                  if any(d.scope == "module" for d in info.name2fixturedefs.get(name, ()))]
        if shared:
            item.add_marker(pytest.mark.xdist_group(f"{item.module.__name__}.{shared[0]}"))
    if config.getoption("--long"):
        return
    skip = pytest.mark.skip(reason="the long lane: make test-long (pytest --long)")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)
