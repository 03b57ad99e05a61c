# gsph: the two commands are `make run` and `make test` (both install first).
PY      := /usr/bin/python3
VENV    := .venv
STAMP   := $(VENV)/.installed
APT_PKGS := petsc-dev python3-petsc4py python3-mpi4py python3-h5py-mpi \
            python3-numpy python3-scipy python3-matplotlib python3-venv \
            python3-pytest openmpi-bin time
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1

.PHONY: install run test test-long bench clean

install: $(STAMP)

# System stack from Debian (PETSc 3.18 + petsc4py + OpenMPI + parallel h5py);
# a venv on top with --system-site-packages for numba, numpy pinned to
# Debian's (petsc4py is compiled against it).  Idempotent.
$(STAMP): setup.py constraints.txt Makefile
	@if ! $(PY) -c "import petsc4py.PETSc, mpi4py, h5py, scipy, matplotlib, pytest, ensurepip" 2>/dev/null || ! command -v mpiexec >/dev/null || ! test -x /usr/bin/time; then \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $(APT_PKGS); fi
	@test -x $(VENV)/bin/python || $(PY) -m venv --system-site-packages $(VENV)
	$(VENV)/bin/pip install -q -c constraints.txt numba pytest-xdist shapely trimesh
	$(VENV)/bin/pip install -q -c constraints.txt --no-deps --no-build-isolation -e .
	@touch $(STAMP)

run: install
	$(VENV)/bin/gsph -gsph_case dam_break -gsph_output_dir out/dam_break

# two workers: the machine's two cores (the MPI tests start 2-3 ranks each);
# loadgroup: the tests of a module-scoped fixture share a worker (tests/conftest.py)
test: install
	$(VENV)/bin/python -m pytest -q -n 2 --maxschedchunk 2 --dist loadgroup tests

# Every case with its defaults to its own end (docs/validation.md: how long),
# and the long budget of random options.
test-long: install
	$(VENV)/bin/python -m pytest -q --long -rxXs tests/test_long.py tests/test_fuzz_options.py

# The performance tables of docs/benchmarks.md come from these commands (best of N runs:
# the machine is shared).
bench: install
	-$(VENV)/bin/python benchmarks/bench_dam_break.py --repeat 3
	-$(VENV)/bin/python benchmarks/bench_dam_break.py --sizes 60,130,272 --masses lumped --repeat 3
	-$(VENV)/bin/python benchmarks/bench_dam_break.py --case elliptical_drop --sizes 113,226,452 --masses lumped --repeat 3
	-$(VENV)/bin/python benchmarks/bench_dam_break.py --sizes 60,272 --masses lumped --repeat 3 --gsph-options "-gsph_fused 0"
	-$(VENV)/bin/python benchmarks/compare_pysph.py --repeat 2
	-$(VENV)/bin/python benchmarks/compare_pysph_3d.py --repeat 2
	-$(VENV)/bin/python benchmarks/bench_mpi.py --repeat 3

clean:
	rm -rf out .pytest_cache
