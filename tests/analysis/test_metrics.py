"""Metrics against closed forms."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from gimbalstab.analysis import friction_estimate_metrics, run_metrics, step_metrics
from gimbalstab.errors import GimbalstabError
from tests._helpers import sim_result


# The gyro output twice the LOS rate, so that its rms is told apart from the LOS rate's.
result = functools.partial(sim_result, gyro_gain=2.0)


def test_run_metrics_discards_start_up():
    r = result([100.0, 3.0, -4.0, 3.0, -4.0], control=[10.0, 10.0, -2.0, 0.0, -10.0])
    m = run_metrics(r, discard=0.5, saturation=10.0)
    assert m.los_rate_rms == pytest.approx(np.sqrt(12.5), rel=1e-15)
    assert m.los_rate_peak == 4.0
    assert m.gyro_output_rms == pytest.approx(2 * np.sqrt(12.5), rel=1e-15)
    assert m.saturation_fraction == 0.5
    assert m.control_rms == pytest.approx(np.sqrt((100 + 4 + 100) / 4), rel=1e-15)
    assert not m.diverged


def test_run_metrics_stop_at_divergence():
    r = result([0.0, 1.0, 1.0, np.nan], diverged_at=1.5)
    m = run_metrics(r, discard=0.0, saturation=10.0)
    assert m.diverged and m.los_rate_rms == pytest.approx(np.sqrt(2 / 3), rel=1e-15)


def test_discarding_everything_is_an_error():
    with pytest.raises(GimbalstabError, match="no samples left"):
        run_metrics(result([1.0, 2.0]), discard=5.0, saturation=10.0)


def test_friction_estimate_metrics():
    act = np.array([1.0, -1.0, 1.0, -1.0])
    m = friction_estimate_metrics(result(np.zeros(4), friction=act, estimate=act * 0.5), discard=0.0)
    assert m.correlation == pytest.approx(1.0, abs=1e-12)
    assert m.rms_error == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(GimbalstabError, match="does not estimate friction"):
        friction_estimate_metrics(result(np.zeros(4), friction=act), discard=0.0)


def test_step_metrics_first_order():
    tau = 0.01
    t = np.linspace(0, 0.2, 200001)
    m = step_metrics(t, 0.05 * (1 - np.exp(-t / tau)), target=0.05)
    assert m.rise_time == pytest.approx(tau * np.log(9), rel=1e-4)
    assert m.settling_time == pytest.approx(tau * np.log(50), rel=1e-4)
    assert m.overshoot == 0.0


def test_step_metrics_second_order_overshoot():
    zeta, wn = 0.3, 100.0
    t = np.linspace(0, 0.5, 500001)
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    m = step_metrics(t, y, target=1.0)
    assert m.overshoot == pytest.approx(np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)), rel=1e-4)


def test_unsettled_step_is_nan():
    t = np.linspace(0, 1, 101)
    m = step_metrics(t, 0.5 * np.ones_like(t), target=1.0)
    assert np.isnan(m.settling_time) and np.isnan(m.rise_time)


def test_a_response_that_enters_the_band_as_the_record_ends_has_not_settled():
    # First order, tau = 10 ms: it enters the 2 % band at tau ln 50 = 39.1 ms. A 45 ms
    # record shows it inside for only 6 ms, far less than it took to get there.
    tau = 0.01
    short = np.linspace(0, 0.045, 45001)
    m = step_metrics(short, 1 - np.exp(-short / tau), target=1.0)
    assert np.isnan(m.settling_time)
    assert m.rise_time == pytest.approx(tau * np.log(9), rel=1e-4)  # the rise is measurable
    # Twice the settling time is enough record to see it stay.
    long = np.linspace(0, 2 * tau * np.log(50) * 1.01, 80001)
    m = step_metrics(long, 1 - np.exp(-long / tau), target=1.0)
    assert m.settling_time == pytest.approx(tau * np.log(50), rel=1e-3)


def test_a_step_record_without_samples_is_a_named_error():
    with pytest.raises(GimbalstabError, match="at least 2 samples after the step, found 0"):
        step_metrics(np.zeros(0), np.zeros(0), target=1.0)


def test_a_run_at_the_saturation_most_of_the_time_is_flagged():
    los = [0.0, 1.0, -1.0, 1.0, -1.0]
    half = run_metrics(result(los, control=[0.0, 10.0, -10.0, 1.0, 2.0]), discard=0.5, saturation=10.0)
    assert half.saturation_fraction == 0.5 and not half.saturated  # half the time is not "most"
    most = run_metrics(result(los, control=[0.0, 10.0, -10.0, -10.0, 2.0]), discard=0.5, saturation=10.0)
    assert most.saturation_fraction == 0.75 and most.saturated and not most.diverged


def test_the_window_of_every_statistic_is_after_the_discard_and_before_a_divergence() -> None:
    from gimbalstab.analysis import statistics_window, window_rms

    los = np.array([9.0, 9.0, 3.0, -4.0, 12.0, np.nan])  # t = 0, 0.5, ..., 2.5 s
    r = sim_result(los, diverged_at=2.0)
    assert statistics_window(r, 1.0).tolist() == [False, False, True, True, False, False]
    assert window_rms(r.los_rate, r, 1.0) == pytest.approx(np.sqrt((3.0**2 + 4.0**2) / 2), rel=1e-15)
    # the same samples as the metric's rms, which refuses an empty window where the figure's is NaN
    assert window_rms(r.los_rate, r, 1.0) == run_metrics(r, discard=1.0, saturation=10.0).los_rate_rms
    # a sample within 1e-12 s of the discard counts, whatever the rounding of k T
    assert statistics_window(sim_result(los), 1.0 + 1e-13).tolist() == [False, False, True, True, True, True]
    assert np.isnan(window_rms(r.los_rate, r, 2.0))
    with pytest.raises(GimbalstabError, match="no samples left"):
        run_metrics(r, discard=2.0, saturation=10.0)
