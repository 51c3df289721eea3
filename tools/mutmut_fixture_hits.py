"""pytest plugin for mutmut's stats run: credit every test with what its fixtures called and cost.

mutmut runs, for each mutant, only the tests that reached the mutated function in its stats
run, and it credits a call to the test being set up when it happens. A module- or
session-scoped fixture (``lqg_margins``, ``design``) is computed once, for the first test
that asks for it; without this plugin the later tests that use the cached value never run
against a mutant of what the fixture called.

mutmut also runs a mutant's tests fastest first, by the time of each test's call alone. A test
whose call takes a millisecond but whose fixture compiles a C library for ten seconds would then
come before the text checks that kill most mutants at once, and each of those mutants would pay
for the build. So each test's duration here also counts the set-up time of every fixture it
uses, as a forked mutant run that starts with that test pays it. `make mutants` loads the plugin
through ``pytest_add_cli_args_stats_run`` (pyproject.toml), from this directory on PYTHONPATH.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Generator
from typing import Any

import pytest
from mutmut.state import state

#: The mutated functions each fixture definition called while it was set up.
_calls: defaultdict[Any, set[str]] = defaultdict(set)
#: Each fixture definition's own set-up time in seconds, without the fixtures it requested.
_own_seconds: dict[Any, float] = {}
#: The set-up times of the fixtures being set up, innermost last, less what they requested.
_open: list[float] = []


@pytest.hookimpl(hookwrapper=True)
def pytest_fixture_setup(fixturedef: Any, request: Any) -> Generator[None, None, None]:
    outer = state()._stats
    state()._stats = set()
    start = time.perf_counter()
    _open.append(0.0)  # the time of the fixtures this one requests, subtracted from its own
    try:
        yield
    finally:
        inner = state()._stats  # with what the fixtures it set up called
        _calls[fixturedef] |= inner
        state()._stats = outer | inner
        elapsed = time.perf_counter() - start
        own = elapsed - _open.pop()
        _own_seconds[fixturedef] = max(_own_seconds.get(fixturedef, 0.0), own)
        if _open:
            _open[-1] += elapsed


@pytest.hookimpl(tryfirst=True)  # before mutmut's collector reads and clears the hits
def pytest_runtest_teardown(item: Any, nextitem: Any) -> None:
    info = getattr(item, "_fixtureinfo", None)
    if info is None:  # a doctest
        return
    setup = 0.0
    for name in item.fixturenames:
        for fixturedef in info.name2fixturedefs.get(name, ()):
            state()._stats |= _calls.get(fixturedef, set())
            setup += _own_seconds.get(fixturedef, 0.0)
    if item.nodeid in state().duration_by_test:  # set at the test's start, its call added since
        state().duration_by_test[item.nodeid] += setup
