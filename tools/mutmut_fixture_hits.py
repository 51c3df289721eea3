"""pytest plugin for mutmut's stats run: credit every test with what its fixtures called.

mutmut runs, for each mutant, only the tests that reached the mutated function in its stats
run, and it credits a call to the test being set up when it happens. A module- or
session-scoped fixture (``lqg_margins``, ``design``) is computed once, for the first test
that asks for it; without this plugin the later tests that use the cached value never run
against a mutant of what the fixture called. `make mutants` loads it through
``pytest_add_cli_args_stats_run`` (pyproject.toml), from this directory on PYTHONPATH.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Generator
from typing import Any

import pytest
from mutmut.state import state

#: The mutated functions each fixture definition called while it was set up.
_calls: defaultdict[Any, set[str]] = defaultdict(set)


@pytest.hookimpl(hookwrapper=True)
def pytest_fixture_setup(fixturedef: Any, request: Any) -> Generator[None, None, None]:
    outer = state()._stats
    state()._stats = set()
    try:
        yield
    finally:
        inner = state()._stats  # with what the fixtures it set up called
        _calls[fixturedef] |= inner
        state()._stats = outer | inner


@pytest.hookimpl(tryfirst=True)  # before mutmut's collector reads and clears the hits
def pytest_runtest_teardown(item: Any, nextitem: Any) -> None:
    info = getattr(item, "_fixtureinfo", None)
    if info is None:  # a doctest
        return
    for name in item.fixturenames:
        for fixturedef in info.name2fixturedefs.get(name, ()):
            state()._stats |= _calls.get(fixturedef, set())
