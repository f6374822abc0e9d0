# carmkin: `make repro` runs the main job, `make test` runs the tests. Both set up .venv first.
PYTHON ?= python3
VENV := .venv
BIN := $(CURDIR)/$(VENV)/bin
STAMP := $(VENV)/.installed
export PATH := $(BIN):$(PATH)
export MPLBACKEND := Agg
# The tests run more busy processes than cores (two pytest workers beside the stages they start): there OpenMP
# threads that spin while they wait cost more than they save, so the test targets wait passively. `make repro`
# keeps OpenMP's default: passive waiting made 5-fold LightGBM cross-validation with two threads 6.7x slower on a
# quiet machine (15.0 s against 2.25 s) and torch with two threads 7x; the stages' boosters run one thread
# (conf/model/paper_gbm.yaml). Scheduling only, never a result.
# The tests' temporary folders (sandbox copies of the project with their SQLite stores, DVC caches and git
# repositories, the PostgreSQL cluster) go to /dev/shm where it is a writable tmpfs with 4 GB free (the suite
# writes about 0.5 GB; a container's 64 MB /dev/shm is passed over): their thousands of synced commits cost
# this virtual disk's ext4 about a fifth of the suite's time (pytest 10 min 24 s on tmpfs against 13 min 2-21 s
# in /tmp, same machine and commit). `make test TEST_TMPDIR=/tmp` keeps them on disk.
TEST_TMPDIR ?= $(shell [ -d /dev/shm ] && [ -w /dev/shm ] && \
  [ "$$(df -Pk /dev/shm 2>/dev/null | awk 'NR == 2 {print $$4}')" -gt 4000000 ] 2>/dev/null && echo /dev/shm)
TEST_ENV := OMP_WAIT_POLICY=PASSIVE $(if $(TEST_TMPDIR),TMPDIR=$(TEST_TMPDIR))

.PHONY: setup browser repro dvc.yaml lint checked test test-fast smoke bench ui screenshot clean-smoke

# Re-installs only when a lock file or the project metadata changed. pip installs one package at a time, on one
# core, between waits on the indexes: PIP_JOBS pips install disjoint shares of the lock side by side, without
# resolving (the lock pins every package): 35 s with four against 65-73 s with one on 2 cores. Once carmkin is
# installed, `pip check` proves every requirement met, carmkin's own included, but those of the packages
# requirements-nodeps.lock installs without theirs.
# pip installs without compiling, then compileall compiles every installed module on all cores (pip compiles one
# file at a time: 133 s of install against 73 s plus 35 s on 2 cores), except the packages' own test suites
# (3,700 of 17,900 files, never imported here). The files are compiled here, not at first import: where
# PYTHONDONTWRITEBYTECODE is set, an import never writes them, and every process would compile its modules
# again. A file it cannot compile is left as pip leaves it (another Python's syntax).
PIP := $(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile
PIP_JOBS ?= 4
NODEPS := $(shell grep -v '^\#' requirements-nodeps.lock | cut -d= -f1)
$(STAMP): requirements.lock requirements-nodeps.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	pids=; for k in $$(seq 0 $$(($(PIP_JOBS) - 1))); do \
	  grep -v '^#' requirements.lock | awk -v k=$$k -v n=$(PIP_JOBS) 'NR % n == k' > $(VENV)/requirements.$$k; \
	  $(PIP) --no-deps -r $(VENV)/requirements.$$k & pids="$$pids $$!"; done; \
	  failed=0; for p in $$pids; do wait $$p || failed=1; done; exit $$failed
	$(PIP) --no-deps -r requirements-nodeps.lock
	$(PIP) --no-deps --no-build-isolation -e .
	$(BIN)/python -m pip check | grep -v -e '^No broken requirements' $(foreach p,$(NODEPS),-e '^$(p) ') | (! grep .)
	$(BIN)/python -m compileall -q -j 0 -x '/tests?/' "$$($(BIN)/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" \
	  > /dev/null || true
	touch $(STAMP)

setup: $(STAMP)

# Debian's chromium: renders `carmkin show` pages in the tests and takes `make screenshot` (as root, or
# install the package yourself).
browser:
	@command -v chromium >/dev/null || { apt-get install -y -qq chromium >/dev/null 2>&1 || \
	  { apt-get update -qq && apt-get install -y -qq chromium >/dev/null; }; } || \
	  { echo "chromium is missing and could not be installed: apt-get install chromium (as root)"; exit 1; }

repro: setup  ## the main job: every stage on the paper profile (params.yaml)
	carmkin params --check
	python pipelines/dvc_yaml.py --check
	dvc repro

dvc.yaml: setup pipelines/stages.yaml  ## dvc.yaml from pipelines/stages.yaml, with every stage's code deps
	python pipelines/dvc_yaml.py

lint: setup  ## ruff (line length 110, import order, unused names) and the import contracts of pyproject.toml
	ruff check src tests pipelines
	lint-imports

# pytest-xdist, one module per worker at a time: a module's shared sandbox fixture is built once
# (`--dist loadgroup` is not used: with pytest 9.2 it no longer groups anything). `--no-loadscope-reorder`:
# the modules go out in tests/conftest.py's order (the longest first), not by their number of tests.
# The browser installs beside `make setup` (-j2): apt and pip do not wait for each other.
TEST_WORKERS ?= 2
PYTEST := $(TEST_ENV) python -m pytest -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder
checked:  # lint and the browser, side by side
	$(MAKE) --no-print-directory -j2 lint browser

test: checked  ## lint, then the whole test suite (includes smoke-profile pipelines in temporary copies)
	$(PYTEST)

test-fast: checked  ## lint, then every test but the end-to-end pipelines (marked e2e)
	$(PYTEST) -m "not e2e"

smoke: setup  ## the whole pipeline on the smoke profile in build/smoke (working copy untouched)
	carmkin sandbox --force build/smoke profile=smoke
	cd build/smoke && dvc repro

bench: setup  ## dataset-generation benchmark (paper sizes)
	python -m carmkin.bench.generate

ui: setup  ## MLflow UI on the project's store, http://127.0.0.1:5000
	mlflow ui --backend-store-uri sqlite:///mlflow.db --host 127.0.0.1 --port 5000

screenshot: setup browser  ## reports/mlflow_compare.png: the MLflow comparison view (needs Debian's chromium)
	python -m carmkin.reporting.screenshot --store sqlite:///mlflow.db --out reports/mlflow_compare.png

clean-smoke:
	rm -rf build/smoke
