"""The error-versus-margin trade-off, at reduced size."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gimbalstab.errors import ConfigError

from gimbalstab.analysis import run_metrics
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import pi_notch_fixed_gain
from gimbalstab.report.tradeoff import tradeoff_table, write_tradeoff
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.tuning import TuningSpec
from gimbalstab.tuning.lqg import LQGTuningSpec, design_with_weights
from gimbalstab.tuning.lqg_space import LQGSearchBox
from gimbalstab.tuning.search import make_spec
from gimbalstab.tuning.tradeoff import TradeoffSpec, refine, tradeoff
from tests.conftest import quiet_scenario
from gimbalstab.tuning.hinf_space import HinfSearchBox, hinf_design
from tests.tuning.test_lqg_tuner import closed_loop_radius, phase_margins_by_python_control

SPEC = TradeoffSpec(
    delays=(0.0,),
    gain_margins_db=(4.0, 8.0),
    lqg=LQGTuningSpec(control_weight_grid=(1e-5, 3e-5, 1e-4), process_noise_grid=(10.0, 50.0), input_noise_grid=(0.0,), duration=1.0),
    pi=TuningSpec(kp_grid=(2.0, 4.0, 6.0), corner_grid_hz=(8.0, 12.0), radius_grid=(0.99,), duration=1.0),
    test_seeds=(101,),
    test_duration=1.0,
    refine=False,
    lqg_box=LQGSearchBox(control_weight=(1e-5, 1e-4), process_noise_psd=(10.0, 50.0), input_noise_psd=(0.0, 0.0),
                         mode_weight=(0.0, 0.0)),
    starts=8,
    restarts=2,
    hinf_box=HinfSearchBox(sensitivity_bandwidth_hz=(3.0, 20.0), disturbance_weight=(1.0, 30.0)),
    hinf_starts=8,
)


@pytest.fixture(scope="module")
def points():
    return tradeoff(quiet_scenario(), SPEC)


def test_one_point_per_family_and_margin(points):
    assert sorted((p.family, p.gain_margin_db) for p in points) == [
        ("hinf", 4.0), ("hinf", 8.0), ("lqg", 4.0), ("lqg", 8.0), ("pi-notch", 4.0), ("pi-notch", 8.0)
    ]


def test_each_point_meets_its_demand(points):
    for p in points:
        assert p.found
        m = p.margins
        assert m["gain_margin_upper_db"] == "inf" or m["gain_margin_upper_db"] >= p.gain_margin_db
        assert m["gain_margin_lower_db"] == "-inf" or m["gain_margin_lower_db"] <= -p.gain_margin_db
        assert m["phase_margin_deg"] >= 40.0


def _form_of(point, scenario):
    """The design a point's parameters give, rebuilt here."""
    q = point.parameters
    if point.family == "hinf":
        return hinf_design(scenario, q).form()
    if point.family == "lqg":
        return design_with_weights(scenario, control_weight=q["control_weight"], process_noise=q["process_noise_psd"],
                                   input_noise=q["input_noise_psd"], mode_weight=q["mode_weight"],
                                   friction_rate=q["friction_rate"],
                                   ).controller()
    return pi_notch_fixed_gain(make_spec(scenario, SPEC.pi, kp=q["kp"], corner_hz=q["integral_corner_hz"],
                                         radius=q["notch_radius"]))


def test_each_point_is_the_design_its_parameters_give(points):
    # Independently of the tuner: the reference (NumPy) loop re-runs the training run of the
    # rebuilt design, and the split-ZOH loop of test_lqg_tuner checks its stability at the
    # demanded gain margin. (Before, this file checked that a stricter demand never trains
    # better, which tradeoff() guarantees by construction.)
    s = quiet_scenario()
    plant = sampled_plant(s)
    for p in points:
        form = _form_of(p, s)
        training = SPEC.lqg if p.family == "lqg" else SPEC.pi
        run = simulate(plant, FixedGainController(form, faults=None), duration=training.duration,
                       rng=np.random.default_rng(training.training_seed), engine="reference")
        rms = run_metrics(run, discard=s.simulation.discard, saturation=s.actuator.saturation).los_rate_rms
        assert rms == pytest.approx(p.training_rms, rel=1e-9), (p.family, p.gain_margin_db)
        g = 10 ** (p.gain_margin_db / 20)
        for gain in (1.0, 0.999 * g, 1 / (0.999 * g)):  # both ways: an H-infinity controller may be unstable
            assert closed_loop_radius(s, form, gain=gain) < 1.0, (p.family, p.gain_margin_db, gain)
        pms = phase_margins_by_python_control(s, form)
        assert pms and min(pms) >= SPEC.min_phase_margin_deg - 0.05, (p.family, p.gain_margin_db)


