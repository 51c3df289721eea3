# Both targets bootstrap .venv themselves; nothing beyond python3 is assumed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: run test bench clean system-deps

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

run: $(VENV)/.installed
	$(BIN)/gimbalstab reproduce --out $(OUT)

# The C compiler and Chromium the tests need, installed with apt-get as root, or one line saying how.
system-deps:
	@.ci/system-deps

test: system-deps $(VENV)/.installed-test
	$(BIN)/lint-imports
	$(BIN)/mypy
	$(BIN)/python -m pytest

bench: $(VENV)/.installed-test
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete -o -name 'kernel-sources.sha256' -delete  # numba's cache
