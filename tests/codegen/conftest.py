"""Fixtures of the code generator tests: the brassboard LQG in fixed-gain form, compiled once."""

from __future__ import annotations

from pathlib import Path

import pytest

from gimbalstab.design import FixedGainForm, design_scenario, lqg_fixed_gain
from gimbalstab.params import Scenario
from tests._helpers import load
from tests.codegen._sil import Built, build_sanitized_driver, build_shared


@pytest.fixture(scope="session")
def brassboard_scenario() -> Scenario:
    return load()


@pytest.fixture(scope="session")
def lqg_form(brassboard_scenario: Scenario) -> FixedGainForm:
    return lqg_fixed_gain(design_scenario(brassboard_scenario))


@pytest.fixture(scope="session")
def lqg_double(lqg_form: FixedGainForm, tmp_path_factory: pytest.TempPathFactory) -> Built:
    return build_shared(lqg_form, tmp_path_factory.mktemp("lqg_double"), name="gs_lqg", real="double")


@pytest.fixture(scope="session")
def lqg_float(lqg_form: FixedGainForm, tmp_path_factory: pytest.TempPathFactory) -> Built:
    return build_shared(lqg_form, tmp_path_factory.mktemp("lqg_float"), name="gs_lqg_f", real="float")


@pytest.fixture(scope="session")
def lqg_sanitized(lqg_form: FixedGainForm, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_sanitized_driver(lqg_form, tmp_path_factory.mktemp("lqg_asan"), name="gs_lqg", real="double")
