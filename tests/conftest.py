"""Shared fixtures. The brassboard's 166 Hz mode sits within 20 % of Nyquist, so every
scenario built from it warns; tests that are not about that warning silence it here."""

from __future__ import annotations

import warnings

import pytest

from gimbalstab.config import load_scenario
from gimbalstab.errors import ConfigWarning
from gimbalstab.params import Scenario


def quiet_scenario(**overrides: dict) -> Scenario:
    """The brassboard scenario with ``overrides``, without the near-Nyquist warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scenario(overrides=overrides or None)


@pytest.fixture(scope="session")
def brassboard() -> Scenario:
    return quiet_scenario()
