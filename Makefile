# grainshape: every target creates its own virtual environment when needed.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= grainshape-demo

# the LMGC90 solver of tests/specimen/test_lmgc90_settling.py (docs/dem.md, section 10),
# installed with the test extra so that `make test` runs the LMGC90 tests too;
# --no-deps: its viewer and DEM-model dependencies are not needed (compas is in the test extra)
COMPAS_LMGC90 ?= compas-lmgc90==0.1.9
# test worker processes (pytest-xdist): one per core
TEST_JOBS ?= auto

.PHONY: demo test bench lint lmgc90 clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m pip install --quiet --no-deps '$(COMPAS_LMGC90)'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/grainshape demo --output $(OUT)

# lint first: a test run that passes has clean code (ruff: src, tests, benchmarks);
# one BLAS thread per test worker (the workers already take every core: OpenBLAS' own threads
# would only contend with them, and spin-wait on the small products of the calibration fits)
test: lint
	OPENBLAS_NUM_THREADS=$${OPENBLAS_NUM_THREADS:-1} $(BIN)/python -m pytest -q -n $(TEST_JOBS)

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

# the environment of `make test` already has it; kept for scripts that call it
lmgc90: $(STAMP)
	$(BIN)/python -c "import compas_lmgc90" 2>/dev/null || \
	    $(BIN)/python -m pip install --quiet --no-deps '$(COMPAS_LMGC90)'

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

clean:
	rm -rf $(VENV) $(OUT) build src/*.egg-info .pytest_cache
