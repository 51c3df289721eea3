"""Helpers shared by the tests (fixtures live in conftest.py)."""

from __future__ import annotations

import warnings
from typing import Any

from gimbalstab.config import load_scenario
from gimbalstab.errors import ConfigWarning
from gimbalstab.model import GimbalModel, build_model
from gimbalstab.params import Scenario


def load(overrides: dict[str, Any] | None = None) -> Scenario:
    """The brassboard preset with ``overrides``, its expected ConfigWarning silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scenario(overrides=overrides)


def model_of(scenario: Scenario) -> GimbalModel:
    """The continuous model of a scenario."""
    return build_model(
        gimbal=scenario.gimbal, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator
    )
