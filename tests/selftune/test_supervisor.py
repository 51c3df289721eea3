"""The supervisor: clamp, rate limit, watchdog, return, and the log."""

from __future__ import annotations

import pytest

from gimbalstab.selftune import Supervisor, SupervisorSpec

T = 0.0025
GOOD = {"spread_hz": 0.5, "excitation": 1.0}


def _sup(narrow_schedule, **spec) -> Supervisor:
    return Supervisor(SupervisorSpec(**spec), schedule=narrow_schedule, period=T)


def test_it_starts_in_the_fallback_at_the_nominal(narrow_schedule):
    sup = _sup(narrow_schedule)
    assert sup.mode == "fallback" and sup.frequency_hz == 166.0 and sup.switches == []


def test_the_scheduled_frequency_moves_at_the_rate_limit(narrow_schedule):
    sup = _sup(narrow_schedule, rate_limit=100.0)
    for k in range(1, 21):
        sup.update(estimate_hz=152.0, innovation=1.0, reference_innovation=1.0, **GOOD)
        assert sup.frequency_hz == pytest.approx(166.0 - 100.0 * T * k, rel=1e-12)
    for _ in range(100):
        sup.update(estimate_hz=152.0, innovation=1.0, reference_innovation=1.0, **GOOD)
    assert sup.frequency_hz == pytest.approx(152.0, rel=1e-12)  # it stops at the target


def test_an_estimate_outside_the_range_is_clamped_and_distrusted(narrow_schedule):
    sup = _sup(narrow_schedule, rate_limit=1e6)
    sup.update(estimate_hz=120.0, innovation=1.0, reference_innovation=1.0, **GOOD)
    assert sup.frequency_hz == 150.0
    assert "at the end of the range" in sup.distrust(estimate_hz=150.0, **GOOD)


def test_it_hands_over_after_the_return_time_and_logs_it(narrow_schedule):
    sup = _sup(narrow_schedule, return_time=0.05)  # 20 samples
    modes = [sup.update(estimate_hz=166.0, innovation=1.0, reference_innovation=1.0, **GOOD) for _ in range(25)]
    assert modes.index("scheduled") == 19
    (switch,) = sup.switches
    assert (switch.to, switch.reason) == ("scheduled", "trusted")
    assert switch.time == pytest.approx(19 * T)


@pytest.mark.parametrize(("change", "reason"), [
    ({"spread_hz": 5.0}, "spread 5 Hz"),
    ({"excitation": 0.0}, "excitation 0 V^2"),
    ({"innovation": 3.0}, "innovation"),
])
def test_the_watchdog_falls_back_at_once_and_returns_when_trusted(narrow_schedule, change, reason):
    sup = _sup(narrow_schedule, return_time=0.01)
    for _ in range(10):
        sup.update(estimate_hz=166.0, innovation=1.0, reference_innovation=1.0, **GOOD)
    assert sup.mode == "scheduled"
    bad = {"estimate_hz": 166.0, "innovation": 1.0, "reference_innovation": 1.0, **GOOD, **change}
    modes = [sup.update(**bad) for _ in range(3)]
    assert modes[-1] == "fallback"
    if "innovation" not in change:
        assert modes[0] == "fallback"  # at once, at the first bad sample
    assert sup.switches[-1].to == "fallback" and sup.switches[-1].reason.startswith(reason)
    for _ in range(400):
        sup.update(estimate_hz=166.0, innovation=1.0, reference_innovation=1.0, **GOOD)
    assert sup.mode == "scheduled" and [s.to for s in sup.switches] == ["scheduled", "fallback", "scheduled"]


def test_it_waits_for_the_rate_limiter_to_catch_up(narrow_schedule):
    sup = _sup(narrow_schedule, rate_limit=10.0, settle_tolerance=1.0, return_time=0.0025)
    steps = 0
    while sup.mode == "fallback":
        sup.update(estimate_hz=156.0, innovation=1.0, reference_innovation=1.0, **GOOD)
        steps += 1
    assert abs(sup.frequency_hz - 156.0) <= 1.0 + 1e-9
    assert steps == pytest.approx((166.0 - 157.0) / (10.0 * T), abs=1)


def test_the_innovation_ratio_is_the_forgotten_power_ratio(narrow_schedule):
    sup = _sup(narrow_schedule, return_time=0.1)
    for _ in range(2000):
        sup.update(estimate_hz=166.0, innovation=2.0, reference_innovation=1.0, **GOOD)
    assert sup.innovation_ratio == pytest.approx(4.0, rel=1e-9)


@pytest.mark.parametrize("estimate, trusted", [(150.0, False), (150.0 + 1e-9, True), (182.0 - 1e-9, True), (182.0, False)])
def test_an_estimate_is_trusted_strictly_inside_the_range_only(narrow_schedule, estimate, trusted):
    # The schedule spans 150 to 182 Hz: at either end the estimate may lie beyond it, so it is distrusted.
    assert narrow_schedule.range_hz == (150.0, 182.0)
    assert (_sup(narrow_schedule).distrust(estimate_hz=estimate, **GOOD) == "") is trusted


@pytest.mark.parametrize("check, at, inside, outside", [
    ("spread_hz", "spread_limit", 1.0, 1.0 + 1e-9),
    ("excitation", "min_excitation", 1e-6, 1e-6 * (1 - 1e-9)),
])
def test_each_watchdog_check_at_its_limit(narrow_schedule, check, at, inside, outside):
    spec = SupervisorSpec(**{at: 1.0 if check == "spread_hz" else 1e-6})
    sup = Supervisor(spec, schedule=narrow_schedule, period=T)
    args = {**GOOD, check: inside}
    assert sup.distrust(estimate_hz=166.0, **args) == ""  # at the limit: trusted
    assert sup.distrust(estimate_hz=166.0, **{**args, check: outside}) != ""
