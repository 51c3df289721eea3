"""Fixtures of the code generator tests: the two controllers in fixed-gain form, compiled once each.

``kind`` parametrizes a test over both: the brassboard LQG, and a hand-picked PI + notch
(Kp = 4, 12 Hz integral corner, a 166 Hz notch with r = 0.99; stable on the brassboard,
about 1.3 mrad/s LOS-rate rms) until the tuner's design ships.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gimbalstab.design import FixedGainForm, Notch, PINotchSpec, design_scenario, lqg_fixed_gain, pi_notch_fixed_gain
from gimbalstab.params import Scenario
from tests._helpers import load
from tests.codegen._sil import Built, build_sanitized_driver, build_shared

KINDS = ("lqg", "pi-notch")
PI_NOTCH = PINotchSpec(
    kp=4.0, integral_corner_hz=12.0, notches=(Notch(frequency_hz=166.0, radius=0.99),), period=0.0025, saturation=10.0
)


@pytest.fixture(scope="session")
def brassboard_scenario() -> Scenario:
    return load()


@pytest.fixture(scope="session")
def forms(brassboard_scenario: Scenario) -> dict[str, FixedGainForm]:
    return {"lqg": lqg_fixed_gain(design_scenario(brassboard_scenario)), "pi-notch": pi_notch_fixed_gain(PI_NOTCH)}


@pytest.fixture(scope="session")
def lqg_form(forms: dict[str, FixedGainForm]) -> FixedGainForm:
    return forms["lqg"]


@pytest.fixture(scope="session", params=KINDS)
def kind(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def _c_name(kind: str) -> str:
    return "gs_" + kind.replace("-", "_")


@pytest.fixture(scope="session")
def double_build(kind: str, forms: dict[str, FixedGainForm], tmp_path_factory: pytest.TempPathFactory) -> Built:
    return build_shared(forms[kind], tmp_path_factory.mktemp(f"{kind}_double"), name=_c_name(kind), real="double")


@pytest.fixture(scope="session")
def float_build(kind: str, forms: dict[str, FixedGainForm], tmp_path_factory: pytest.TempPathFactory) -> Built:
    name = _c_name(kind) + "_f"  # distinct symbols from the double library loaded in the same process
    return build_shared(forms[kind], tmp_path_factory.mktemp(f"{kind}_float"), name=name, real="float")


@pytest.fixture(scope="session")
def sanitized_driver(kind: str, forms: dict[str, FixedGainForm], tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_sanitized_driver(forms[kind], tmp_path_factory.mktemp(f"{kind}_asan"), name=_c_name(kind), real="double")
