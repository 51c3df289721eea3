"""The tuner: constraints hold, bad demands are named errors, designs round-trip through TOML, seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.config.designs import dumps_pi_design, load_pi_design, pi_design_from_dict, save_pi_design
from gimbalstab.design import pi_notch_fixed_gain
from gimbalstab.design.pi_notch import Notch, PINotchSpec
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.tuning import TuningSpec, evaluate_seeds, tune_pi_notch

SMALL = dict(kp_grid=(3.0, 4.0, 5.0), corner_grid_hz=(6.0, 12.0), radius_grid=(0.95, 0.99), duration=1.5,
             refine_halvings=1, max_evaluations=8)


@pytest.fixture(scope="module")
def tuned(brassboard):
    stages = []
    result = tune_pi_notch(brassboard, TuningSpec(**SMALL), progress=lambda s, f: stages.append((s, f)))
    return result, stages


def test_tuned_design_meets_the_margins_by_the_routine_of_record(brassboard, tuned):
    result, _ = tuned
    m = loop_margins(fixed_gain_loop(brassboard, pi_notch_fixed_gain(result.spec)))
    assert m.stable
    assert m.gain_margin_upper_db >= 6.0 and m.gain_margin_lower_db <= -6.0
    assert m.phase_margin_deg >= 40.0
    np.testing.assert_allclose(result.margins.phase_margin_deg, m.phase_margin_deg, rtol=1e-9)


def test_tuned_design_is_the_best_feasible_point_it_simulated(tuned):
    result, _ = tuned
    simulated = [c for c in result.candidates if c.feasible and not math.isnan(c.rms)]
    assert len(simulated) >= 3
    assert result.training_rms == min(c.rms for c in simulated)
    assert all(not c.feasible for c in result.candidates if math.isnan(c.rms))


def test_progress_reports_grid_and_refinement(tuned):
    _, stages = tuned
    names = {s for s, _ in stages}
    assert {"grid margins", "grid sims", "refine"} <= names
    assert all(0.0 <= f <= 1.0 for _, f in stages)


def test_gain_stabilisation_keeps_the_mode_band_below_minus_6_db(brassboard):
    t = TuningSpec(kp_grid=(1.0, 2.0, 3.0), corner_grid_hz=(4.0, 8.0), radius_grid=(0.3, 0.6), duration=1.0,
                   refine_halvings=0, gain_stabilise=True)
    result = tune_pi_notch(brassboard, t)
    loop = fixed_gain_loop(brassboard, pi_notch_fixed_gain(result.spec))
    (lo, hi), = t.mode_bands(brassboard)
    assert (lo, hi) == (150.0, 182.0)  # 166 Hz -+ 16 Hz
    band = np.linspace(lo, hi, 2000)
    assert 20 * np.log10(np.max(np.abs(loop.response(band)))) <= -6.0 + 0.05  # screen grid is 400 points


def test_impossible_margin_demand_is_a_design_error_naming_the_closest_point(brassboard):
    with pytest.raises(DesignError, match=r"no PI \+ notch on the coarse grid meets GM >= 40 dB .*closest is Kp"):
        tune_pi_notch(brassboard, TuningSpec(**{**SMALL, "min_gain_margin_db": 40.0}))


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(min_phase_margin_deg=200.0), r"min_phase_margin_deg: must lie in \[0, 180\)"),
        (dict(min_gain_margin_db=-3.0), r"min_gain_margin_db"),
        (dict(radius_grid=(0.5, 1.0)), r"radius_grid: pole radius must lie in \(0, 1\)"),
        (dict(kp_grid=()), r"kp_grid: must not be empty"),
    ],
)
def test_bad_tuning_spec_is_a_config_error(kw, match):
    with pytest.raises(ConfigError, match=match):
        TuningSpec(**kw)


def test_notch_above_nyquist_is_rejected_before_any_work(brassboard):
    with pytest.raises(ConfigError, match=r"notches\[0\]\.frequency_hz: .*Nyquist"):
        tune_pi_notch(brassboard, TuningSpec(**{**SMALL, "notch_frequencies_hz": (250.0,)}))


def test_design_round_trips_through_toml(tmp_path):
    spec = PINotchSpec(kp=4.123456789012345, integral_corner_hz=11.5, period=0.0025, saturation=10.0, tracking_time=0.02,
                       notches=(Notch(frequency_hz=166.0, radius=0.987654321), Notch(frequency_hz=120.0, radius=0.5)))
    path = save_pi_design(tmp_path / "d.toml", spec, tuning={"rms": 1.2e-3, "gm": math.inf, "sub": {"x": [1.0, 2.0]}})
    assert load_pi_design(path) == spec


def test_shipped_design_loads():
    spec = load_pi_design()
    assert spec.notches and spec.notches[0].frequency_hz == 166.0


@pytest.mark.parametrize(
    "doc, match",
    [
        ({}, r"pi_notch: required table is missing"),
        ({"pi_notch": {"kp": 1.0, "integral_corner_hz": 1.0, "period": 0.0025}}, r"pi_notch\.saturation: required key"),
        ({"pi_notch": {"kp": 1.0, "integral_corner_hz": 1.0, "period": 0.0025, "saturation": 10.0, "gain": 2}},
         r"pi_notch\.gain: unknown key"),
        ({"pi_notch": {"kp": 1.0, "integral_corner_hz": 1.0, "period": 0.0025, "saturation": 10.0,
                       "notches": [{"frequency_hz": 166.0, "radius": 1.5}]}}, r"pi_notch\.notches\[0\]\.radius: pole radius"),
        ({"pi_notch": {"kp": 1.0, "integral_corner_hz": 1.0, "period": 0.0025, "saturation": 10.0,
                       "notches": [{"frequency_hz": 300.0, "radius": 0.5}]}}, r"pi_notch\.notches\[0\]\.frequency_hz: .*Nyquist"),
        ({"pi_notch": {"kp": "big", "integral_corner_hz": 1.0, "period": 0.0025, "saturation": 10.0}}, r"pi_notch\.kp: must be a number"),
    ],
)
def test_bad_design_file_names_the_key(doc, match):
    with pytest.raises(ConfigError, match=match):
        pi_design_from_dict(doc)


def test_dumps_writes_inf_as_toml_inf():
    spec = PINotchSpec(kp=1.0, integral_corner_hz=1.0, period=0.0025, saturation=10.0)
    assert "gm = inf" in dumps_pi_design(spec, tuning={"gm": math.inf})


def test_evaluation_uses_distinct_test_seeds_and_reports_spread(brassboard):
    spec = PINotchSpec(kp=3.0, integral_corner_hz=8.0, period=0.0025, saturation=10.0,
                       notches=(Notch(frequency_hz=166.0, radius=0.99),))
    form = pi_notch_fixed_gain(spec)
    ev = evaluate_seeds(form, scenario=brassboard, seeds=(11, 12, 13), duration=1.5, training_seed=1)
    assert ev.rms.shape == (3,) and len(set(ev.rms)) == 3  # different seeds, different runs
    np.testing.assert_allclose(ev.mean, np.mean(ev.rms), rtol=1e-15)
    np.testing.assert_allclose(ev.std, np.std(ev.rms, ddof=1), rtol=1e-15)
    with pytest.raises(ConfigError, match=r"seeds: test seeds must differ from the training seed 1"):
        evaluate_seeds(form, scenario=brassboard, seeds=(1, 2), duration=1.5, training_seed=1)
