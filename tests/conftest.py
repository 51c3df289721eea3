"""Shared fixtures. The brassboard's 166 Hz mode sits within 20 % of Nyquist, so every
scenario built from it warns; tests that are not about that warning silence it here."""

from __future__ import annotations

import warnings

import os

import pytest
from hypothesis import settings

from gimbalstab.config import load_scenario
from gimbalstab.errors import ConfigWarning
from gimbalstab.params import Scenario


# Property tests: a bounded example count in `make test` and CI; HYPOTHESIS_PROFILE=long for a
# deeper search (docs/testing.md).
settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True)
settings.register_profile("long", max_examples=2000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# `slow` tests (long studies) run at a reduced size in `make test` and CI; GIMBALSTAB_TEST_SIZE=full
# runs them at full size (docs/testing.md). Select them alone with `-m slow`.
TEST_SIZES = ("reduced", "full")
TEST_SIZE = os.environ.get("GIMBALSTAB_TEST_SIZE", "reduced")


def pytest_configure(config: pytest.Config) -> None:
    if TEST_SIZE not in TEST_SIZES:
        raise pytest.UsageError(f"GIMBALSTAB_TEST_SIZE: must be one of {', '.join(TEST_SIZES)}, found {TEST_SIZE!r}")


def sized(reduced, full):  # type: ignore[no-untyped-def]
    """``full`` when GIMBALSTAB_TEST_SIZE=full, else ``reduced``: the size of a ``slow`` test."""
    return full if TEST_SIZE == "full" else reduced


def quiet_scenario(**overrides: dict) -> Scenario:
    """The brassboard scenario with ``overrides``, without the near-Nyquist warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scenario(overrides=overrides or None)


@pytest.fixture(scope="session")
def brassboard() -> Scenario:
    return quiet_scenario()
