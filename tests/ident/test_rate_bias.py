"""The experiment's rate bias: the gimbal turns steadily, so the friction's relative rate never reverses.

The default bias is six rms of the base rate (and of the excitation's rigid-body rate); under
it the Coulomb friction is a constant torque. Without it the relative rate reverses thousands
of times in a 30 s experiment, and the experiment says so.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.errors import ConfigError, ConfigWarning, SimulationError
from gimbalstab.ident import ExcitationSpec, design_excitation, run_experiment
from gimbalstab.ident.ratebias import RATE_BIAS_RMS, RateBias, default_rate, loop_settle_s
from gimbalstab.model.basemotion.shaped import ShapedBaseMotion
from tests._helpers import load
from tests.ident._data import experiment


def excitation(s, *, seconds: int, period_s: float = 1.0, low: float = 5.0):  # type: ignore[no-untyped-def]
    T = s.sampling.period
    return design_excitation(ExcitationSpec(band_low_hz=low, band_high_hz=0.95 * 0.5 / T, rms=2.0, period_s=period_s,
                                            periods=seconds, sample_period=T))


def test_the_default_bias_is_six_rms_of_the_base_rate_from_the_shaping_filters_stationary_rms() -> None:
    s = load({"sampling": {"substeps": 4}})
    rms = ShapedBaseMotion.build(s.base_motion, substep=s.sampling.period / 4).stationary_rms  # closed form
    rate = default_rate(s, excitation(s, seconds=30))
    # the draw's rms over 30 s of a process correlated over about a second: within ~10 %;
    # the excitation's rigid-body rate (about 6 mrad/s) adds 0.2 %
    assert rate == pytest.approx(RATE_BIAS_RMS * rms, rel=0.1)
    linear = load({"sampling": {"substeps": 4}, "friction": {"coulomb_torque": 0.0}})  # no Coulomb part: no bias
    assert default_rate(linear, excitation(linear, seconds=30)) == 0.0


def test_under_the_default_bias_the_friction_never_reverses_and_without_it_the_experiment_warns() -> None:
    s = load({"sampling": {"substeps": 8}})
    log = experiment(s, seconds=8, seed=2)
    bias = log.meta["rate_bias"]
    assert bias["relative_rate_reversals"] == 0 and bias["relative_rate_least"] > 0.0
    travel = bias["rate"] * (bias["lead_in_s"] - 0.5 * bias["ramp_s"] + 8.0)  # the ramp's mean rate is half
    assert bias["travel_rad"] == pytest.approx(travel, rel=1e-12)
    with pytest.warns(ConfigWarning, match="relative rate reversed"):
        still = run_experiment(s, excitation(s, seconds=8), rng=np.random.default_rng(2), rate_bias=0.0)
    assert still.meta["rate_bias"]["relative_rate_reversals"] > 100


def test_the_logged_z_is_the_rate_error_the_pi_read_and_its_mean_is_near_zero() -> None:
    """The PI's integrator holds the LOS rate at the bias: the rate error's mean is zero to within its noise."""
    s = load({"sampling": {"substeps": 8}})
    log = experiment(s, seconds=8, seed=3)
    P = int(round(1.0 / s.sampling.period))
    z = log.z[2 * P :].reshape(-1, P)
    mean_of_periods = z.mean(axis=1)
    # one offset of 10 K_G w_0 (47 V at 0.54 rad/s) left in z would exceed this by a thousand times
    assert abs(mean_of_periods.mean()) < 5.0 * mean_of_periods.std(ddof=1) / np.sqrt(len(mean_of_periods)) + 1e-3


def test_the_profile_ramps_as_a_raised_cosine_and_a_sidecar_gives_it_back() -> None:
    bias = RateBias(rate=0.5, ramp_s=1.0, lead_in_s=1.1)
    w = bias.profile(samples=2, period=0.25)  # five samples of lead-in, then two
    c = np.cos(np.pi / 4)
    expected = [0.0, 0.5 * (0.5 - 0.5 * c), 0.25, 0.5 * (0.5 + 0.5 * c), 0.5, 0.5, 0.5]
    assert np.allclose(w, expected, rtol=0.0, atol=1e-15)
    assert RateBias.from_meta({"rate_bias": bias.to_meta()}) == bias
    assert RateBias.from_meta({}) is None
    with pytest.raises(ConfigError, match="rate_bias"):
        RateBias.from_meta({"rate_bias": {"rate": 0.5}})
    with pytest.raises(ConfigError, match="rate_bias.rate"):
        RateBias(rate=float("inf"), ramp_s=1.0, lead_in_s=2.0)


def test_the_lead_in_waits_sixteen_time_constants_of_the_loops_slowest_pole() -> None:
    """The PI on the rigid body, s^2 + a s + a w_i: against python-control's poles of the same loop."""
    import control
    s = load()
    kp, corner = 0.3, 1.0
    plant = control.tf([s.gyro.error_gain * s.gyro.scale_factor * s.actuator.torque_gain / s.gimbal.inertia], [1, 0])
    pi = control.tf([kp, kp * 2 * np.pi * corner], [1, 0])
    poles = control.feedback(pi * plant, 1).poles()
    assert loop_settle_s(s, kp=kp, integral_corner_hz=corner) == pytest.approx(16.0 / np.min(-poles.real), rel=1e-9)


def test_a_bias_that_is_not_finite_or_a_ramp_too_steep_for_the_pi_is_an_error() -> None:
    s = load({"sampling": {"substeps": 2}})
    with pytest.raises(ConfigError, match="rate_bias"):
        run_experiment(s, excitation(s, seconds=4), rng=np.random.default_rng(1), rate_bias=float("nan"))
    # 5 rad/s reached in 1 s needs up to 7.9 rad/s^2, 15 V of torque: the rate error leaves its range
    with pytest.raises(SimulationError, match="rate bias"):
        run_experiment(s, excitation(s, seconds=4), rng=np.random.default_rng(1), rate_bias=5.0)
