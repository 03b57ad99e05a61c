"""Shared test helpers.  petsc4py is initialised once with no options."""
import os
import subprocess
import sys

import petsc4py

petsc4py.init([sys.argv[0]])

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GSPH = os.path.join(os.path.dirname(sys.executable), "gsph")


def run_gsph(*args, check=True, timeout=600):
    """Run the installed ``gsph`` driver in a subprocess (fresh options DB)."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    proc = subprocess.run([GSPH, *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(f"gsph {' '.join(map(str, args))} exited "
                             f"{proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def run_mpi(n, *args, check=True, timeout=600):
    """Run ``mpiexec -n n gsph ...`` (one numba thread per rank; more ranks
    than cores allowed, idle ranks yield the core)."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", NUMBA_NUM_THREADS="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_mpi_yield_when_idle="1")
    proc = subprocess.run(["mpiexec", "-n", str(n), GSPH, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(f"mpiexec -n {n} gsph {' '.join(map(str, args))} exited "
                             f"{proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def make_sim(case="elliptical_drop", output_dir=None, **opts):
    """Build a Simulation with the given -gsph_* options (removed after)."""
    from petsc4py import PETSc

    import cases
    from gsph import options
    from gsph.simulation import Simulation

    cases.declare_all()
    db = PETSc.Options()
    opts = {"gsph_case": case, **opts}
    for k, v in opts.items():
        db.setValue(k, str(v))
    try:
        general = [k for k in options.table()
                   if not any(k.startswith(f"gsph_{c}_") for c in cases.CASES)]
        o = options.read(general)
        setup = cases.load(case).setup(o)
        return Simulation(setup, o, output_dir=output_dir)
    finally:
        for k in opts:
            db.delValue(k)


def pytest_addoption(parser):
    parser.addoption("--long", action="store_true", default=False,
                     help="run the long lane too: every case with its defaults to "
                          "its own end (tests marked long; make test-long)")


def pytest_configure(config):
    config.addinivalue_line("markers", "long: a case run to its own end (make test-long)")


def pytest_collection_modifyitems(config, items):
    import pytest
    if config.getoption("--long"):
        return
    skip = pytest.mark.skip(reason="the long lane: make test-long (pytest --long)")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)
