"""Session fixtures of the model, design, controller and sim tests: the brassboard
scenario, its continuous model and its LQG design.

They are registered by the ``conftest.py`` of each of those test directories. Loading
the brassboard preset warns :class:`~gimbalstab.errors.ConfigWarning`, because its
166 Hz mode lies within 20 % of the 200 Hz Nyquist frequency; ``scenario`` asserts it.
"""

from __future__ import annotations

import pytest

from gimbalstab.config import load_scenario
from gimbalstab.design import LQGDesign, design_scenario
from gimbalstab.errors import ConfigWarning
from gimbalstab.model import GimbalModel
from gimbalstab.params import Scenario
from tests._helpers import model_of


@pytest.fixture(scope="session")
def scenario() -> Scenario:
    with pytest.warns(ConfigWarning, match=r"gimbal\.modes\[0\]\.frequency_hz = 166 Hz .*Nyquist"):
        return load_scenario()


@pytest.fixture(scope="session")
def model(scenario: Scenario) -> GimbalModel:
    return model_of(scenario)


@pytest.fixture(scope="session")
def design(scenario: Scenario) -> LQGDesign:
    return design_scenario(scenario)
