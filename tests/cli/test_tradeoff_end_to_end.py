"""``gimbalstab tradeoff`` at delta = T, end to end from the command line, checked independently.

Each design it reports is rebuilt here from its parameters and its loop's stability is checked
at the gains of its demanded margin with the split-ZOH loop of ``tests/tuning/test_lqg_tuner.py``;
its test rms is held against no control's on the same run.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.analysis import run_metrics
from gimbalstab.config.design_file import load_design
from gimbalstab.controllers import NoControl
from gimbalstab.design import pi_notch_fixed_gain
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.tuning import TuningSpec
from gimbalstab.tuning.hinf_space import hinf_design
from gimbalstab.tuning.lqg import design_with_weights
from gimbalstab.tuning.search import make_spec
from tests._helpers import error_lines, run_cli as run
from tests.conftest import quiet_scenario, sized
from tests.tuning.test_lqg_tuner import closed_loop_radius


@pytest.mark.slow
def test_tradeoff_at_one_sample_of_delay_runs_end_to_end(tmp_path: Path, capsys) -> None:
    T = 0.0025
    gm = 6.0
    out = tmp_path / "tradeoff"
    seeds = sized(1, 4)
    argv = ["tradeoff", "--delays", str(T), "--gm", str(gm), "--test-seeds", str(seeds), "--test-duration",
            str(sized(1.0, 5.0)), "--no-html", "--out", str(out), *sized(["--no-refine", "--starts", "64"], [])]
    code, stdout, err = run(argv, capsys)
    assert code == 0 and error_lines(err) == []
    assert sorted(p.name for p in out.iterdir()) == [
        "designs", "tradeoff.json", "tradeoff.png", "tradeoff.svg", "tradeoff_table.txt"]
    assert sorted(p.name for p in (out / "designs").iterdir()) == [
        "hinf_delay2.5ms_gm6dB.toml", "lqg_delay2.5ms_gm6dB.toml", "pi-notch_delay2.5ms_gm6dB.toml"]
    assert stdout.splitlines()[2].split()[:2] == ["2.5", "6"]  # the table's one row: delay (ms), GM (dB)
    doc = json.loads((out / "tradeoff.json").read_text(encoding="utf-8"))
    points = {p["family"]: p for p in doc["points"]}
    assert set(points) == {"lqg", "pi-notch", "hinf"} and all(p["found"] and p["delay"] == T for p in points.values())

    s = quiet_scenario(sampling={"delay": T})
    lq, pi = points["lqg"]["parameters"], points["pi-notch"]["parameters"]
    forms = {
        "lqg": design_with_weights(s, control_weight=lq["control_weight"], process_noise=lq["process_noise_psd"],
                                   input_noise=lq["input_noise_psd"], mode_weight=lq["mode_weight"],
                                   friction_rate=lq["friction_rate"],
                                   ).controller(),
        "pi-notch": pi_notch_fixed_gain(make_spec(s, TuningSpec(), kp=pi["kp"], corner_hz=pi["integral_corner_hz"],
                                                  radius=pi["notch_radius"])),
        "hinf": hinf_design(s, points["hinf"]["parameters"]).form(),
    }
    for family, form in forms.items():  # each design file holds the form the point's parameters give
        assert points[family]["design_file"] == f"designs/{family}_delay2.5ms_gm6dB.toml"  # tradeoff.json names it
        written = load_design(out / points[family]["design_file"]).form
        for name in ("A_c", "B_c", "C_c", "D_c", "E_c"):
            np.testing.assert_allclose(getattr(written, name), getattr(form, name), rtol=1e-12, atol=1e-14)
    g = 10 ** (gm / 20)
    for family, form in forms.items():
        assert closed_loop_radius(s, form, gain=1.0) < 1.0, family
        assert closed_loop_radius(s, form, gain=0.999 * g) < 1.0, family  # the demanded upper gain margin
        assert closed_loop_radius(s, form, gain=1 / (0.999 * g)) < 1.0, family  # and the lower one
        assert points[family]["margins"]["phase_margin_deg"] >= 40.0

    # Direction and size: both hold the LOS rate under half of what no control gives on the first
    # test run, and at delta = T the LQG beats the PI + notch (README: PI / LQG = 2.24 at full size).
    plant = sampled_plant(s)
    none = simulate(plant, NoControl(period=plant.period), duration=doc["settings"]["test_duration"],
                    rng=np.random.default_rng(101))
    none_rms = run_metrics(none, discard=s.simulation.discard, saturation=s.actuator.saturation).los_rate_rms
    for family, p in points.items():
        assert 0.0 < p["test_mean"] < 0.5 * none_rms, family
    assert points["lqg"]["test_mean"] < points["pi-notch"]["test_mean"]
