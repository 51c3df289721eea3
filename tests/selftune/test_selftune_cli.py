"""``gimbalstab selftune``: bad configuration is one line and exit 2; a small run writes its table."""

from __future__ import annotations

import json
import re

import pytest

from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.errors import ConfigError
from tests._helpers import error_lines, run_cli as run

SMALL = """
[selftune]
frequency_range_hz = [150.0, 182.0]
grid_points = 5
max_rms_loss = 0.05

[selftune.static_offsets]
scales = [0.95, 1.0]
seeds = [101]
duration = 1.5
"""


@pytest.mark.parametrize(("table", "match"), [
    ("frequency_range_hz = [170.0, 190.0]",
     r"^gimbalstab: error: selftune\.frequency_range_hz: must contain the nominal gimbal\.modes\[0\]\.frequency_hz"),
    ("frequency_range_hz = [108.0, 195.0]\ngrid_points = 3",
     r"^gimbalstab: error: selftune\.grid_points: the grid is too coarse: between 108 and 151\.5 Hz"),
    ("forgetting_factor = 1.5", r"^gimbalstab: error: selftune\.forgetting_factor: must lie in \(0, 1\], found 1\.5"),
    ("forgetting_factor = 0.0", r"^gimbalstab: error: selftune\.forgetting_factor: must lie in \(0, 1\], found 0\.0"),
    ("forgetting_factor = -0.9", r"^gimbalstab: error: selftune\.forgetting_factor: must lie in \(0, 1\]"),
    ("grid_points = 2", r"selftune\.grid_points: must be an integer >= 3, found 2"),
    ("change_forgetting_factor = 1.5", r"^gimbalstab: error: selftune\.change_forgetting_factor: must lie in \(0, 1\]"),
    ("change_threshold = 0.0", r"^gimbalstab: error: selftune\.change_threshold: must be a number > 0 nats"),
    ("colour = 1", r"selftune\.colour: unknown key"),
    ("[selftune.supervisor]\nrate_limit = -1.0", r"selftune\.supervisor\.rate_limit: must be a finite number > 0"),
    ("[selftune.static_offsets]\nduration = 0.2", r"selftune\.static_offsets\.duration: must be longer than "
                                                  r"simulation\.discard = 0\.5 s"),
    ("mode = 1", r"selftune\.mode: the gimbal has 1 modes"),
])
def test_bad_configuration_is_one_line_and_exit_2(tmp_path, capsys, table, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"{table}\n" if table.startswith("[") else f"[selftune]\n{table}\n", encoding="utf-8")
    code, _, err = run(["selftune", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(match, lines[0]), lines[0]
    assert not (tmp_path / "o").exists()


def test_a_bad_duration_option_names_the_option(tmp_path, capsys):
    code, _, err = run(["selftune", "--duration", "0.1", "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and lines[0].startswith("gimbalstab: error: --duration:"), lines


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
def test_the_defaults_span_the_static_offsets(brassboard):
    _, spec, offsets = load_selftune_config(None)
    lo, hi = spec.frequency_range_hz
    f0 = brassboard.gimbal.modes[0].frequency_hz
    assert lo <= min(offsets.scales) * f0 and max(offsets.scales) * f0 <= hi < brassboard.sampling.nyquist_hz
    assert offsets.scales == pytest.approx([0.7 + 0.05 * i for i in range(10)])


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
def test_scenario_keys_beside_the_table_still_apply(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[regulator]\ncontrol_weight = 2e-7\n" + SMALL, encoding="utf-8")
    s, spec, offsets = load_selftune_config(cfg)
    assert s.regulator.control_weight == 2e-7 and spec.grid_points == 5 and offsets.seeds == (101,)
    cfg.write_text("[regulator]\ncolour = 1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"regulator\.colour: unknown key"):
        load_selftune_config(cfg)


def test_a_small_run_writes_strict_json_a_table_and_a_figure(tmp_path, capsys):
    cfg = tmp_path / "small.toml"
    cfg.write_text(SMALL, encoding="utf-8")
    code, out, err = run(["selftune", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    assert code == 0, err
    names = sorted(p.name for p in (tmp_path / "o").iterdir())
    assert names == ["selftune.json", "selftune.png", "selftune.svg", "selftune.txt", "selftune_trace.png",
                     "selftune_trace.svg"]

    def refuse(token: str) -> None:
        raise AssertionError(f"not strict JSON: {token}")

    doc = json.loads((tmp_path / "o" / "selftune.json").read_text(), parse_constant=refuse)
    rows = doc["static_offsets"]["rows"]
    assert [r["scale"] for r in rows] == [0.95, 1.0]
    for r in rows:
        assert set(r["los_rate_rms"]) == {"selftune", "fixed", "robust", "oracle"}
        assert r["stable"]["selftune"] is True
    nominal = rows[1]["mean_los_rate_rms"]
    assert nominal["fixed"] == pytest.approx(nominal["oracle"], rel=1e-12)  # at the nominal they are one design
    assert doc["schedule"]["grid_hz"] == pytest.approx([150.0, 158.0, 166.0, 174.0, 182.0])
    assert "self-tuning stable everywhere: True" in out
    assert "selftune --config" in doc["command"]
    switches = doc["example_run"]["switches"]
    assert doc["example_run"]["scale"] == 0.95 and switches and switches[0]["to"] == "scheduled"


def test_one_config_serves_selftune_and_the_other_commands(tmp_path, capsys):
    """The other commands carry a [selftune] table unread; a typo there is the selftune command's to name."""
    cfg = tmp_path / "gimbal.toml"
    cfg.write_text("[gimbal]\ninertia = 7.0\n\n[selftune]\ngrid_points = 16\nforgeting = 0.9\n", encoding="utf-8")
    code, out, err = run(["design", "--config", str(cfg)], capsys)
    assert code == 0, err
    code, _, err = run(["selftune", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and error_lines(err) == ["gimbalstab: error: selftune.forgeting: unknown key"]
    cfg.write_text("selftune = 3\n", encoding="utf-8")
    code, _, err = run(["design", "--config", str(cfg)], capsys)
    assert code == 2 and error_lines(err) == ["gimbalstab: error: selftune: must be a table, found 3"]
