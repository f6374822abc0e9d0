# carmkin: `make repro` runs the main job, `make test` runs the tests. Both set up .venv first.
PYTHON ?= python3
VENV := .venv
BIN := $(CURDIR)/$(VENV)/bin
STAMP := $(VENV)/.installed
export PATH := $(BIN):$(PATH)
export MPLBACKEND := Agg
# Every target runs more busy threads than cores at times (the train and headline stages' worker processes
# beside LightGBM's two OpenMP threads; the tests' two workers beside the stages they start). OpenMP threads
# that spin while they wait then cost 1.5x and more: a 9-DoF IK boosting study beside two torch trainers 43.7 s ->
# 29.4 s wall, user 38 -> 19 s (`carmkin tune ... --n-trials 2`); `python -m carmkin.bench.openmp` once, with
# other load on the machine, 279 s against 0.8 s. Stage processes set it themselves too (carmkin.stages).
# Passive waiting changes scheduling only, never a result.
export OMP_WAIT_POLICY := PASSIVE

.PHONY: setup browser repro dvc.yaml lint test test-fast smoke bench ui screenshot clean-smoke

# Re-installs only when the lock file or the project metadata changed.
$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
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
# (`--dist loadgroup` is not used: with pytest 9.2 it no longer groups anything).
TEST_WORKERS ?= 2
test: lint browser  ## lint, then the whole test suite (includes smoke-profile pipelines in temporary copies)
	python -m pytest -n $(TEST_WORKERS) --dist loadfile

test-fast: lint browser  ## lint, then every test but the end-to-end pipelines (marked e2e)
	python -m pytest -n $(TEST_WORKERS) --dist loadfile -m "not e2e"

smoke: setup  ## the whole pipeline on the smoke profile in build/smoke (working copy untouched)
	carmkin sandbox build/smoke profile=smoke
	cd build/smoke && dvc repro

bench: setup  ## dataset-generation benchmark (paper sizes)
	python -m carmkin.bench.generate

ui: setup  ## MLflow UI on the project's store, http://127.0.0.1:5000
	mlflow ui --backend-store-uri sqlite:///mlflow.db --host 127.0.0.1 --port 5000

screenshot: setup browser  ## reports/mlflow_compare.png: the MLflow comparison view (needs Debian's chromium)
	python -m carmkin.reporting.screenshot --store sqlite:///mlflow.db --out reports/mlflow_compare.png

clean-smoke:
	rm -rf build/smoke
