"""The trade-off's edges: its file names, its selection rules (envelope, best_by) and its spec's checks.

No search runs here: the points are built by hand, so each rule is seen on a case whose answer is
known, and each check of :class:`TradeoffSpec` is tried on both sides of its boundary.
"""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.tuning.tradeoff import TradeoffPoint, TradeoffSpec, best_by, design_file_name, envelope, with_sensors
from tests.conftest import quiet_scenario

SPEC = TradeoffSpec(delays=(0.0,))


# --- design file names: `design --from-tradeoff` finds a point's file by this name -------------------------


def test_design_file_name_is_the_documented_one():
    # the docstring's example: a 1 ms delay and a 6 dB demand, LOS gyro alone (the default)
    assert design_file_name("lqg", delay=0.001, gain_margin_db=6.0) == "lqg_delay1ms_gm6dB.toml"
    assert design_file_name("lqg", delay=0.001, gain_margin_db=6.0, sensors="gyro") == "lqg_delay1ms_gm6dB.toml"


def test_design_file_name_tags_the_base_gyro():
    assert design_file_name("hinf", delay=0.001, gain_margin_db=6.0, sensors="gyro+base") == "hinf_base_delay1ms_gm6dB.toml"


def test_design_file_name_writes_the_delay_in_ms():
    # delay * 1e3 to %g: 2.5 ms (half the brassboard's period T = 2.5 ms is 1.25 ms), 0 s is "0ms"
    assert design_file_name("pi-notch", delay=0.0025, gain_margin_db=4.5) == "pi-notch_delay2.5ms_gm4.5dB.toml"
    assert design_file_name("pi-notch", delay=0.00125, gain_margin_db=10.0) == "pi-notch_delay1.25ms_gm10dB.toml"
    assert design_file_name("lqg", delay=0.0, gain_margin_db=3.0) == "lqg_delay0ms_gm3dB.toml"


def test_a_found_point_names_its_design_file_and_a_missing_one_none():
    p = TradeoffPoint("lqg", 0.0025, 6.0, True, training_rms=1e-3, sensors="gyro+base")
    assert p.design_file == "designs/lqg_base_delay2.5ms_gm6dB.toml"
    assert dataclasses.replace(p, found=False).design_file is None


# --- to_dict: the JSON of a point, where NaN (not found) is null ------------------------------------------


def test_to_dict_writes_nan_as_null_and_keeps_numbers():
    missing = TradeoffPoint("lqg", 0.0, 9.0, False).to_dict()
    assert missing["training_rms"] is None and missing["test_mean"] is None and missing["test_std"] is None
    json.dumps(missing, allow_nan=False)  # strict JSON: no NaN token
    found = TradeoffPoint("lqg", 0.0, 6.0, True, training_rms=1.5e-3, test_mean=1.6e-3, test_std=0.0).to_dict()
    assert found["training_rms"] == 1.5e-3 and found["test_mean"] == 1.6e-3 and found["test_std"] == 0.0
    assert found["delay"] == 0.0 and found["found"] is True and found["sensors"] == "gyro"


# --- envelope: each demand's point is the best at that demand or a stricter one ---------------------------


def _p(gm: float, rms: float | None, **kw) -> TradeoffPoint:
    if rms is None:
        return TradeoffPoint("lqg", 0.0, gm, False, **kw)
    return TradeoffPoint("lqg", 0.0, gm, True, training_rms=rms, test_mean=rms, parameters={"from": gm}, **kw)


def test_envelope_keeps_a_looser_demands_own_better_design():
    # the loose demand's own design is better than the strict one's: it stays
    loose, strict = _p(3.0, 1.0), _p(6.0, 2.0)
    assert envelope([loose, strict]) == [loose, strict]


def test_envelope_counts_an_equal_demand_as_stricter():
    # two points at one demand (>= is inclusive): both report the better one, at their own demand
    a, b = _p(6.0, 2.0), _p(6.0, 1.0)
    out = envelope([a, b])
    assert [q.parameters for q in out] == [{"from": 6.0}, {"from": 6.0}] and all(q.training_rms == 1.0 for q in out)


