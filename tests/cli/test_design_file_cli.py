"""``--design FILE`` from the command line: the run with the file is the run with the design made in process."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.cli.tradeoff import point_design
from gimbalstab.config.design_file import load_design, save_design
from gimbalstab.controllers import PaperLQG
from gimbalstab.design import design_scenario
from gimbalstab.report.pipeline import metrics_only_summary
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.tradeoff import TradeoffPoint, TradeoffSpec
from tests._helpers import error_lines, load, run_cli as run

DELAYED = "[sampling]\ndelay = 0.0025\n[simulation]\nduration = 1.0\n"


@pytest.fixture
def delayed(tmp_path: Path) -> Path:
    path = tmp_path / "delayed.toml"
    path.write_text(DELAYED, encoding="utf-8")
    return path


def _metrics(out: str) -> dict[str, str]:
    return dict(line.split(None, 1) for line in out.splitlines()[2:] if line.strip())


def test_simulate_with_the_design_file_equals_the_design_made_in_process(delayed: Path, tmp_path: Path, capsys) -> None:
    design = tmp_path / "design.toml"
    code, out, err = run(["design", "--config", str(delayed), "--delay-aware", "--out", str(design)], capsys)
    assert code == 0, err
    assert f"wrote {design}" in out
    code, out, err = run(["simulate", "--config", str(delayed), "--design", str(design)], capsys)
    assert code == 0, err
    shown = _metrics(out)
    s = load({"sampling": {"delay": 0.0025}, "simulation": {"duration": 1.0}})
    expected = metrics_only_summary(sampled_plant(s), PaperLQG(design_scenario(s, delay_aware=True)), s)
    rms = float(shown["los_rate_rms"])  # printed to 6 digits: the full figure below
    assert rms == pytest.approx(expected["los_rate_rms"], rel=1e-5)
    code, _, err = run(["simulate", "--config", str(delayed), "--design", str(design), "--out", str(tmp_path / "run")], capsys)
    assert code == 0, err
    written = json.loads((tmp_path / "run" / "metrics.json").read_text())
    np.testing.assert_allclose(written["los_rate_rms"], expected["los_rate_rms"], rtol=1e-12, atol=0)
    np.testing.assert_allclose(written["control_rms"], expected["control_rms"], rtol=1e-12, atol=0)


def test_the_paper_design_file_runs_as_simulate_without_one(tmp_path: Path, capsys) -> None:
    config = tmp_path / "c.toml"
    config.write_text("[simulation]\nduration = 1.0\n", encoding="utf-8")
    design = tmp_path / "design.toml"
    assert run(["design", "--config", str(config), "--out", str(design)], capsys)[0] == 0
    outs = []
    for extra in ([], ["--design", str(design)]):
        code, _, err = run(["simulate", "--config", str(config), *extra, "--out", str(tmp_path / f"r{len(outs)}")], capsys)
        assert code == 0, err
        outs.append(json.loads((tmp_path / f"r{len(outs)}" / "metrics.json").read_text()))
    for key in ("los_rate_rms", "control_rms", "friction_estimate_rms_error"):
        np.testing.assert_allclose(outs[1][key], outs[0][key], rtol=1e-12, atol=0)


def test_codegen_emits_the_design_file_s_tables(delayed: Path, tmp_path: Path, capsys) -> None:
    design = tmp_path / "design.toml"
    assert run(["design", "--config", str(delayed), "--delay-aware", "--out", str(design)], capsys)[0] == 0
    code, out, err = run(["codegen", "--config", str(delayed), "--design", str(design), "--out", str(tmp_path / "c")], capsys)
    assert code == 0, err
    form = load_design(design).form
    assert f"lqg (double, order {form.order})" in out and form.order == 7
    source = (tmp_path / "c" / "gs_lqg.c").read_text()
    for name in ("A_c", "B_c", "C_c", "D_c", "E_c"):
        np.testing.assert_array_equal(c_table(source, name), getattr(form, name).ravel())


def c_table(source: str, name: str) -> np.ndarray:
    """The numbers of ``static const ... NAME[..] = { ... };`` in generated C, in row order."""
    match = re.search(rf"\b{name}(?:\[\d+\])+ = \{{(.*?)\}};", source, flags=re.S)
    assert match is not None, name
    return np.array([float(x) for x in re.findall(r"[-+]?[0-9.]+(?:e[-+]?\d+)?", match.group(1))])


@pytest.mark.parametrize(
    ("config", "argv", "match"),
    [
        ("", ["simulate"], r"^gimbalstab: error: --design: the design was made for another plant"),
        ("[sampling]\nperiod = 0.002\n", ["codegen"], r"^gimbalstab: error: --design: the design's period 0.0025 s differs"),
        (DELAYED, ["codegen", "--controller", "pi-notch"], r"^gimbalstab: error: --controller: the design file holds a lqg"),
        (DELAYED, ["simulate", "--controller", "none"], r"^gimbalstab: error: --design: runs the design file's controller"),
        (DELAYED, ["compare", "--design", "SAME"], r"^gimbalstab: error: --design: two lqg designs given"),
    ],
)
def test_a_design_that_does_not_fit_is_one_line_and_exit_2(delayed: Path, tmp_path: Path, capsys, config, argv, match) -> None:  # type: ignore[no-untyped-def]
    design = tmp_path / "design.toml"
    assert run(["design", "--config", str(delayed), "--delay-aware", "--out", str(design)], capsys)[0] == 0
    other = tmp_path / "other.toml"
    other.write_text(config, encoding="utf-8")
    argv = [str(design) if a == "SAME" else a for a in argv]
    code, _, err = run([*argv, "--config", str(other), "--design", str(design), "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and re.search(match, lines[0]), err


def test_design_prints_the_controller_pole_and_the_next_command(delayed: Path, capsys) -> None:
    code, out, err = run(["design", "--config", str(delayed)], capsys)
    assert code == 0, err
    s = load({"sampling": {"delay": 0.0025}})
    radius = max(abs(np.linalg.eigvals(design_scenario(s).controller().A_c)))
    assert f"controller's own largest |pole| {radius:.6f}" in out
    advice = [line for line in out.splitlines() if line.startswith("advice:")]
    assert len(advice) == 1 and "--delay-aware" in advice[0] and "gimbalstab tradeoff" in advice[0]


def test_design_gives_no_advice_when_the_margins_hold(tmp_path: Path, capsys) -> None:
    config = tmp_path / "c.toml"
    config.write_text("[regulator]\ncontrol_weight = 1.0\n", encoding="utf-8")  # a gentle regulator
    code, out, err = run(["design", "--config", str(config)], capsys)
    assert code == 0, err
    s = load({"regulator": {"control_weight": 1.0}})
    m = loop_margins(fixed_gain_loop(s, design_scenario(s).controller(), delay=0.0))
    holds = m.stable and m.gain_margin_upper_db >= 6 and m.gain_margin_lower_db <= -6 and m.phase_margin_deg >= 40 \
        and m.delay_margin_s >= s.sampling.period
    assert ("advice:" in out) is (not holds)


def test_design_from_tradeoff_picks_the_point(delayed: Path, tmp_path: Path, capsys) -> None:
    s = load({"sampling": {"delay": 0.0025}})
    weights = {"control_weight": s.regulator.control_weight * 4, "process_noise_psd": s.estimator.process_noise_psd,
               "input_noise_psd": 0.0, "mode_weight": 0.0}
    point = TradeoffPoint("lqg", 0.0025, 6.0, True, 1e-3, 1e-3, 0.0, weights, {})
    spec = TradeoffSpec(delays=(0.0025,))
    folder = tmp_path / "to" / "designs"
    save_design(folder / "lqg_delay2.5ms_gm6dB.toml", point_design(point, spec, s))
    out_file = tmp_path / "chosen.toml"
    code, out, err = run(["design", "--config", str(delayed), "--from-tradeoff", str(tmp_path / "to"), "--gm", "6",
                          "--out", str(out_file)], capsys)
    assert code == 0, err
    chosen = load_design(out_file)
    expected = design_scenario(load({"sampling": {"delay": 0.0025}, "regulator": {"control_weight": weights["control_weight"]}}),
                               delay_aware=True).controller(friction_estimate=True)
    np.testing.assert_allclose(chosen.form.A_c, expected.A_c, rtol=1e-12, atol=1e-15)
    assert chosen.made["source"] == "gimbalstab tradeoff" and chosen.made["delay_aware"] is True
    code, _, err = run(["design", "--config", str(delayed), "--from-tradeoff", str(tmp_path / "to"), "--gm", "9"], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "--gm, --delay: no lqg design at delay 2.5 ms and GM 9 dB" in lines[0]
    assert "found: lqg_delay2.5ms_gm6dB" in lines[0]
    code, _, err = run(["design", "--config", str(delayed), "--gm", "6"], capsys)
    assert code == 2 and "--gm: picks a trade-off point: use it with --from-tradeoff DIR" in err


def test_a_sweep_with_the_design_file_equals_the_sweep_that_designs_it(tmp_path: Path, capsys) -> None:
    import pyarrow.parquet as pq

    config = tmp_path / "c.toml"
    config.write_text("[simulation]\nduration = 1.0\n", encoding="utf-8")
    assert run(["design", "--config", str(config), "--out", str(tmp_path / "design.toml")], capsys)[0] == 0
    spec = ('samples = 3\nseed = 5\nduration = 1.0\n{extra}[scenario]\nconfig = "c.toml"\n'
            '[parameters."gimbal.inertia"]\ndistribution = "tolerance"\npercent = 10.0\n')
    tables = []
    for i, extra in enumerate(("", 'design = "design.toml"\n')):
        path = tmp_path / f"spec{i}.toml"
        path.write_text(spec.format(extra=extra), encoding="utf-8")
        code, _, err = run(["sweep", str(path), "--out", str(tmp_path / f"sw{i}"), "--serial", "--no-html"], capsys)
        assert code == 0, err
        tables.append(pq.read_table(tmp_path / f"sw{i}" / "results.parquet").to_pydict())
    assert tables[0]["gimbal.inertia"] == tables[1]["gimbal.inertia"]
    np.testing.assert_allclose(tables[1]["los_rate_rms"], tables[0]["los_rate_rms"], rtol=1e-12, atol=0)
    (tmp_path / "bad.toml").write_text(spec.format(extra='design = "design.toml"\nmode = "redesign"\n'), encoding="utf-8")
    code, _, err = run(["sweep", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "x"), "--serial"], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "mode: a design file is a fixed design" in lines[0], err


def test_compare_runs_the_design_file_s_lqg_and_records_both_files(delayed: Path, tmp_path: Path, capsys) -> None:
    from gimbalstab.config.designs import default_pi_design_path

    design = tmp_path / "design.toml"
    assert run(["design", "--config", str(delayed), "--delay-aware", "--out", str(design)], capsys)[0] == 0
    code, _, err = run(["simulate", "--config", str(delayed), "--design", str(design), "--out", str(tmp_path / "sim")], capsys)
    assert code == 0, err
    pi = default_pi_design_path()  # tuned without the delay: unstable at one sample, so run as a test on purpose
    code, _, err = run(["compare", "--config", str(delayed), "--design", str(pi), "--design", str(design), "--other-plant",
                        "--out", str(tmp_path / "cmp")], capsys)
    assert code == 0, err
    compared = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    simulated = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    np.testing.assert_allclose(compared["lqg"]["metrics"]["los_rate_rms"], simulated["los_rate_rms"], rtol=1e-12, atol=0)
    command = json.loads((tmp_path / "cmp" / "provenance.json").read_text())["command"]
    assert f"--design {pi} --design {design}" in command


def test_other_plant_runs_a_mismatched_design_with_a_warning(delayed: Path, tmp_path: Path, capsys) -> None:
    design = tmp_path / "design.toml"
    assert run(["design", "--config", str(delayed), "--delay-aware", "--out", str(design)], capsys)[0] == 0
    heavier = tmp_path / "heavier.toml"
    heavier.write_text(DELAYED + "[gimbal]\ninertia = 8.0\n", encoding="utf-8")
    code, out, err = run(["simulate", "--config", str(heavier), "--design", str(design), "--other-plant"], capsys)
    assert code == 0, err
    assert "los_rate_rms" in out
    warned = [line for line in err.splitlines() if "--other-plant" in line]
    assert len(warned) == 1 and warned[0].startswith("gimbalstab: warning: --design: the design was made for another plant")
    period = tmp_path / "period.toml"
    period.write_text("[sampling]\nperiod = 0.002\ndelay = 0.002\n", encoding="utf-8")
    code, _, err = run(["simulate", "--config", str(period), "--design", str(design), "--other-plant"], capsys)
    assert code == 2 and "--design: the design's period 0.0025 s differs" in err  # a period mismatch is never a test


def test_design_from_tradeoff_picks_an_h_infinity_point(delayed: Path, tmp_path: Path, capsys) -> None:
    import dataclasses

    from gimbalstab.design.hinf import HinfWeights
    from gimbalstab.tuning.hinf_space import hinf_design

    s = load({"sampling": {"delay": 0.0025}})
    weights = dataclasses.asdict(HinfWeights())
    point = TradeoffPoint("hinf", 0.0025, 6.0, True, 1e-3, 1e-3, 0.0, weights, {})
    save_design(tmp_path / "to" / "designs" / "hinf_delay2.5ms_gm6dB.toml", point_design(point, TradeoffSpec(delays=(0.0025,)), s))
    out_file = tmp_path / "chosen.toml"
    code, out, err = run(["design", "--config", str(delayed), "--from-tradeoff", str(tmp_path / "to"), "--gm", "6",
                          "--family", "hinf", "--out", str(out_file)], capsys)
    assert code == 0, err
    chosen, expected = load_design(out_file), hinf_design(s, weights).form()
    assert chosen.family == "hinf" and chosen.form.order == expected.order
    np.testing.assert_allclose(chosen.form.A_c, expected.A_c, rtol=1e-12, atol=1e-15)
