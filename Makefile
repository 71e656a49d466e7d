# gelswell: the commands the README gives.
#   make paper   set up, then reproduce the paper's figures into results/paper/
#   make test    set up, then ruff and the test suite (serial, then the MPI tests under mpirun -n 2)
#   make test-debian13  the test suite (make check) on Debian 13 (dolfinx 0.9), in a cached chroot
SHELL := /bin/bash
PY := .venv/bin/python
DEBS := python3-dolfinx-real python3-scipy python3-matplotlib python3-meshio python3-pytest \
        python3-pytest-xdist python3-tqdm python3-venv python3-pip python3-setuptools python3-h5py
MPIRUN := mpirun --allow-run-as-root --oversubscribe -n 2
GMSH_DEBS := gmsh python3-gmsh

.PHONY: setup lint check check-fast check-slow test test-debian13 compare-debian13 paper bench meshes meshes-big clean

# Idempotent: installs Debian's packages only when something is missing, then the venv.
setup: .venv/.stamp

.venv/.stamp: pyproject.toml
	@missing=$$(for p in $(DEBS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get update -q && apt-get install -y -q $$missing; \
	fi
	test -x $(PY) || /usr/bin/python3 -m venv --system-site-packages .venv
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	$(PY) -c "import dolfinx, gelswell; print('gelswell', gelswell.__version__, 'with dolfinx', dolfinx.__version__)"
	touch $@

# ruff from PyPI, into the venv (the style and complexity rules of pyproject.toml)
.venv/.ruff-stamp: .venv/.stamp
	$(PY) -m pip install -q "ruff>=0.5"
	touch $@

lint: .venv/.ruff-stamp
	.venv/bin/ruff check src tests benchmarks demos scripts meshes

# pytest's processes (pytest-xdist): one per CPU, each test file on one of them (so that a
# file's module-scoped runs are made once); JOBS=1 runs the tests in this process
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
XDIST = $(if $(filter 1,$(JOBS)),,-n $(JOBS) --dist loadfile)

# the fast lane: the unit and small tests (all but those marked slow), about a minute here
check-fast: setup
	$(PY) -m pytest -q $(XDIST) -m "not slow" tests

# the slow lane: the tests marked slow (the runs on meshes, the paper, the demos, signals)
check-slow: setup
	$(PY) -m pytest -q $(XDIST) -m slow tests

# the whole suite: the fast lane first, then the slow one, then the MPI tests under
# mpirun -n 2
check: check-fast check-slow
	$(MPIRUN) $(PY) -m pytest -q -m mpi -p no:cacheprovider tests

test: lint check

# scripts/debian13.sh: needs root; builds or reuses the chroot in $GELSWELL_DEBIAN13_ROOT
# (default /var/cache/gelswell/debian13-chroot), outside the project, and runs make test in it.
test-debian13:
	bash scripts/debian13.sh

# the paper presets on both dolfinx versions, histories compared to 1e-10
compare-debian13: setup
	bash scripts/compare_debian13.sh

paper: setup
	.venv/bin/gelswell paper --out results/paper

bench: setup
	$(PY) benchmarks/bench_fem.py
	$(PY) benchmarks/bench_fd.py
	$(PY) benchmarks/bench_fd_shapes.py
	$(PY) benchmarks/cross_fem_fd.py
	$(PY) benchmarks/bench_sweep.py
	$(PY) benchmarks/work_precision.py

# regenerates every committed mesh meshes/*.msh with gmsh (Debian's, for /usr/bin/python3),
# then checks them with meshio (meshes/README.md)
meshes:
	@missing=$$(for p in $(GMSH_DEBS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get update -q && apt-get install -y -q $$missing; \
	fi
	/usr/bin/python3 meshes/generate.py all
	@if /usr/bin/python3 -c "import meshio" 2>/dev/null; then \
	  /usr/bin/python3 meshes/generate.py check; \
	else echo "meshio missing (make setup installs it): meshes not checked"; fi

# the big octants of the solver benchmark (benchmarks/solver_scaling.py; not committed):
# about 100k, 250k and 500k solver unknowns, into results/meshes/
BIG_DOFS := 100k 250k 500k
meshes-big:
	@missing=$$(for p in $(GMSH_DEBS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get update -q && apt-get install -y -q $$missing; \
	fi
	mkdir -p results/meshes
	for n in $(BIG_DOFS); do \
	  test -f results/meshes/sphere-octant-$$n.msh || /usr/bin/python3 meshes/generate.py \
	    sphere-octant --dofs $$(echo $$n | sed 's/k$$/000/') --out results/meshes/sphere-octant-$$n.msh; \
	done

clean:
	rm -rf .venv results src/*.egg-info
