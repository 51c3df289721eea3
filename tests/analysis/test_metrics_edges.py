"""Metrics at their edges: coarse step responses, the friction correlation, the run window, the loop verdict.

The closed-form tests in ``test_metrics.py`` sample finely, so that a wrong interpolation, a
crossing at the first sample or a step that does not start at t = 0 stay inside their tolerance.
Here the responses are piecewise linear on a 1 ms grid: linear interpolation of a linear response
is exact, so each figure below is known to the rounding of the operands (a few eps of it).
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.analysis import friction_estimate_metrics, run_metrics, step_metrics
from gimbalstab.analysis.metrics import LinearLoopCheck
from gimbalstab.errors import GimbalstabError
from gimbalstab.sim.results import SimResult
from tests._helpers import load, sim_result

DT = 1e-3  # s, the grid of every step response below
EXACT = 1e-13  # rel: a few roundings of t and y (eps = 2.2e-16) in a handful of operations


def _run(friction, estimate, *, period: float = 0.5) -> SimResult:
    n = len(friction)
    zero = np.zeros(n)
    return SimResult(
        time=np.arange(n) * period,
        los_rate=zero,
        base_rate=zero,
        control=zero,
        friction=np.asarray(friction, float),
        friction_estimate=np.asarray(estimate, float),
        command=zero,
        measurement=zero,
        gyro_output=zero,
    )


# ---------------------------------------------------------------- friction estimate


def test_the_friction_metrics_leave_out_the_start_up() -> None:
    # The estimate starts 100 in-oz off and is exact after the first sample; discarding 0.5 s
    # (one sample) leaves an exact estimate: error 0, correlation 1.
    act = np.array([5.0, 1.0, -1.0, 1.0, -1.0])
    est = np.array([105.0, 1.0, -1.0, 1.0, -1.0])
    m = friction_estimate_metrics(_run(act, est), discard=0.5)
    assert m.rms_error == 0.0
    assert m.correlation == pytest.approx(1.0, abs=1e-15)


def test_the_correlation_has_its_sign_and_its_unit_scale() -> None:
    # An estimate of unit spread (std exactly 1) at half the truth, and one of the opposite sign:
    # Pearson's r is +1 and -1, whatever the scale; the rms error is |1 - 2| = 1 and |1 + 2| = 3.
    est = np.array([1.0, -1.0, 1.0, -1.0])
    assert np.std(est) == 1.0
    m = friction_estimate_metrics(_run(2.0 * est, est), discard=0.0)
    assert m.correlation == pytest.approx(1.0, abs=1e-15) and m.rms_error == pytest.approx(1.0, rel=1e-15)
    m = friction_estimate_metrics(_run(-2.0 * est, est), discard=0.0)
    assert m.correlation == pytest.approx(-1.0, abs=1e-15) and m.rms_error == pytest.approx(3.0, rel=1e-15)


def test_the_correlation_with_a_constant_is_nan_without_a_warning() -> None:
    # A frictionless plant (T_f = 0 throughout) under an estimating controller, and a constant
    # estimate of a varying friction: Pearson's r is undefined, reported NaN; no RuntimeWarning
    # (the suite turns one into an error), as np.corrcoef would give on a zero spread.
    est = np.array([0.2, -0.1, 0.3, 0.0])
    m = friction_estimate_metrics(_run(np.zeros(4), est), discard=0.0)
    assert np.isnan(m.correlation)
    assert m.rms_error == pytest.approx(np.sqrt(np.mean(est**2)), rel=1e-15)
    m = friction_estimate_metrics(_run(est, np.zeros(4)), discard=0.0)
    assert np.isnan(m.correlation)


def test_a_run_without_an_estimate_is_named() -> None:
    with pytest.raises(GimbalstabError, match=r"^this run's controller does not estimate friction$"):
        friction_estimate_metrics(_run(np.ones(3), np.full(3, np.nan)), discard=0.0)


def test_the_friction_metrics_to_dict_names_both_figures() -> None:
    est = np.array([1.0, -1.0, 1.0, -1.0])
    d = friction_estimate_metrics(_run(2.0 * est, est), discard=0.0).to_dict()
    assert set(d) == {"rms_error", "correlation"}
    assert d["rms_error"] == pytest.approx(1.0, rel=1e-15) and d["correlation"] == pytest.approx(1.0, abs=1e-15)


# ---------------------------------------------------------------- step response


def _feedthrough_step(n: int, *, delay_samples: int = 0, target: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """A response with feedthrough: at the step it jumps to half the target, then ramps to the
    target over T = 10.5 ms and stays. It reaches 90 % at 0.8 T = 8.4 ms (between the 8 and 9 ms
    samples, 0.4 of the way), 98 % at 0.96 T = 10.08 ms, so its last sample outside the 2 % band
    is at 10 ms and it is inside from 11 ms on."""
    time = np.arange(n) * DT
    s = time - delay_samples * DT  # time since the step
    frac = np.where(s >= 0.0, np.minimum(1.0, 0.5 + 0.5 * s / 10.5e-3), 0.0)
    return time, target * frac


def test_a_feedthrough_step_is_at_ten_percent_from_the_step_instant() -> None:
    # The first sample is already above 10 %: the 10 % time is the step instant, t = 0, and the
    # rise time is the interpolated 90 % time, 8.4 ms.
    time, y = _feedthrough_step(41)
    m = step_metrics(time, y, target=2.0)
    assert m.target == 2.0
    assert m.rise_time == pytest.approx(8.4e-3, rel=EXACT)
    assert m.overshoot == 0.0
    assert m.settling_time == pytest.approx(11e-3, rel=EXACT)


def test_a_delayed_step_is_timed_from_the_step() -> None:
    # The same response 5 ms into the record, the step given at start = 5 ms (on a sample): every
    # time is from the step, the same as above.
    time, y = _feedthrough_step(46, delay_samples=5)
    m = step_metrics(time, y, target=2.0, start=5 * DT)  # the grid's own 5 ms, so the sample is at it
    assert m.rise_time == pytest.approx(8.4e-3, rel=EXACT)
    assert m.settling_time == pytest.approx(11e-3, rel=EXACT)


def test_the_rise_is_interpolated_at_both_ends() -> None:
    # A ramp 0 -> target over 8 ms: 10 % at 0.8 ms (0.8 of the first interval), 90 % at 7.2 ms
    # (0.2 of its interval). The two fractions differ, so an error in the interpolation does not
    # cancel in the difference: rise = 6.4 ms, the ramp's 80 % of 8 ms.
    time = np.arange(30) * DT
    y = -3.0 * np.minimum(1.0, time / 8e-3)  # a negative target: the fractions are of the target
    m = step_metrics(time, y, target=-3.0)
    assert m.rise_time == pytest.approx(6.4e-3, rel=EXACT)
    assert m.settling_time == pytest.approx(8e-3, rel=EXACT)  # 98 % at 7.84 ms, inside from 8 ms
    assert m.overshoot == 0.0


def test_a_level_reached_exactly_is_reached() -> None:
    # A quantized response (steps of 10 %, held): it sits at exactly 10 % from 2 ms and at
    # exactly 90 % from 5 ms. "Reaches 10 %" is y >= 10 %: rise = 5 - 2 = 3 ms. Waiting for it to
    # pass each level (after 4 ms and 8 ms: the plateaus are of different lengths) would give 4 ms.
    time = np.arange(20) * DT
    y = np.array([0.0, 0.0, 0.1, 0.1, 0.1, 0.9, 0.9, 0.9, 0.9, 1.0] + [1.0] * 10)
    m = step_metrics(time, y, target=1.0)
    assert m.rise_time == pytest.approx(3e-3, rel=EXACT)


def test_a_step_needs_two_samples_after_it() -> None:
    # Two samples, 0 and the target: 10 % and 90 % by interpolation at 0.1 and 0.9 of the step.
    m = step_metrics(np.array([0.0, 1.0]), np.array([0.0, 1.0]), target=1.0)
    assert m.rise_time == pytest.approx(0.8, rel=EXACT)
    with pytest.raises(GimbalstabError, match=r"at least 2 samples after the step, found 1$"):
        step_metrics(np.array([0.0, 1.0]), np.array([0.0, 1.0]), target=1.0, start=0.5)


def test_a_zero_target_is_named() -> None:
    with pytest.raises(GimbalstabError, match=r"^a step metric needs a non-zero target$"):
        step_metrics(np.arange(3) * DT, np.zeros(3), target=0.0)


def test_a_response_inside_the_band_from_the_step_has_settled_at_once() -> None:
    time = np.arange(10) * DT
    m = step_metrics(time, np.full(10, 1.01), target=1.0)
    assert m.settling_time == 0.0
    assert m.overshoot == pytest.approx(0.01, rel=1e-13)  # 1.01 is stored to 1.1e-16: 1.1e-14 of 0.01
    assert m.rise_time == 0.0  # at 10 % and 90 % from the step instant


def test_the_band_is_closed() -> None:
    # With band = 1/4 (binary exact), a sample at exactly 1 - 1/4 is within the band, one just
    # below it is not: the response settles at the sample that first stays inside.
    time = np.arange(20) * DT
    edge = np.array([0.0, 0.5, 0.75] + [1.0] * 17)
    assert step_metrics(time, edge, target=1.0, band=0.25).settling_time == pytest.approx(2e-3, rel=EXACT)
    edge[2] = np.nextafter(0.75, 0.0)
    assert step_metrics(time, edge, target=1.0, band=0.25).settling_time == pytest.approx(3e-3, rel=EXACT)


def test_a_response_that_settles_at_half_the_record_has_settled() -> None:
    # The feedthrough step is inside from 11 ms on. A 22 ms record sees it inside for as long as
    # it took to get there (settle = half the record): settled. A 21 ms record does not.
    time, y = _feedthrough_step(23)
    assert time[-1] == 2 * time[11]
    assert step_metrics(time, y, target=2.0).settling_time == pytest.approx(11e-3, rel=EXACT)
    time, y = _feedthrough_step(22)
    assert np.isnan(step_metrics(time, y, target=2.0).settling_time)


def test_the_step_metrics_to_dict_names_all_four() -> None:
    time, y = _feedthrough_step(41)
    d = step_metrics(time, y, target=2.0).to_dict()
    assert set(d) == {"target", "rise_time", "overshoot", "settling_time"}
    assert d["target"] == 2.0 and d["rise_time"] == pytest.approx(8.4e-3, rel=EXACT)


# ---------------------------------------------------------------- linear-loop warning


def test_the_linear_loop_warning_says_what_the_run_shows() -> None:
    check = LinearLoopCheck(linear_loop_spectral_radius=1.0234567, linear_loop_stable=False)
    assert check.warning("PI", delay=0.00125) == (
        "the PI design's linear loop is unstable on this plant (closed-loop spectral radius 1.0235 "
        "at a loop delay of 0.00125 s): its run shows the saturation or a runaway, not the design"
    )


# ---------------------------------------------------------------- run metrics: window, saturation, defaults


_los_run = sim_result  # zeros but the LOS rate (and the control), the gyro output equal to the LOS rate


def test_a_sample_at_the_discard_time_up_to_roundoff_is_kept() -> None:
    # T = 0.3 s: the fourth sample, 3 T, is 0.8999999999999999, 1.1e-16 s below the 0.9 s
    # discarded. It is the sample at the discard time and is kept (the window allows 1e-12 s).
    r = _los_run([100.0, 100.0, 100.0, 2.0, 2.0], period=0.3)
    assert r.time[3] < 0.9
    assert run_metrics(r, discard=0.9, saturation=10.0).los_rate_rms == 2.0
    # the allowance is 1e-12 s: a sample that much before the discard time is kept, 2e-12 is not
    r = _los_run([100.0, 2.0, 4.0])
    r.time[1] = 0.5 - 1e-12
    assert run_metrics(r, discard=0.5, saturation=10.0).los_rate_rms == pytest.approx(np.sqrt(10.0), rel=1e-15)
    r.time[1] = 0.5 - 2e-12
    assert run_metrics(r, discard=0.5, saturation=10.0).los_rate_rms == 4.0


def test_a_diverged_run_is_cut_at_both_ends() -> None:
    # Start-up discarded (0.5 s) and the samples from the divergence (1.5 s) on left out: the
    # window is the samples at 0.5 and 1.0 s.
    r = _los_run([100.0, 3.0, 4.0, np.nan, np.nan])
    r = SimResult(**{**{f: getattr(r, f) for f in ("time", "los_rate", "base_rate", "control", "friction",
                                                   "friction_estimate", "command", "measurement", "gyro_output")},
                     "diverged_at": 1.5})
    m = run_metrics(r, discard=0.5, saturation=10.0)
    assert m.diverged and m.los_rate_peak == 4.0 and m.los_rate_rms == pytest.approx(np.sqrt(12.5), rel=1e-15)


def test_the_saturation_level_allows_for_roundoff() -> None:
    # |u| within 1e-12 (relative) of u_max is at the saturation: u_max (1 - 1e-12) is, one ulp
    # below it is not, and neither is u_max (1 - 1e-11).
    at = 10.0 * (1.0 - 1e-12)
    for u, counted in ((10.0, True), (-at, True), (np.nextafter(at, 0.0), False), (10.0 * (1 - 1e-11), False)):
        m = run_metrics(_los_run([0.0, 1.0], control=[0.0, u]), discard=0.5, saturation=10.0)
        assert m.saturation_fraction == (1.0 if counted else 0.0), u


def test_the_scenario_gives_the_discard_and_the_saturation_unless_they_are_given() -> None:
    # The preset: simulation.discard = 0.5 s, actuator.saturation = 10 V.
    s = load()
    assert (s.simulation.discard, s.actuator.saturation) == (0.5, 10.0)
    r = _los_run([100.0, 100.0, 3.0, 4.0], control=[0.0, 10.0, 5.0, 5.0], period=0.25)
    m = run_metrics(r, scenario=s)  # discard 0.5 s: the samples at 0.5 and 0.75 s; u = 5 V
    assert m.los_rate_peak == 4.0 and m.saturation_fraction == 0.0
    m = run_metrics(r, scenario=s, discard=0.25)  # the sample at 0.25 s too: 100 rad/s, 10 V of 10
    assert m.los_rate_peak == 100.0 and m.saturation_fraction == pytest.approx(1 / 3, rel=1e-15)
    m = run_metrics(r, scenario=s, saturation=5.0)  # 0.5 s discarded, every u at 5 V
    assert m.saturation_fraction == 1.0 and m.saturated
    with pytest.raises(TypeError, match=r"^run_metrics needs scenario=, or both discard= \(s\) and saturation= \(V\)$"):
        run_metrics(r, discard=0.5)
    with pytest.raises(TypeError, match="needs scenario="):
        run_metrics(r, saturation=10.0)


def test_the_run_metrics_and_the_loop_check_to_dict_name_every_field() -> None:
    m = run_metrics(_los_run([0.0, 3.0, -4.0], control=[0.0, 10.0, 0.0]), discard=0.5, saturation=10.0)
    assert m.to_dict() == {
        "los_rate_rms": pytest.approx(np.sqrt(12.5), rel=1e-15), "los_rate_peak": 4.0,
        "gyro_output_rms": pytest.approx(np.sqrt(12.5), rel=1e-15), "control_rms": pytest.approx(np.sqrt(50.0), rel=1e-15),
        "saturation_fraction": 0.5, "diverged": False, "saturated": False,
    }
    check = LinearLoopCheck(linear_loop_spectral_radius=0.5, linear_loop_stable=True)
    assert check.to_dict() == {"linear_loop_spectral_radius": 0.5, "linear_loop_stable": True}


@pytest.mark.parametrize(("radius", "stable"), [(1.0 - 2**-52, True), (1.0, False), (1.0 + 2**-52, False)])
def test_the_linear_loop_is_stable_only_with_its_radius_below_one(monkeypatch, radius, stable) -> None:
    # The verdict is "radius below 1" (a pole on the unit circle is not stable), checked at 1 and
    # one ulp either side: a loop whose radius is exactly these numbers stands in for the
    # scenario's, as no real 6-state loop's eigvals is exact to the ulp on every BLAS kernel.
    import gimbalstab.analysis.metrics as metrics
    from types import SimpleNamespace

    seen = {}

    def loop(scenario, form, *, delay):
        seen["delay"] = delay
        return SimpleNamespace(spectral_radius=lambda: radius)

    monkeypatch.setattr(metrics, "fixed_gain_loop", loop)
    check = metrics.linear_loop_check(SimpleNamespace(loop_delay=0.00125), None)
    assert check.linear_loop_spectral_radius == radius and check.linear_loop_stable is stable
    assert seen["delay"] == 0.00125  # at the scenario's loop delay
