"""End to end at the defaults (20 s, seed 1): the paper's Sec. V claims, and the output contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gimbalstab.report import reproduce, write_reproduction
from gimbalstab.report.pipeline import reproduction_figures
from tests.conftest import quiet_scenario


@pytest.fixture(scope="module")
def rep(brassboard):
    return reproduce(brassboard)


def test_lqg_los_rate_rms_at_most_1p2_mrad_s(rep):
    assert rep.summary["lqg"]["los_rate_rms"] <= 1.2e-3


def test_no_control_over_lqg_ratio_at_least_40(rep):
    assert rep.summary["improvement_rms"] >= 40.0


def test_friction_estimate_correlation_at_least_0p9(rep):
    assert rep.summary["friction_estimate"]["correlation"] >= 0.9


def test_step_settles_within_50_ms_with_less_than_15_percent_overshoot(rep):
    st = rep.summary["step"]
    assert st["settling_time"] <= 0.050
    assert st["overshoot"] < 0.15
    np.testing.assert_allclose(st["command"], 0.4365, rtol=1e-12)  # docs/model.md, reading 5


def test_step_run_has_no_base_motion_or_noise_but_has_friction(rep):
    s = rep.step
    assert np.all(s.base_rate == 0.0)
    np.testing.assert_allclose(s.gyro_output, -(s.measurement / 10.0 - s.command), rtol=0, atol=1e-15)
    assert np.max(np.abs(s.friction)) == pytest.approx(4.47, rel=1e-12)


def test_lqg_and_no_control_see_the_same_base_motion(rep):
    np.testing.assert_array_equal(rep.lqg.base_rate, rep.no_control.base_rate)


def test_summary_json_contract(rep, tmp_path):
    written = write_reproduction(rep, tmp_path)
    d = json.loads((tmp_path / "summary.json").read_text())
    for run in ("lqg", "no_control"):
        assert {"los_rate_rms", "los_rate_peak", "gyro_output_rms", "control_rms", "saturation_fraction"} <= set(d[run])
    assert set(d["friction_estimate"]) == {"rms_error", "correlation"}
    assert {"command", "rise_time", "overshoot", "settling_time"} <= set(d["step"])
    assert {"duration", "seed", "substeps", "eps", "version"} <= set(d["settings"])
    assert d["settings"]["duration"] == 20.0 and d["settings"]["seed"] == 1
    assert d["paper"]["improvement_rms"] == 40.0
    assert d["improvement_rms"] == pytest.approx(d["no_control"]["los_rate_rms"] / d["lqg"]["los_rate_rms"])
    names = {p.name for p in written}
    for stem in ("fig3_los_rate", "fig4_control", "fig5_with_without_control", "fig6_friction_estimate",
                 "fig7_friction", "fig8_step"):
        assert f"{stem}.png" in names and f"{stem}.svg" in names
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000
    table = (tmp_path / "table.txt").read_text()
    assert "Fig. 5" in table and "Fig. 8" in table


def test_every_figure_labels_its_axes(rep):
    for name, fig in reproduction_figures(rep).items():
        for ax in fig.axes:
            assert ax.get_ylabel(), name
            assert "(" in ax.get_ylabel(), f"{name}: y label without a unit"
        assert "(" in fig.axes[-1].get_xlabel(), f"{name}: x label without a unit"


def test_changed_mode_frequency_flows_through_design_and_simulation(rep):
    """A 150 Hz bending mode must change the gains and the results: no preset value is hard-coded."""
    changed = reproduce(quiet_scenario(gimbal={"mode_frequency_hz": 150.0}, simulation={"duration": 2.0}))
    base = reproduce(quiet_scenario(simulation={"duration": 2.0}))
    assert not np.allclose(changed.design.G, base.design.G, rtol=1e-6)
    assert not np.allclose(changed.design.K, base.design.K, rtol=1e-6)
    assert changed.summary["lqg"]["los_rate_rms"] != base.summary["lqg"]["los_rate_rms"]
    assert changed.summary["step"]["settling_time"] != base.summary["step"]["settling_time"]
    # The same base motion and noise drive both (seed 1): the difference is the plant.
    np.testing.assert_array_equal(changed.lqg.base_rate, base.lqg.base_rate)


@pytest.fixture(scope="module")
def short_base():
    return reproduce(quiet_scenario(simulation={"duration": 1.0}))


def _short(**overrides):
    return reproduce(quiet_scenario(**overrides, simulation={"duration": 1.0}))


def test_the_torque_constant_scales_the_control_inversely(short_base):
    # The LQG is designed on the model with the new K_T, so it asks for the same torque: u scales
    # as 1/K_T (38 -> 30 in-oz/A: x 1.267), and the LOS rate stays where it was (within 1 %).
    changed = _short(actuator={"torque_constant": 30.0})
    b, c = short_base.summary["lqg"], changed.summary["lqg"]
    assert c["control_rms"] / b["control_rms"] == pytest.approx(38.0 / 30.0, rel=0.01)
    assert c["los_rate_rms"] / b["los_rate_rms"] == pytest.approx(1.0, abs=0.01)


def test_a_heavier_control_weight_asks_for_less_control(short_base):
    # R_u x 10: the LQR trades LOS rate for control, so the control rms falls; on the brassboard
    # the friction, not the regulator, sets the LOS rate, which moves by under 1 %.
    changed = _short(regulator={"control_weight": 1e-6})
    b, c = short_base.summary["lqg"], changed.summary["lqg"]
    assert c["control_rms"] < b["control_rms"]
    assert c["los_rate_rms"] / b["los_rate_rms"] == pytest.approx(1.0, abs=0.01)


def test_the_estimators_process_noise_reaches_the_design(short_base):
    # Q x 2: a faster friction estimate, K on the friction state larger; the LOS rate moves by
    # under 5 % (the estimate already follows the friction closely).
    from gimbalstab.design import design_scenario

    changed = _short(estimator={"process_noise_psd": 500.0})
    fast, slow = design_scenario(changed.scenario), design_scenario(short_base.scenario)
    i = fast.plant.states.friction
    assert abs(fast.K[i]) > abs(slow.K[i])
    ratio = changed.summary["lqg"]["los_rate_rms"] / short_base.summary["lqg"]["los_rate_rms"]
    assert ratio != 1.0 and ratio == pytest.approx(1.0, abs=0.05)


def test_the_substep_count_reaches_the_simulator(short_base):
    # The base-motion drive is drawn per substep, so another count is another realisation:
    # its effect on the rms is noise (docs/substeps.md), and what is checked is that it is used.
    changed = _short(sampling={"substeps": 16})
    assert changed.lqg.meta["substeps"] == 16 and short_base.lqg.meta["substeps"] == 64
    assert changed.summary["lqg"]["los_rate_rms"] != short_base.summary["lqg"]["los_rate_rms"]


@pytest.mark.parametrize(
    ("table", "key", "value", "preset", "power"),
    [
        # The LOS-rate error is a sum of parts driven by the friction (in proportion to T_o),
        # by the gyro noise (to the square root of its PSD) and by the base motion (to its
        # gain). Scaling one source by s scales the total rms by a factor between 1 and s,
        # the other parts staying as they were.
        ("friction", "coulomb_torque", 2.0, 4.47, 1.0),
        ("gyro_noise", "psd", 2e-6, 5e-7, 0.5),
        ("base_motion", "gain", 1.5e-2, 0.766e-2, 1.0),
    ],
)
def test_scaling_one_disturbance_moves_the_rms_its_way_and_by_less_than_it(table, key, value, preset, power):
    base = reproduce(quiet_scenario(simulation={"duration": 1.0}))
    assert getattr(getattr(base.scenario, table), key) == preset
    changed = reproduce(quiet_scenario(**{table: {key: value}}, simulation={"duration": 1.0}))
    ratio = changed.summary["lqg"]["los_rate_rms"] / base.summary["lqg"]["los_rate_rms"]
    scale = (value / preset) ** power
    low, high = sorted((1.0, scale))
    assert low < ratio < high, (ratio, scale)


def test_summary_carries_the_paper_designs_margins(rep):
    m = rep.summary["margins"]
    assert m["stable"] and m["delay_margin_s"] < 2.5e-3  # fragile: under one sample of delay
    from gimbalstab.report.tables import claims_table

    assert "FRAGILE" in claims_table(rep.summary)


def test_claims_table_prints_a_loop_without_crossing(rep):
    # A very fast sampler (sampling.period = 1e-6 s) has no gain crossover, so an
    # infinite delay margin, which the summary stores as "inf"; the table used to crash.
    from gimbalstab.report.tables import claims_table

    summary = {**rep.summary, "margins": {**rep.summary["margins"], "delay_margin_s": "inf"}}
    row = next(line for line in claims_table(summary).splitlines() if "robustness" in line)
    assert "delay margin inf ms" in row
    assert f"PM {rep.summary['margins']['phase_margin_deg']:.1f} deg" in row
