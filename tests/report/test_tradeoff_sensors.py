"""``tradeoff`` with both sensor sets: each point records its set, and the table, figures and page keep them apart."""

from __future__ import annotations

import dataclasses
import json
import warnings

import pytest
from matplotlib.figure import Figure

from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.report.tradeoff import SENSOR_TAG, tradeoff_figure, tradeoff_rows, write_tradeoff
from gimbalstab.report.tradeoff_html import tradeoff_curve
from gimbalstab.tuning.tradeoff import TradeoffSpec, tradeoff
from tests.conftest import quiet_scenario
from tests.report._tradeoff_dir import SPEC

BOTH = dataclasses.replace(SPEC, delays=(0.0,), families=("lqg", "pi-notch"), sensors=("gyro", "gyro+base"))


@pytest.fixture(scope="module")
def points():  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return tradeoff(quiet_scenario(), BOTH)


def test_every_point_records_its_sensor_set_and_the_sets_differ(points, tmp_path):  # type: ignore[no-untyped-def]
    assert sorted({p.sensors for p in points}) == ["gyro", "gyro+base"]
    for fam in BOTH.families:
        for g in BOTH.gain_margins_db:
            pair = {p.sensors: p for p in points if p.family == fam and p.gain_margin_db == g}
            assert set(pair) == {"gyro", "gyro+base"}
            if pair["gyro"].found and pair["gyro+base"].found:
                assert pair["gyro"].test_mean != pair["gyro+base"].test_mean  # the sensor changed the runs
    write_tradeoff(points, BOTH, quiet_scenario(), tmp_path)
    doc = json.loads((tmp_path / "tradeoff.json").read_text())
    assert doc["settings"]["sensors"] == ["gyro", "gyro+base"]
    for p in doc["points"]:
        if p["found"]:
            assert ("_base_" in p["design_file"]) == (p["sensors"] == "gyro+base"), p["design_file"]


def test_the_table_and_figures_show_the_two_curves_apart(points):  # type: ignore[no-untyped-def]
    rows = tradeoff_rows(points)
    tagged = [r for r in rows if r[0].endswith(SENSOR_TAG)]
    assert len(tagged) == len(rows) // 2 == len(BOTH.gain_margins_db)
    fig = tradeoff_figure(points, period=0.0025)
    assert isinstance(fig, Figure)
    styles = {c.get_label(): c.lines[0].get_linestyle() for c in fig.axes[0].containers}  # the errorbar curves
    assert {v for k, v in styles.items() if SENSOR_TAG in k} == {"--"}
    assert {v for k, v in styles.items() if SENSOR_TAG not in k} == {"-"}
    dashes = {t.name: t.line.dash for t in tradeoff_curve(points, period=0.0025).data if t.name}
    assert {dashes[n] for n in dashes if SENSOR_TAG in n} == {"dash"}
    assert {dashes[n] for n in dashes if SENSOR_TAG not in n} == {"solid"}


def test_an_unknown_sensor_set_names_the_key() -> None:
    with pytest.raises(ConfigError, match=r"^sensors: must be some of gyro, gyro\+base, found gps"):
        TradeoffSpec(delays=(0.0,), sensors=("gps",))