def test_envelope_ignores_points_not_found_and_keeps_them():
    # a stricter demand nothing met neither replaces a looser one's design nor is replaced
    loose, none = _p(3.0, 2.0), _p(9.0, None)
    assert envelope([loose, none]) == [loose, none]
    assert envelope([none, loose]) == [none, loose]  # in the spec's order of demands, whatever it is
    # a looser demand nothing met (which cannot happen from one search) takes the stricter one's design
    out = envelope([_p(3.0, None), _p(6.0, 1.0)])
    assert out[0].found and out[0].gain_margin_db == 3.0 and out[0].parameters == {"from": 6.0}


def test_envelope_takes_the_least_rms_among_all_stricter_demands():
    pts = [_p(3.0, 3.0), _p(5.0, 2.0), _p(7.0, 1.0), _p(9.0, 4.0)]
    out = envelope(pts)
    assert [q.gain_margin_db for q in out] == [3.0, 5.0, 7.0, 9.0]
    assert [q.parameters["from"] for q in out] == [7.0, 7.0, 7.0, 9.0]


def test_envelope_chooses_on_the_training_runs_not_the_test_seeds():
    # The test seeds are kept apart from the choice: a stricter design that is worse in training and
    # better on the test seeds does not replace the looser demand's own.
    loose = TradeoffPoint("lqg", 0.0, 3.0, True, training_rms=1.0e-3, test_mean=1.2e-3, parameters={"from": 3.0})
    strict = TradeoffPoint("lqg", 0.0, 6.0, True, training_rms=1.1e-3, test_mean=1.1e-3, parameters={"from": 6.0})
    assert envelope([loose, strict]) == [loose, strict]
    # and the other way round, a stricter design better in training replaces it, whatever its test mean
    strict = dataclasses.replace(strict, training_rms=0.9e-3, test_mean=1.3e-3)
    assert [q.parameters["from"] for q in envelope([loose, strict])] == [6.0, 6.0]


# --- best_by: a point by family, delay, demand and sensor set ---------------------------------------------


def _grid() -> list[TradeoffPoint]:
    out = []
    for sensors in ("gyro", "gyro+base"):
        for family in ("lqg", "hinf"):
            for delay in (0.0, 0.001):
                for gm in (3.0, 6.0):
                    out.append(TradeoffPoint(family, delay, gm, True, training_rms=1.0, sensors=sensors,
                                             parameters={"id": float(len(out))}))
    return out


def test_best_by_picks_the_one_point_matching_every_field():
    pts = _grid()
    for p in pts:
        assert best_by(pts, family=p.family, delay=p.delay, gain_margin_db=p.gain_margin_db, sensors=p.sensors) is p
    # the sensors default to the LOS gyro alone
    q = best_by(pts[::-1], family="hinf", delay=0.001, gain_margin_db=6.0)
    assert q.sensors == "gyro" and (q.family, q.delay, q.gain_margin_db) == ("hinf", 0.001, 6.0)


def test_best_by_refuses_a_point_not_there_naming_it():
    pts = [p for p in _grid() if not (p.family == "lqg" and p.delay == 0.001 and p.gain_margin_db == 6.0 and p.sensors == "gyro")]
    with pytest.raises(ConfigError, match=r"no trade-off point for lqg at delay 0\.001 s and GM 6\.0 dB"):
        best_by(pts, family="lqg", delay=0.001, gain_margin_db=6.0)
    with pytest.raises(ConfigError, match="no trade-off point for pi-notch"):
        best_by(pts, family="pi-notch", delay=0.0, gain_margin_db=3.0, sensors="gyro")


# --- with_sensors -----------------------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")  # the preset's mode near Nyquist
def test_with_sensors_turns_the_base_gyro_on_and_off():
    s = quiet_scenario()
    on = with_sensors(s, "gyro+base")
    assert on.base_gyro.enabled and not with_sensors(on, "gyro").base_gyro.enabled
    with pytest.raises(ConfigError, match=r"must be one of gyro, gyro\+base, found 'base'") as e:
        with_sensors(s, "base")
    assert e.value.key == "sensors"


# --- TradeoffSpec's checks, each with the key it names ----------------------------------------------------


def _refused(key: str, match: str, **change) -> None:
    with pytest.raises(ConfigError, match=match) as e:
        dataclasses.replace(SPEC, **change)
    assert e.value.key == key


