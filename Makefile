# Both targets bootstrap .venv themselves; nothing beyond python3 is assumed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: run test bench mutants clean system-deps

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

$(VENV)/.installed-mutation: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test,mutation]'
	touch $@

run: $(VENV)/.installed
	$(BIN)/gimbalstab reproduce --out $(OUT)

# The C compiler and Chromium the tests need, installed with apt-get as root, or one line saying how.
system-deps:
	@.ci/system-deps

# Two workers, one per core of the machine make test is budgeted on (10 minutes on 2 cores); a
# module's tests stay on one worker, so its module-scoped fixtures are built once.
TEST_WORKERS ?= 2
test: system-deps $(VENV)/.installed-test
	$(BIN)/lint-imports
	$(BIN)/mypy
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadscope

bench: $(VENV)/.installed-test
	$(BIN)/python benchmarks/run.py

# Mutation testing of the numerical core: scope and tests in [tool.mutmut] (pyproject.toml), see
# docs/testing.md. Not part of `make test`. A fresh run each time: mutmut never refreshes its copies
# of the files it does not mutate. GNU OpenMP, numba's default threading layer here, kills a process
# forked after it ran (every mutant is such a fork), so workqueue; one BLAS thread per worker.
# tools/ on PYTHONPATH for its two pytest plugins: mutmut_fixture_hits.py (the stats run) and
# mutmut_own_package.py (each mutant meets only its own package's tests).
MUTANT_WORKERS ?= 2
mutants: $(VENV)/.installed-mutation
	rm -rf mutants
	NUMBA_THREADING_LAYER=workqueue OPENBLAS_NUM_THREADS=1 PYTHONPATH=$(CURDIR)/tools \
		$(BIN)/mutmut run --max-children $(MUTANT_WORKERS)
	$(BIN)/python tools/mutants_summary.py --survivors

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache mutants
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete -o -name 'kernel-sources.sha256' -delete  # numba's cache
