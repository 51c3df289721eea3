# Both targets bootstrap .venv themselves; nothing beyond python3 is assumed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: run test bench mutants mutants-laws clean system-deps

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
# Then the friction laws' register_jitable steps, which mutmut leaves alone, with cosmic-ray
# (tools/cosmic-ray.toml): one copy of the tree per worker under mutants/laws-K/, since it rewrites
# the file in place, each running its shard of the mutants. cosmic-ray runs the tests without writing
# bytecode, so each copy's src/ is compiled first, its .pyc checked by the source's hash (a mutated
# file is compiled again), and the tests run once unmutated, which also writes pytest's rewritten
# test modules. `make mutants-laws` runs that part alone.
MUTANT_WORKERS ?= 2
LAW_SHARDS := $(shell seq 0 $$(($(MUTANT_WORKERS) - 1)))
mutants: $(VENV)/.installed-mutation
	rm -rf mutants
	NUMBA_THREADING_LAYER=workqueue OPENBLAS_NUM_THREADS=1 PYTHONPATH=$(CURDIR)/tools \
		$(BIN)/mutmut run --max-children $(MUTANT_WORKERS)
	$(MAKE) --no-print-directory mutants-laws
	$(BIN)/python tools/mutants_summary.py --survivors

mutants-laws: $(VENV)/.installed-mutation
	rm -rf mutants/laws-*
	for k in $(LAW_SHARDS); do \
		mkdir -p mutants/laws-$$k && cp -r src tests examples pyproject.toml mutants/laws-$$k/ && \
		(cd mutants/laws-$$k && $(CURDIR)/$(BIN)/python -m compileall -q --invalidation-mode checked-hash src && \
		 PYTHONPATH=$(CURDIR)/mutants/laws-$$k/src $(CURDIR)/$(BIN)/python $(CURDIR)/tools/cosmic_ray_laws.py test >/dev/null && \
		 $(CURDIR)/$(BIN)/cosmic-ray init $(CURDIR)/tools/cosmic-ray.toml session.sqlite && \
		 $(CURDIR)/$(BIN)/python $(CURDIR)/tools/cosmic_ray_laws.py select session.sqlite --shard $$k/$(MUTANT_WORKERS)) \
		|| exit 1; \
	done
	pids=; for k in $(LAW_SHARDS); do \
		(cd mutants/laws-$$k && PATH=$(CURDIR)/$(BIN):$$PATH PYTHONPATH=$(CURDIR)/mutants/laws-$$k/src OPENBLAS_NUM_THREADS=1 \
		 $(CURDIR)/$(BIN)/cosmic-ray exec $(CURDIR)/tools/cosmic-ray.toml session.sqlite) & pids="$$pids $$!"; \
	done; for p in $$pids; do wait $$p || exit 1; done
	$(BIN)/python tools/cosmic_ray_laws.py summary mutants/laws-*/session.sqlite

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache mutants
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete -o -name 'kernel-sources.sha256' -delete  # numba's cache
