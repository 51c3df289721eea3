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


def sim_result(los, *, control=None, friction=None, estimate=None, period=0.5, diverged_at=None, gyro_gain=1.0):
    """A SimResult with the given LOS rate (and optional control, friction and estimate), zeros elsewhere.

    The gyro output is ``gyro_gain`` times the LOS rate, the friction estimate NaN unless given.
    """
    import numpy as np

    from gimbalstab.sim.results import SimResult

    n = len(los)
    zero = np.zeros(n)
    return SimResult(
        time=np.arange(n) * period,
        los_rate=np.asarray(los, float),
        base_rate=zero,
        control=zero if control is None else np.asarray(control, float),
        friction=zero if friction is None else np.asarray(friction, float),
        friction_estimate=np.full(n, np.nan) if estimate is None else np.asarray(estimate, float),
        command=zero,
        measurement=zero,
        gyro_output=np.asarray(los, float) * gyro_gain,
        diverged_at=diverged_at,
    )
