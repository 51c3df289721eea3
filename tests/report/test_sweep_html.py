"""The sweep's HTML page: every run in its figures, the worst and unstable runs, rebuilt from the directory."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import plotly.offline
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from gimbalstab.errors import ReportError
from gimbalstab.report.sweep_html import UNSTABLE_ROWS, WORST_ROWS, load_sweep_bundle
from gimbalstab.report.sweep_interactive import histogram_edges
from gimbalstab.report.sweep_parameters import UNSTABLE_MARKERS, WORST_MARKERS
from tests._helpers import error_lines, run_cli
from tests.report._sweep_dir import PARAMETERS, array, figure_data, make_sweep_dir, table_rows

NAMES = {"lqg": "LQG", "pi-notch": "PI + notch"}
METRICS = ("los_rate_rms", "los_rate_peak", "control_rms", "saturation_fraction")
SCALE = {"los_rate_rms": 1e3, "los_rate_peak": 1e3, "control_rms": 1.0, "saturation_fraction": 100.0}


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """30 runs of the LQG (some unstable) and of the PI + notch."""
    return make_sweep_dir(tmp_path_factory.mktemp("sweep"), samples=30, controllers=("lqg", "pi-notch"))


def _page(out) -> str:
    return (out / "report.html").read_text(encoding="utf-8")


def _rows(out, controller: str) -> pa.Table:
    table = pq.read_table(out / "results.parquet")
    return table.filter(pa.array([c == controller for c in table.column("controller").to_pylist()]))


def _col(rows: pa.Table, name: str) -> np.ndarray:
    return np.asarray(rows.column(name).to_numpy(zero_copy_only=False))


def test_page_has_its_figures_plotly_once_and_its_provenance(made):
    page = _page(made)
    assert page.count(plotly.offline.get_plotlyjs()) == 1
    assert re.findall(r'<div id="(fig-[a-z_-]+)" class="plotly-graph-div"', page) == ["fig-distributions", "fig-parameters"]
    provenance = json.loads((made / "provenance.json").read_text())
    assert provenance["command"].startswith("gimbalstab sweep ") and "--serial" in provenance["command"]
    assert f"<code>{provenance['command']}</code>" in page
    assert "in the seed column): 7</td>" in page  # the root entropy
    assert "<h3>Config (spec.toml)</h3>" in page and 'distribution = &#34;tolerance&#34;' in page
    assert (made / "spec.toml").read_text() == (made.parent / "spec.toml").read_text()
    for name in ("gimbalstab", "numpy", "pyarrow", "plotly"):
        assert f"<tr><th>{name}</th>" in page
    assert 'alt="hist_los_rate_rms"' in page and 'alt="los_rate_rms_vs_parameters"' in page


def test_parameter_panels_count_every_run_and_mark_the_worst_and_the_most_unstable(made):
    traces = figure_data(_page(made), "fig-parameters")
    assert {t["type"] for t in traces} == {"heatmap", "scatter"}  # no WebGL: it is what cost the first render
    n_marked = 0
    for controller, name in NAMES.items():
        rows = _rows(made, controller)
        stable = _col(rows, "stable").astype(bool)
        rms = _col(rows, "los_rate_rms") * 1e3
        runs, radius = _col(rows, "run"), _col(rows, "closed_loop_radius")
        mine = [t for t in traces if t["name"].startswith(name)]
        axes = list(dict.fromkeys(t["xaxis"] for t in mine))
        assert len(axes) == len(PARAMETERS)
        for axis, parameter in zip(axes, PARAMETERS):
            shown = {t["name"]: t for t in mine if t["xaxis"] == axis}
            x = _col(rows, parameter)
            density = shown[f"{name}: stable runs"]
            edges_x, edges_y = array(density["x"]).astype(float), array(density["y"]).astype(float)
            z = np.nan_to_num(array(density["z"]).reshape(len(edges_y) - 1, len(edges_x) - 1))
            # an independent count: every stable run in exactly one cell, the last edge included
            ix = np.clip(np.searchsorted(edges_x, x[stable].astype(np.float32), side="right") - 1, 0, len(edges_x) - 2)
            iy = np.clip(np.searchsorted(edges_y, rms[stable].astype(np.float32), side="right") - 1, 0, len(edges_y) - 2)
            expected = np.zeros_like(z)
            np.add.at(expected, (iy, ix), 1)
            assert z.sum() == stable.sum()
            np.testing.assert_array_equal(z, expected)
            worst = runs[stable][np.argsort(-rms[stable], kind="stable")][:WORST_MARKERS]
            points = shown[name]
            np.testing.assert_array_equal(array(points["customdata"]), worst)
            np.testing.assert_array_equal(array(points["x"]), x[np.searchsorted(runs, worst)].astype(np.float32))
            np.testing.assert_array_equal(array(points["y"]), rms[np.searchsorted(runs, worst)].astype(np.float32))
            if np.all(stable):
                assert f"{name} unstable" not in shown and f"{name}: unstable runs" not in shown
                continue
            band = shown[f"{name}: unstable runs"]
            assert np.nansum(array(band["z"])) == (~stable).sum()
            ranked = sorted(runs[~stable], key=lambda r: -radius[r] if np.isfinite(radius[r]) else np.inf)
            crosses = array(shown[f"{name} unstable"]["customdata"])
            assert crosses.tolist() == ranked[:UNSTABLE_MARKERS]
            n_marked += len(crosses)
    assert 0 < int(np.sum(~_col(_rows(made, "lqg"), "stable"))) < 30 and n_marked > 0  # the page shows both kinds


def test_histograms_count_every_stable_run_of_each_metric(made):
    traces = figure_data(_page(made), "fig-distributions")
    assert len(traces) == len(METRICS) * len(NAMES)
    for k, metric in enumerate(METRICS):
        axis = "x" if k == 0 else f"x{k + 1}"
        for controller, name in NAMES.items():
            rows = _rows(made, controller)
            values = _col(rows, metric)[_col(rows, "stable").astype(bool)] * SCALE[metric]
            (trace,) = [t for t in traces if t["xaxis"] == axis and t["name"] == name]
            edges, counts = array(trace["x"]), array(trace["y"])[:-1]  # a step: the last count is repeated
            assert counts.sum() == np.isfinite(values).sum()
            assert edges[0] <= np.float32(values.min()) and edges[-1] >= np.float32(values.max()) * (1 - 1e-6)
            assert counts.dtype == np.int32 and len(edges) == len(counts) + 1
            assert trace["text"][int(np.argmax(counts))].startswith(f"{name}: {counts.max()} of {len(values)} stable runs")


def test_histogram_edges_go_logarithmic_for_a_wide_spread():
    edges, log = histogram_edges(np.array([1e-4, 1e-3, 5e-2]), bins=4)
    assert log and np.allclose(np.diff(np.log(edges)), np.log(500.0) / 4, rtol=1e-12)
    edges, log = histogram_edges(np.array([0.0, 1.0, 5.0]), bins=5)  # a zero: linear
    assert not log and edges.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    edges, log = histogram_edges(np.full(3, 2.0), bins=2)  # one value: a bin around it
    assert not log and edges.tolist() == [1.0, 2.0, 3.0]


def test_worst_runs_are_the_largest_rms_and_unstable_runs_are_listed_apart(made):
    page = _page(made)
    worst = table_rows(page, "worst")
    for controller, name in NAMES.items():
        rows = _rows(made, controller)
        stable = _col(rows, "stable").astype(bool)
        rms = np.where(stable, _col(rows, "los_rate_rms"), -np.inf)
        expected = _col(rows, "run")[np.argsort(-rms, kind="stable")][: min(WORST_ROWS, int(stable.sum()))]
        listed = [r for r in worst if r[0] == name]
        assert [int(r[1]) for r in listed] == expected.tolist()
        first = int(np.argmax(rms))
        assert listed[0][2] == str(_col(rows, "seed")[first])
        assert listed[0][3:5] == [f"{_col(rows, p)[first]:.6g}" for p in PARAMETERS]
        assert float(listed[0][5]) == pytest.approx(rms[first] * 1e3, rel=1e-3)
        saturation = dict(zip(_col(rows, "run").tolist(), _col(rows, "saturation_fraction").tolist()))
        for row in listed:  # no "none" in this sweep: a run fails by its saturation alone
            assert (row[-1] != "") == (saturation[int(row[1])] > 0.05), row
            assert row[-1] == "" or row[-1].startswith(f"saturated {100 * saturation[int(row[1])]:.3g} % of samples")
    unstable = table_rows(page, "unstable")
    rows = _rows(made, "lqg")
    bad = ~_col(rows, "stable").astype(bool)
    assert len(unstable) == min(UNSTABLE_ROWS, int(bad.sum()))
    radius = dict(zip(_col(rows, "run").tolist(), _col(rows, "closed_loop_radius").tolist()))
    ranked = sorted(_col(rows, "run")[bad].tolist(), key=lambda r: -radius[r] if np.isfinite(radius[r]) else np.inf)
    assert [int(r[1]) for r in unstable] == ranked[:UNSTABLE_ROWS]  # the largest spectral radius first
    shown = [float(r[-2]) for r in unstable if r[-2] != "-"]
    assert shown == sorted(shown, reverse=True) and shown[0] > 1.0
    assert all(r[-1].startswith("linear closed loop unstable: spectral radius") or "diverged" in r[-1] for r in unstable)
    assert f"Unstable runs ({int(bad.sum())} of 60)" in page
    assert page.index('id="fig-parameters"') < page.index('<table id="unstable">')  # the long list comes last


def test_report_command_rebuilds_the_same_sweep_page(made, capsys):
    before = _page(made)
    (made / "report.html").unlink()
    code, out, _ = run_cli(["report", str(made)], capsys)
    assert code == 0 and out.strip() == f"wrote {made / 'report.html'}"
    assert _page(made) == before


def test_page_is_built_from_the_three_sweep_files_alone(made, tmp_path, capsys):
    target = tmp_path / "bare"
    target.mkdir()
    for name in ("manifest.json", "results.parquet", "summary.json"):
        shutil.copy(made / name, target / name)
    code, _, err = run_cli(["report", str(target)], capsys)
    assert code == 0, err
    page = _page(target)
    assert "<code>not recorded (the sweep ran without --html)</code>" in page
    assert "<h3>Config (manifest.json, spec)</h3>" in page and "&#34;percent&#34;: 10.0" in page
    assert "Not found: hist_los_rate_rms, los_rate_rms_vs_parameters." in page
    assert table_rows(page, "worst") == table_rows(_page(made), "worst")


def _no_metric(path):
    table = pq.read_table(path)
    pq.write_table(table.drop_columns(["los_rate_peak"]), path)


DAMAGE = [
    ("manifest.json", "{", r"manifest\.json: not valid JSON"),
    ("manifest.json", None, r"manifest\.json: file not found"),
    ("manifest.json", '{"format": "other/1", "spec_hash": "", "package_version": "", "seed_entropy": "1", '
                      '"controllers": [], "spec": {}}', r"manifest\.json: format 'other/1'"),
    ("summary.json", "[]", r"summary\.json: expected a non-empty list"),
    ("summary.json", None, r"summary\.json: file not found"),
    ("results.parquet", "not parquet", r"results\.parquet: not a readable Parquet table"),
    ("results.parquet", None, r"results\.parquet: file not found"),
    ("results.parquet", _no_metric, r"results\.parquet: the results table has no column 'los_rate_peak'"),
    ("provenance.json", "{", r"provenance\.json: not valid JSON"),
]


@pytest.mark.parametrize(("name", "damage", "match"), DAMAGE, ids=[m for _, _, m in DAMAGE])
def test_report_on_a_damaged_sweep_is_one_line_naming_the_file(made, tmp_path, capsys, name, damage, match):
    target = tmp_path / "copy"
    shutil.copytree(made, target)
    if damage is None:
        (target / name).unlink()
    elif callable(damage):
        damage(target / name)
    else:
        (target / name).write_text(damage, encoding="utf-8")
    with pytest.raises(ReportError, match=match):
        load_sweep_bundle(target)
    code, _, err = run_cli(["report", str(target)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and re.search(match, lines[0]), lines


def test_no_html_writes_no_page(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text("samples = 2\nseed = 1\nduration = 0.6\n", encoding="utf-8")
    code, out, err = run_cli(["sweep", str(spec), "--out", str(tmp_path / "out"), "--serial", "--no-html"], capsys)
    assert code == 0, err
    assert "report.html" not in out
    for name in ("report.html", "provenance.json", "spec.toml"):
        assert not (tmp_path / "out" / name).exists()
    assert (tmp_path / "out" / "summary.json").exists()


GRID = """
samples = 2
seed = 2
duration = 0.6
controllers = ["lqg", "none"]
parameters."gimbal.modes[0].frequency_hz" = {distribution = "grid", values = [120.0, 150.0, 166.0]}
parameters."gimbal.inertia" = {distribution = "grid", values = [5.0, 7.34]}
"""


def test_a_two_d_grid_with_no_control_gets_a_stability_map(tmp_path, capsys):
    spec = tmp_path / "grid.toml"
    spec.write_text(GRID, encoding="utf-8")
    code, out, err = run_cli(["sweep", str(spec), "--out", str(tmp_path / "out"), "--serial"], capsys)
    assert code == 0, err
    page = _page(tmp_path / "out")
    assert re.findall(r'<div id="(fig-[a-z_-]+)" class="plotly-graph-div"', page) == [
        "fig-distributions", "fig-parameters", "fig-stability_map"]
    table = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert all(r["stable"] for r in table if r["controller"] == "none")  # its rigid-body pole at 1 is no instability
    traces = figure_data(page, "fig-stability_map")
    for controller, trace in zip(("lqg", "none"), traces):
        assert trace["name"].startswith({"lqg": "LQG", "none": "no control"}[controller])
        xs, ys = array(trace["x"]).tolist(), array(trace["y"]).tolist()
        assert xs == [5.0, 7.34] and ys == [120.0, 150.0, 166.0]  # x: the first grid key in key order
        z = array(trace["z"]).reshape(len(ys), len(xs))
        for a, f in enumerate(ys):
            for b, j in enumerate(xs):
                at = [r["stable"] for r in table if r["controller"] == controller
                      and r["gimbal.inertia"] == j and r["gimbal.modes[0].frequency_hz"] == f]
                assert len(at) == 2 and z[a, b] == sum(at) / 2
    lqg = [r for r in table if r["controller"] == "lqg"]
    assert 0 < sum(r["stable"] for r in lqg) < len(lqg)