def test_the_default_spec_is_valid():
    assert SPEC.families == ("lqg", "pi-notch", "hinf") and SPEC.sensors == ("gyro",)


def test_families_none_or_unknown_are_refused():
    _refused("families", r"must be some of lqg, pi-notch, hinf, found none$", families=())
    _refused("families", r"found lqg, mpc$", families=("lqg", "mpc"))
    assert dataclasses.replace(SPEC, families=("hinf",)).families == ("hinf",)


def test_sensors_none_unknown_or_repeated_are_refused():
    _refused("sensors", r"must be some of gyro, gyro\+base, found none$", sensors=())
    _refused("sensors", r"found gyro, base$", sensors=("gyro", "base"))
    _refused("sensors", r"found gyro, gyro$", sensors=("gyro", "gyro"))
    assert dataclasses.replace(SPEC, sensors=("gyro+base", "gyro")).sensors == ("gyro+base", "gyro")


@pytest.mark.parametrize("margins", [(), (-1e-9,), (6.0, math.nan), (math.inf,), (3.0, -3.0)])
def test_gain_margins_must_be_finite_and_not_negative(margins):
    _refused("gain_margins_db", r"must be a non-empty list of numbers >= 0 dB, found", gain_margins_db=margins)


def test_a_zero_gain_margin_demand_is_allowed():
    assert dataclasses.replace(SPEC, gain_margins_db=(0.0, 6.0)).gain_margins_db == (0.0, 6.0)


def test_at_least_one_delay():
    _refused("delays", r"^delays: need at least one delay$", delays=())


@pytest.mark.parametrize("pm", [-1e-9, 180.0, math.nan])
def test_phase_margin_demand_out_of_range_is_refused(pm):
    _refused("min_phase_margin_deg", r"must lie in \[0, 180\) deg, found", min_phase_margin_deg=pm)


@pytest.mark.parametrize("pm", [0.0, 179.999])
def test_phase_margin_demand_at_its_range_is_allowed(pm):
    assert dataclasses.replace(SPEC, min_phase_margin_deg=pm).min_phase_margin_deg == pm


@pytest.mark.parametrize("step", [0.0, -0.5, math.nan, math.inf])
def test_refine_step_must_be_finite_and_positive(step):
    _refused("refine_step", r"must be > 0, found", refine_step=step)


def test_a_small_refine_step_is_allowed():
    assert dataclasses.replace(SPEC, refine_step=1e-6).refine_step == 1e-6


@pytest.mark.parametrize("name", ["starts", "restarts", "refine_budget", "lqg_refine_budget", "polish_budget",
                                  "hinf_starts", "hinf_refine_budget"])
def test_counts_must_be_at_least_one(name):
    _refused(name, r"must be >= 1, found 0$", **{name: 0})
    assert getattr(dataclasses.replace(SPEC, **{name: 1}), name) == 1  # 1 = 2^0 for the Sobol counts too


@pytest.mark.parametrize("name", ["starts", "hinf_starts"])
def test_sobol_counts_must_be_powers_of_two(name):
    _refused(name, r"must be a power of two \(a Sobol sequence's balance\), found 12$", **{name: 12})
    _refused(name, r"found 3$", **{name: 3})
    assert getattr(dataclasses.replace(SPEC, **{name: 16}), name) == 16


@pytest.mark.parametrize("name", ["starts", "hinf_starts"])
def test_sobol_counts_are_bounded_above(name):
    from gimbalstab.tuning.tradeoff import MAX_STARTS

    _refused(name, rf"must be at most {MAX_STARTS} \(each start is a design and its margins\), found {2 * MAX_STARTS}$",
             **{name: 2 * MAX_STARTS})
    assert getattr(dataclasses.replace(SPEC, **{name: MAX_STARTS}), name) == MAX_STARTS


def test_gain_margin_demands_are_bounded_above():
    from gimbalstab.tuning.tradeoff import MAX_GAIN_MARGIN_DB

    _refused("gain_margins_db", r"each must be at most 60 dB \(a loop gain that may grow 1000 times\), found 60\.001$",
             gain_margins_db=(6.0, MAX_GAIN_MARGIN_DB + 0.001))
    assert dataclasses.replace(SPEC, gain_margins_db=(MAX_GAIN_MARGIN_DB,)).gain_margins_db == (60.0,)
