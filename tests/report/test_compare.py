"""The comparison: compare.json contract, PSD units and integrals, the table, the figures."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.figure import Figure

from gimbalstab.analysis.psd import welch_psd
from gimbalstab.design.pi_notch import Notch, PINotchSpec
from gimbalstab.errors import ConfigError
from gimbalstab.report.compare import compare, comparison_figures, comparison_table, write_comparison
from tests.conftest import quiet_scenario

SPEC = PINotchSpec(kp=4.0, integral_corner_hz=12.0, period=0.0025, saturation=10.0,
                   notches=(Notch(frequency_hz=166.0, radius=0.99),))


@pytest.fixture(scope="module")
def cmp():
    return compare(quiet_scenario(simulation={"duration": 4.0, "seed": 5}), SPEC, segment=256)


def test_compare_json_has_the_margin_keys_of_the_issue(cmp, tmp_path):
    write_comparison(cmp, tmp_path)
    d = json.loads((tmp_path / "compare.json").read_text())
    for key in ("lqg", "pi_notch"):
        m = d[key]["margins"]
        for k in ("gain_margin_upper_db", "gain_margin_lower_db", "phase_margin_deg", "delay_margin_s", "crossovers_hz"):
            assert k in m
        assert {"gyro_error_rms_mV", "gyro_error_mean_square_mV2", "los_rate_rms"} <= set(d[key]["metrics"])
    np.testing.assert_allclose(d["lqg"]["margins"]["gain_margin_upper_db"], 2.7214, atol=1e-3)
    assert d["pi_notch"]["margins"]["gain_margin_lower_db"] == "-inf"
    # Against the paper's text (Sec. VI), not the module's own literals: "the mean square value
    # of the error is 11.67 mV^2 (rms = 3.42 mV)", "24.41 mV^2 (rms = 4.94 mV)", "a 44.4%
    # increase in the rms error". The figures are printed to 2 decimals, hence the tolerances.
    hw = d["paper_hardware"]
    for name in ("lqg", "pi_notch"):
        np.testing.assert_allclose(hw[f"{name}_rms_mV"], np.sqrt(hw[f"{name}_mean_square_mV2"]), atol=0.005)
    np.testing.assert_allclose(hw["rms_ratio_pi_over_lqg"], 1.444, atol=5e-4)
    np.testing.assert_allclose(hw["mean_square_ratio_pi_over_lqg"], hw["rms_ratio_pi_over_lqg"] ** 2, rtol=5e-3)
    for stem in ("psd_both", "fig9_psd_lqg", "fig10_psd_pi_notch", "cumulative_rms", "time_histories", "bode", "nyquist"):
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000
    assert "paper hardware" in (tmp_path / "compare_table.txt").read_text()


def test_psd_integrates_to_the_mean_square_of_the_record(cmp):
    for key in ("lqg", "pi_notch"):
        m = cmp.summary[key]["metrics"]
        # Welch removes each segment's mean, so the base motion's power below the 1.6 Hz resolution
        # of these 256-sample segments is lost: the PSD integral is a little below the record's.
        assert 0.7 * m["gyro_error_mean_square_mV2"] <= m["psd_mean_square_mV2"] <= 1.02 * m["gyro_error_mean_square_mV2"]
    bands = cmp.summary["bands"]
    total = sum(b["mean_square"]["lqg"] for b in bands)
    np.testing.assert_allclose(total, cmp.psds["LQG"].mean_square, rtol=1e-9)


def test_ratios_are_pi_over_lqg(cmp):
    s = cmp.summary
    np.testing.assert_allclose(
        s["ratios_pi_over_lqg"]["gyro_error_rms"],
        s["pi_notch"]["metrics"]["gyro_error_rms_mV"] / s["lqg"]["metrics"]["gyro_error_rms_mV"], rtol=1e-12)


def test_cumulative_rms_ends_at_the_rms():
    x = np.random.default_rng(3).standard_normal(50_000) * 2e-3  # V
    p = welch_psd(x, period=0.0025, unit="mV", scale=1e3, segment=512)
    np.testing.assert_allclose(p.cumulative_rms()[-1], p.rms, rtol=1e-12)
    np.testing.assert_allclose(p.rms, 2.0, rtol=0.03)  # white noise of 2 mV rms
    np.testing.assert_allclose(p.band_mean_square(0, 100) / p.mean_square, 0.5, atol=0.03)  # flat to 200 Hz


def test_table_and_figures(cmp):
    text = comparison_table(cmp.summary)
    assert "3.42 / 4.94" in text and "11.67 / 24.41" in text and "upper gain margin" in text
    figs = comparison_figures(cmp)
    assert all(isinstance(f, Figure) for f in figs.values())
    assert len(figs["psd_both"].axes[0].get_lines()) >= 2


def test_design_period_must_match_the_scenario():
    bad = PINotchSpec(kp=4.0, integral_corner_hz=12.0, period=0.001, saturation=10.0)
    with pytest.raises(ConfigError, match=r"pi_notch\.period"):
        compare(quiet_scenario(simulation={"duration": 1.0}), bad)
