"""pytest plugin for mutmut's mutant runs: a mutant of a module is judged by its own package's tests.

mutmut runs, against each mutant, every selected test that reached the mutated function in its
stats run. The design's Riccati solve is reached by the tuner's, codegen's and the self-tuner's
tests too, so a mutant of it would be caught (or not) far from its cause, and each survivor would
run minutes of other packages' tests. This plugin keeps, for a mutant of ``gimbalstab.<pkg>.<mod>``,
only the tests under ``tests/<pkg>/`` and the doctests of ``src/gimbalstab/<pkg>/``; with none of
them left the run exits 5, which mutmut records as "no tests". `make mutants` loads it through
``pytest_add_cli_args`` (pyproject.toml), from this directory on PYTHONPATH; the stats run and the
clean run, which have no mutant under test, keep every test.
"""

from __future__ import annotations

import os
from typing import Any

from mutmut.mutation.trampoline import get_mutant_under_test


def own_package(mutant: str) -> str | None:
    """``design`` for ``gimbalstab.design.riccati.x_solve_dare__mutmut_3``; None for no mutant."""
    parts = mutant.split(".")
    if "__mutmut_" not in mutant or len(parts) < 3 or parts[0] != "gimbalstab":
        return None
    return parts[1]


def pytest_collection_modifyitems(session: Any, config: Any, items: list[Any]) -> None:
    package = own_package(get_mutant_under_test() or os.environ.get("MUTANT_UNDER_TEST", ""))
    if package is None:
        return
    prefixes = (f"tests/{package}/", f"src/gimbalstab/{package}/")
    keep = [item for item in items if item.nodeid.startswith(prefixes)]
    if len(keep) < len(items):
        config.hook.pytest_deselected(items=[item for item in items if item not in keep])
        items[:] = keep
