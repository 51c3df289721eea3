"""The self-tuner's edges: the supervisor's return after a fallback, its log, and its watchdog's first samples."""

from __future__ import annotations

import pytest

from gimbalstab.selftune import Supervisor, SupervisorSpec
from gimbalstab.selftune.supervisor import Switch

T = 0.0025
GOOD = {"spread_hz": 0.5, "excitation": 1.0, "innovation": 1.0, "reference_innovation": 1.0}


def _sup(schedule, **spec) -> Supervisor:
    return Supervisor(SupervisorSpec(**spec), schedule=schedule, period=T)


# --- supervisor ---------------------------------------------------------------------------------------------


def test_after_a_fallback_the_return_waits_the_whole_return_time_again(narrow_schedule):
    # return_time = 0.05 s = 20 samples of T: the scheduled LQG acts at the 20th trusted sample, the first
    # time from the start and again after a fallback (the trust counted before the fallback is forgotten)
    sup = _sup(narrow_schedule, return_time=0.05)
    first = [sup.update(estimate_hz=166.0, **GOOD) for _ in range(20)]
    assert first == ["fallback"] * 19 + ["scheduled"]
    assert sup.update(estimate_hz=166.0, **{**GOOD, "spread_hz": 5.0}) == "fallback"  # sample 20
    again = [sup.update(estimate_hz=166.0, **GOOD) for _ in range(20)]  # samples 21 to 40
    assert again == ["fallback"] * 19 + ["scheduled"]
    assert [(w.to, w.time) for w in sup.switches] == [("scheduled", pytest.approx(19 * T, rel=1e-12)),
                                                      ("fallback", pytest.approx(20 * T, rel=1e-12)),
                                                      ("scheduled", pytest.approx(40 * T, rel=1e-12))]


def test_a_switch_logs_the_scheduled_frequency(narrow_schedule):
    # with a rate limit no step reaches, the scheduled frequency is the (clamped) estimate at once
    sup = _sup(narrow_schedule, rate_limit=1e6, return_time=T)
    assert sup.update(estimate_hz=158.0, **GOOD) == "scheduled"
    assert sup.update(estimate_hz=170.0, **{**GOOD, "excitation": 0.0}) == "fallback"
    assert [(w.to, w.frequency_hz) for w in sup.switches] == [("scheduled", 158.0), ("fallback", 170.0)]


def test_a_switch_writes_its_four_fields_by_their_names():
    # the report's JSON of a self-tuning run lists its switches by these names (docs/selftune.md)
    w = Switch(time=0.25, to="fallback", reason="spread 5 Hz", frequency_hz=158.0)
    assert w.to_dict() == {"time": 0.25, "to": "fallback", "reason": "spread 5 Hz", "frequency_hz": 158.0}
    assert Switch(**w.to_dict()) == w


@pytest.mark.parametrize("innovation", [0.0, 1.0])
def test_no_reference_innovation_yet_leaves_the_ratio_at_one(narrow_schedule, innovation):
    # until the bank's best filter has had any innovation there is nothing to compare with: the ratio is 1
    # (as good as the best model), not 0 / 0 or x / 0
    sup = _sup(narrow_schedule, return_time=T)
    mode = sup.update(estimate_hz=166.0, **{**GOOD, "innovation": innovation, "reference_innovation": 0.0})
    assert sup.innovation_ratio == 1.0 and mode == "scheduled"
