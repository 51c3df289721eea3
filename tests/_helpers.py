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


def run_cli(argv: list[str], capsys: Any) -> tuple[int, str, str]:
    """Run the ``gimbalstab`` entry point in-process: (exit code, stdout, stderr)."""
    from gimbalstab.cli import main

    code = 0
    try:
        main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def error_lines(err: str) -> list[str]:
    """The stderr lines that are not the expected near-Nyquist (or other) warnings."""
    return [line for line in err.splitlines() if not line.startswith("gimbalstab: warning:")]


# A PI + notch design file whose loop is unstable on the brassboard (Kp ten times the tuned one).
UNSTABLE_PI = """[pi_notch]
kp = 40.0
integral_corner_hz = 12.0
period = 0.0025
saturation = 10.0

[[pi_notch.notches]]
frequency_hz = 166.0
radius = 0.999
"""