def test_without_refinement_each_pi_point_is_a_grid_point(points):
    # The search runs in log coordinates (log kp, log corner, log(1 - radius)); with refinement off
    # each demand's best is one of the grid's candidates, and the point must name its gains.
    pi = SPEC.pi
    for p in points:
        if p.family == "pi-notch":
            q = p.parameters
            assert min(abs(q["kp"] - k) for k in pi.kp_grid) < 1e-12 * q["kp"], q
            assert min(abs(q["integral_corner_hz"] - f) for f in pi.corner_grid_hz) < 1e-12 * q["integral_corner_hz"], q
            assert min(abs(q["notch_radius"] - r) for r in pi.radius_grid) < 1e-12, q


def test_outputs(points, tmp_path):
    written = write_tradeoff(points, SPEC, quiet_scenario(), tmp_path)
    assert {p.name for p in written} == {"tradeoff.png", "tradeoff.svg", "tradeoff.json", "tradeoff_table.txt"}
    doc = json.loads((tmp_path / "tradeoff.json").read_text())
    assert len(doc["points"]) == 6 and doc["settings"]["gain_margins_db"] == [4.0, 8.0]
    assert {p["family"] for p in doc["points"]} == {"lqg", "pi-notch", "hinf"}
    assert doc["settings"]["hinf_box"]["disturbance_weight"] == [1.0, 30.0]
    table = tradeoff_table(points)
    assert "PI / LQG" in table and "H-inf / LQG" in table and len(table.splitlines()) == 2 + 2


def test_refine_finds_the_minimum_of_a_bowl():
    x, r = refine(lambda x: (x[0] - 0.3) ** 2 + (x[1] + 0.2) ** 2, (0.0, 0.0), step=0.25, halvings=6, budget=200)
    assert r < 1e-4 and math.isclose(x[0], 0.3, abs_tol=0.02) and math.isclose(x[1], -0.2, abs_tol=0.02)


def test_refine_never_leaves_the_feasible_set():
    x, r = refine(lambda x: x[0] if x[0] >= 0 else math.inf, (1.0,), step=0.25, halvings=3, budget=50)
    assert x[0] >= 0 and r == x[0]


def test_envelope_takes_a_stricter_demands_better_design():
    from gimbalstab.tuning.tradeoff import TradeoffPoint, envelope

    loose = TradeoffPoint("lqg", 0.0, 3.0, True, training_rms=2.0, test_mean=2.1, parameters={"a": 1.0})
    strict = TradeoffPoint("lqg", 0.0, 6.0, True, training_rms=1.5, test_mean=1.6, parameters={"a": 2.0})
    none = TradeoffPoint("lqg", 0.0, 9.0, False)
    out = envelope([loose, strict, none])
    assert [p.gain_margin_db for p in out] == [3.0, 6.0, 9.0]
    assert out[0].parameters == {"a": 2.0} and out[0].test_mean == 1.6
    assert out[1] == strict and not out[2].found


def test_each_point_records_its_restarts(points):
    for p in points:
        r = p.restarts
        assert r["restarts"] >= 1 and r["best"] <= r["median"] <= r["worst"]
        # the stricter demand's best is among the looser demand's starts, so the envelope keeps each search's own best
        assert p.training_rms == pytest.approx(r["best"], rel=1e-12)
        assert r["converged"] == (r["restarts"] > 1 and (r["worst"] - r["best"]) / r["best"] <= 0.03)


def test_outputs_show_the_restart_spread(points, tmp_path):
    from gimbalstab.report.tradeoff import restart_table

    write_tradeoff(points, SPEC, quiet_scenario(), tmp_path)
    doc = json.loads((tmp_path / "tradeoff.json").read_text())
    assert all(set(p["restarts"]) >= {"best", "median", "worst", "converged"} for p in doc["points"])
    assert doc["settings"]["starts"] == 8 and doc["settings"]["hinf_starts"] == 8 and doc["settings"]["lqg_box"]["mode_weight"] == [0.0, 0.0]
    table = restart_table(points)
    assert len(table.splitlines()) == 2 + 6 and ("not converged" in table or "converged" in table)
    assert "search: restarts per demand" in (tmp_path / "tradeoff_table.txt").read_text()


def test_the_hinf_family_keeps_to_its_box(points):
    box = SPEC.hinf_box
    for p in points:
        if p.family == "hinf":
            assert all(getattr(box, n)[0] <= v <= getattr(box, n)[1] for n, v in p.parameters.items()), p.parameters


def test_families_are_checked():
    import dataclasses

    with pytest.raises(ConfigError, match="must be some of lqg, pi-notch, hinf") as e:
        dataclasses.replace(SPEC, families=("lqg", "mpc"))
    assert e.value.key == "families"
