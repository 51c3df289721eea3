"""The friction study: one row per law, the LQG against no control, study.json, figures, bad input.

Runs are short (1.5 s) so the module stays a few seconds; the verdict of record is the 20 s
run quoted in the README.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.figure import Figure

from gimbalstab.config.designs import load_pi_design
from gimbalstab.controllers import PaperLQG
from gimbalstab.design import design_scenario
from gimbalstab.design.pi_notch import PINotchSpec
from gimbalstab.errors import ConfigError
from gimbalstab.params_library import FRICTION_LAWS
from gimbalstab.report.study import (
    check_laws,
    friction_study,
    law_scenario,
    parse_laws,
    study_figures,
    study_summary,
    study_table,
    write_study,
)
from gimbalstab.sim import sampled_plant, simulate
from tests.conftest import quiet_scenario

DURATION = 1.5


@pytest.fixture(scope="module")
def study():
    return friction_study(quiet_scenario(simulation={"duration": DURATION, "seed": 3}), load_pi_design())


def test_one_row_per_law_in_order_with_its_relative_rate(study):
    assert [r["law"] for r in study.rows] == list(FRICTION_LAWS)
    rates = {r["law"]: r["relative_rate"] for r in study.rows}
    assert rates.pop("karnopp") == "bearing"
    assert set(rates.values()) == {"los"}  # the preset's rate for every other law
    for law, r in zip(FRICTION_LAWS, study.laws):
        assert r.scenario.friction.law == law
        assert set(r.runs) == {"no_control", "pi_notch", "lqg"}
        assert len(r.runs["lqg"].time) == round(DURATION / 0.0025)


def test_the_lqg_beats_no_control_under_every_law(study):
    for r in study.rows:
        assert not r["lqg"]["diverged"], r["law"]
        assert r["lqg"]["los_rate_rms"] < r["no_control"]["los_rate_rms"], r["law"]
        assert r["none_over_lqg"] > 1.0 and r["lqg_beats_none"], r["law"]


def test_ratios_and_estimate_metrics_are_those_of_the_runs(study):
    for r in study.rows:
        np.testing.assert_allclose(r["none_over_lqg"], r["no_control"]["los_rate_rms"] / r["lqg"]["los_rate_rms"],
                                   rtol=1e-12)
        np.testing.assert_allclose(r["lqg_over_pi"], r["lqg"]["los_rate_rms"] / r["pi_notch"]["los_rate_rms"],
                                   rtol=1e-12)
    for law in study.laws:  # the estimate metrics against a direct computation from the LQG run
        fe = law.row["friction_estimate"]
        run = law.runs["lqg"]
        keep = run.time >= study.scenario.simulation.discard - 1e-12
        est, act = run.friction_estimate[keep], run.friction[keep]
        d_est, d_act = est - est.mean(), act - act.mean()
        pearson = float(np.sum(d_est * d_act) / np.sqrt(np.sum(d_est**2) * np.sum(d_act**2)))
        np.testing.assert_allclose(fe["correlation"], pearson, rtol=1e-9)
        np.testing.assert_allclose(fe["rms_error"], np.sqrt(np.mean((est - act) ** 2)), rtol=1e-12)
        assert fe["correlation"] > 0.0, law.law  # the estimate follows the friction, not against it
    # the laws share every random stream, so the uncontrolled base rate is the same in every row
    base = [r.runs["no_control"].base_rate for r in study.laws]
    for b in base[1:]:
        np.testing.assert_array_equal(b, base[0])


def test_each_row_runs_its_own_law(study):
    by_law = {r.law: r for r in study.laws}
    To = study.scenario.friction.coulomb_torque
    peak = {law: float(np.nanmax(np.abs(r.runs["lqg"].friction))) for law, r in by_law.items()}
    np.testing.assert_allclose(peak["coulomb"], To, rtol=1e-12)  # smoothed Coulomb never leaves ±T_o
    for law in ("coulomb_viscous", "stribeck", "lugre", "karnopp"):  # viscous terms or breakaway above T_o
        assert peak[law] > 1.02 * To, law
    assert peak["dahl"] <= To * (1 + 1e-12)  # Dahl's torque is bounded by T_c
    k = by_law["karnopp"]
    Ts = k.scenario.friction.karnopp.breakaway_torque
    lqg = k.runs["lqg"]
    band = np.abs(lqg.substep_relative_rate) < k.scenario.friction.karnopp.zero_rate_band
    assert np.any(band) and np.all(np.abs(lqg.substep_friction[band]) <= Ts * (1 + 1e-12))
    assert np.max(np.abs(lqg.substep_friction)) > To


def test_the_table_has_a_line_per_law(study):
    text = study_table(study.rows)
    lines = text.splitlines()
    assert lines[0].split()[:5] == ["law", "rate", "none", "PI+notch", "LQG"]
    body = [line for line in lines[2:] if line.split() and line.split()[0] in FRICTION_LAWS]
    assert [line.split()[0] for line in body] == list(FRICTION_LAWS)
    karnopp = next(line for line in body if line.startswith("karnopp"))
    assert karnopp.split()[1] == "bearing"


def test_study_json_and_figures_are_written(study, tmp_path):
    written = write_study(study, tmp_path)
    d = json.loads((tmp_path / "study.json").read_text())
    assert [r["law"] for r in d["laws"]] == list(FRICTION_LAWS)
    assert d["settings"]["duration"] == DURATION and d["settings"]["seed"] == 3
    assert d["lqg_beats_none_everywhere"] is True and d["lqg_loses_to_none"] == []
    np.testing.assert_allclose(d["laws"][0]["lqg"]["los_rate_rms"], study.rows[0]["lqg"]["los_rate_rms"], rtol=1e-15)
    assert d["laws"][1]["parameters"]["viscous_coefficient"] == 5.0  # the preset's default level
    for law in FRICTION_LAWS:
        assert (tmp_path / f"friction_{law}.png").stat().st_size > 20_000
    assert (tmp_path / "friction_summary.png").stat().st_size > 20_000
    assert tmp_path / "study_table.txt" in written
    assert study_summary(study) == d


def test_figures_are_figures_keyed_by_law(study):
    figs = study_figures(study)
    assert set(figs) == {f"friction_{law}" for law in FRICTION_LAWS} | {"friction_summary"}
    assert all(isinstance(f, Figure) for f in figs.values())
    assert len(figs["friction_dahl"].axes) == 4


def test_law_scenario_keeps_the_base_rate_except_for_karnopp():
    base = quiet_scenario(friction={"relative_rate": "bearing"})
    assert law_scenario(base, "dahl").friction.relative_rate == "bearing"
    los = quiet_scenario()
    s = law_scenario(los, "karnopp")
    assert (s.friction.law, s.friction.relative_rate) == ("karnopp", "bearing")
    assert law_scenario(los, "stribeck").friction.relative_rate == "los"
    assert s.gimbal == los.gimbal and s.simulation == los.simulation


@pytest.mark.parametrize(
    "text, match",
    [
        ("coulomb,bogus", r"laws: unknown friction law 'bogus'; expected some of coulomb, coulomb_viscous"),
        ("dahl,dahl", r"laws: friction law 'dahl' is given more than once"),
        (" , ", r"laws: needs at least one friction law"),
    ],
)
def test_bad_law_lists_are_config_errors(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_laws(text)


def test_law_lists_parse():
    assert parse_laws(None) == FRICTION_LAWS
    assert parse_laws("lugre, karnopp") == ("lugre", "karnopp")
    with pytest.raises(ConfigError, match="unknown friction law 'Coulomb'"):
        check_laws(["Coulomb"])


def test_a_pi_design_at_another_period_is_refused():
    spec = PINotchSpec(kp=4.0, integral_corner_hz=12.0, period=0.001, saturation=10.0)
    with pytest.raises(ConfigError, match=r"pi_notch.period: the PI design's period 0.001 s differs"):
        friction_study(quiet_scenario(simulation={"duration": 1.0}), spec, laws=["coulomb"])


def test_the_simulated_friction_follows_the_configured_law():
    """Guard: with a large viscous term, the friction past ±T_o must show up in the record.

    Smoothed Coulomb never leaves ±T_o; Coulomb + viscous with b = 30 in-oz s/rad adds
    about 3 in-oz at the 0.1 rad/s relative rates the base motion drives under the LQG.
    """
    b = 30.0
    s = quiet_scenario(friction={"law": "coulomb_viscous", "coulomb_viscous": {"viscous_coefficient": b}},
                       simulation={"duration": 1.0})
    r = simulate(sampled_plant(s), PaperLQG(design_scenario(s)), duration=1.0, rng=np.random.default_rng(2))
    To = s.friction.coulomb_torque
    rel = r.los_rate - r.base_rate
    fast = np.abs(rel) > 0.05
    assert np.count_nonzero(fast) > 50
    assert np.max(np.abs(r.friction)) > 1.3 * To
    assert np.all(np.abs(r.friction[fast]) > To + 0.5 * b * 0.05)
