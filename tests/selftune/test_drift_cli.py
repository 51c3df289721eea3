"""``gimbalstab selftune --drift``: bad drift profiles are one line and exit 2; a small run writes its table."""

from __future__ import annotations

import json
import re

import pytest

from tests._helpers import error_lines, run_cli as run

SMALL = """
[selftune]
frequency_range_hz = [120.0, 182.0]
grid_points = 6
max_rms_loss = 0.05

[selftune.drift]
seeds = [101]

[[selftune.drift.profiles]]
name = "short step"
kind = "step"
start = 1.0
to = 140.0
run_time = 1.5

[[selftune.drift.profiles]]
name = "inertia"
kind = "ramp"
parameter = "gimbal.inertia"
start = 0.6
end = 1.2
to = 8.0
run_time = 1.5
levels = 4
"""

PROFILE = '[[selftune.drift.profiles]]\nkind = "step"\nstart = 1.0\nto = 140.0\nrun_time = 2.0\n'


@pytest.mark.parametrize(("extra", "match"), [
    ('end = 3.0', r"selftune\.drift\.profiles\[0\]\.end: a step has no end, found 3\.0"),
    ('parameter = "gimbal.modes[0].damping"', r"selftune\.drift\.profiles\[0\]\.parameter: must be 'gimbal\.inertia'"),
    ('parameter = "gimbal.modes[2].frequency_hz"', r"selftune\.drift\.profiles\[0\]\.parameter: the gimbal has 1 mode"),
    ('levels = 0', r"selftune\.drift\.profiles\[0\]\.levels: must be an integer in \[2, 1000\]"),
    ('colour = 1', r"selftune\.drift\.profiles\[0\]\.colour: unknown key"),
    ('from = -3.0', r"selftune\.drift\.profiles\[0\]\.from: must be a finite number > 0"),
])
def test_a_bad_profile_is_one_line_and_exit_2(tmp_path, capsys, extra, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(PROFILE + extra + "\n", encoding="utf-8")
    code, _, err = run(["selftune", "--drift", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(match, lines[0]), lines[0]
    assert not (tmp_path / "o").exists()


def test_a_missing_key_and_a_short_run_are_refused(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(PROFILE.replace("to = 140.0\n", ""), encoding="utf-8")
    code, _, err = run(["selftune", "--drift", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    missing = "gimbalstab: error: selftune.drift.profiles[0].to: required key is missing"
    assert code == 2 and error_lines(err) == [missing]
    cfg.write_text(PROFILE.replace("start = 1.0", "start = 0.1").replace("run_time = 2.0", "run_time = 0.4"),
                   encoding="utf-8")
    code, _, err = run(["selftune", "--drift", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and error_lines(err) == [
        "gimbalstab: error: selftune.drift.profiles[0].run_time: must be longer than simulation.discard = 0.5 s, "
        "found 0.4"]
    code, _, err = run(["selftune", "--drift", "--duration", "3", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and error_lines(err)[0].startswith("gimbalstab: error: --duration:")


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
def test_a_small_drift_run_writes_strict_json_a_table_and_a_figure(tmp_path, capsys):
    cfg = tmp_path / "small.toml"
    cfg.write_text(SMALL, encoding="utf-8")
    code, out, err = run(["selftune", "--drift", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["drift.json", "drift.png", "drift.svg", "drift.txt"]

    def refuse(token: str) -> None:
        raise AssertionError(f"not strict JSON: {token}")

    doc = json.loads((tmp_path / "o" / "drift.json").read_text(), parse_constant=refuse)
    step, inertia = doc["drift"]["rows"]
    assert step["name"] == "short step" and step["from"] == 166.0 and step["to"] == 140.0
    assert inertia["parameter"] == "gimbal.inertia" and inertia["from"] == pytest.approx(7.34)
    for r in (step, inertia):
        assert set(r["los_rate_rms"]) == {"selftune", "fixed", "robust", "oracle"}
    assert "settle_s" in step["estimate"][0] and "settle_s" not in inertia["estimate"][0]
    # before the inertia ramp the oracle is the paper's LQG; a ramp to 8.0 changes it only slightly
    assert inertia["mean_los_rate_rms"]["oracle"] == pytest.approx(inertia["mean_los_rate_rms"]["fixed"], rel=0.2)
    assert "short step" in out and "--drift" in doc["command"]
