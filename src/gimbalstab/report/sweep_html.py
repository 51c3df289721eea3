"""The robustness sweep's HTML page (``sweep --html``), built from its output directory.

A sweep directory holds ``manifest.json`` (the spec, its seed entropy, the versions),
``results.parquet`` (one row per run and controller), ``summary.json`` and ``figures/``;
``sweep --html`` adds ``provenance.json`` (the command) and ``spec.toml`` (the spec file as
given). The page needs only the first three: without ``provenance.json`` it says that the
command was not recorded and shows the spec from the manifest.
"""

from __future__ import annotations

import datetime
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from gimbalstab.errors import ReportError
from gimbalstab.report.files import read_json, read_json_value, read_png, read_provenance, write_provenance
from gimbalstab.report import sweep_summary
from gimbalstab.report.page import Page, PageFigure, PageTable, figure_div, write_page
from gimbalstab.report.sweep_interactive import (
    Runs,
    controller_runs,
    display_name,
    distributions_figure,
    metric_label,
    parameter_label,
    scaled,
)
from gimbalstab.report.sweep_parameters import UNSTABLE_MARKERS, WORST_MARKERS, parameters_figure, stability_map_figure
from gimbalstab.sweep.store import FORMAT, MANIFEST, RESULTS
from gimbalstab.sweep.summary import failure_flags

SPEC_NAME = "spec.toml"
SUMMARY_NAME = "summary.json"
MANIFEST_KEYS = ("format", "spec_hash", "package_version", "seed_entropy", "controllers", "spec")
SUMMARY_KEYS = ("controller", "runs", "stable_fraction", "los_rate_rms_percentiles", "worst", "failed")
#: Worst stable runs listed per controller, and unstable runs listed in all.
WORST_ROWS, UNSTABLE_ROWS = 10, 30


@dataclass(frozen=True)
class SweepBundle:
    """Everything the sweep's page shows, as read from its directory.

    Attributes
    ----------
    parameters, metrics
        Column names of the swept parameters (key paths, in the spec's order) and of the metrics.
    grid
        The parameters that are grid axes.
    runs
        Each controller's rows.
    summary_rows, summary_note, spec_rows, spec_note
        The per-controller summary (from ``summary.json``) and the swept parameters (from the
        manifest's spec), as table rows with a note, checked on reading.
    """

    directory: Path
    parameters: list[str]
    metrics: list[str]
    grid: list[str]
    runs: list[Runs]
    summary_rows: list[list[str]]
    summary_note: str
    spec_rows: list[list[str]]
    spec_note: str
    provenance: dict[str, Any]
    config_toml: str
    config_name: str
    png: dict[str, bytes]
    missing_png: list[str]
    failed: dict[tuple[str, int], str]  # (controller, run) -> why a stable run failed, for the flagged runs


def write_sweep_data(out: Path, *, command: str, spec_toml: str, seed_entropy: int | None) -> list[Path]:
    """Write ``provenance.json`` and the spec file's text (``spec.toml``) into the sweep's directory.

    ``seed_entropy`` is the root entropy the runs were drawn from (the manifest's, once resolved).
    """
    entropy = "not resolved" if seed_entropy is None else str(seed_entropy)
    seeds = {"root entropy (run i draws from its i-th spawned child; its seed is in the seed column)": entropy}
    return write_provenance(out, command=command, seeds=seeds, config_toml=spec_toml, config_name=SPEC_NAME)


def _spec_names(manifest: dict[str, Any], path: Path) -> tuple[list[str], list[str], list[str]]:
    spec = manifest["spec"]
    try:
        params = [str(p["key"]) for p in spec["parameters"]]
        grid = [str(p["key"]) for p in spec["parameters"] if p["distribution"]["kind"] == "grid"]
        metrics = [str(m) for m in spec["metrics"]]
    except (KeyError, TypeError) as exc:
        raise ReportError(f"{path}: spec.parameters or spec.metrics is malformed ({exc!r})") from None
    if not metrics:
        raise ReportError(f"{path}: spec.metrics is empty")
    return params, metrics, grid


def _read_table(path: Path) -> pa.Table:
    try:
        return pq.read_table(path)
    except FileNotFoundError:
        raise ReportError(f"{path}: file not found") from None
    except (OSError, pa.ArrowException) as exc:
        raise ReportError(f"{path}: not a readable Parquet table ({exc})") from None


def _fallback_provenance(directory: Path, manifest: dict[str, Any]) -> tuple[dict[str, Any], str, str]:
    """What the page says without ``provenance.json``: the manifest's seed, versions and spec."""
    written = datetime.datetime.fromtimestamp((directory / RESULTS).stat().st_mtime, datetime.UTC)
    versions = {name: str(manifest.get(f"{name}_version", "not recorded")) for name in ("numpy", "pyarrow")}
    provenance = {
        "command": "not recorded (the sweep ran without --html)",
        "created_utc": written.strftime("%Y-%m-%d %H:%M:%S") + f" ({RESULTS} written)",
        "seeds": {"root entropy": manifest["seed_entropy"]},
        "versions": {"gimbalstab": str(manifest["package_version"]), **versions},
    }
    return provenance, json.dumps(manifest["spec"], indent=2), f"{MANIFEST}, spec"


def figure_stems(metrics: Sequence[str], parameters: Sequence[str], grid: Sequence[str], controllers: Sequence[str]) -> tuple[str, ...]:
    """The PNGs that ``sweep`` writes into ``figures/`` for such a spec, in page order."""
    stems = []
    if "los_rate_rms" in metrics:
        stems.append("hist_los_rate_rms")
        if parameters:
            stems.append("los_rate_rms_vs_parameters")
    if len(grid) == 2:
        stems += [f"stability_map_{c}" for c in controllers]
    return tuple(stems)


def load_sweep_bundle(directory: Path) -> SweepBundle:
    """Read a sweep's output directory.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    manifest_path = directory / MANIFEST
    manifest = read_json(manifest_path, required=MANIFEST_KEYS)
    if manifest["format"] != FORMAT:
        raise ReportError(f"{manifest_path}: format {manifest['format']!r}, expected {FORMAT!r}")
    parameters, metrics, grid = _spec_names(manifest, manifest_path)
    try:
        specs, note = spec_rows(manifest), _spec_note(manifest)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ReportError(f"{manifest_path}: spec is malformed ({exc.__class__.__name__}: {exc})") from None
    summary_path = directory / SUMMARY_NAME
    summary = read_json_value(summary_path)
    if not isinstance(summary, list) or not summary or not all(isinstance(s, dict) and all(k in s for k in SUMMARY_KEYS) for s in summary):
        raise ReportError(f"{summary_path}: expected a non-empty list of objects with keys {', '.join(SUMMARY_KEYS)}")
    try:
        summaries, summary_note = summary_rows(summary), sweep_summary.summary_note(summary)
        limit = float(summary[0]["failed"]["max_saturation_fraction"])
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ReportError(f"{summary_path}: malformed ({exc.__class__.__name__}: {exc})") from None
    results_path = directory / RESULTS
    table = _read_table(results_path)
    try:
        runs = controller_runs(table, columns=[*parameters, *metrics])
        flags = failure_flags(table, max_saturation_fraction=limit)
        failed = {(str(c), int(r)): f for c, r, f in zip(table.column("controller").to_pylist(),
                                                          table.column("run").to_pylist(), flags) if f}
    except ReportError as exc:
        raise ReportError(f"{results_path}: {exc}") from None
    if not runs:
        raise ReportError(f"{results_path}: the table has no rows")
    if (directory / "provenance.json").exists():
        provenance, config_toml = read_provenance(directory, config_name=SPEC_NAME)
        config_name = SPEC_NAME
    else:
        provenance, config_toml, config_name = _fallback_provenance(directory, manifest)
    stems = figure_stems(metrics, parameters, grid, [r.controller for r in runs])
    png, missing = read_png(directory / "figures", stems)
    return SweepBundle(directory=directory, parameters=parameters, metrics=metrics, grid=grid, runs=runs,
                       summary_rows=summaries, summary_note=summary_note, spec_rows=specs, spec_note=note, provenance=provenance, config_toml=config_toml,
                       config_name=config_name, png=png, missing_png=missing, failed=failed)


def summary_rows(summary: Sequence[dict[str, Any]]) -> list[list[str]]:
    """The summary table's rows (:func:`~gimbalstab.report.sweep_summary.summary_rows`), controllers by display name."""
    return [[display_name(row[0]), *row[1:]] for row in sweep_summary.summary_rows(summary)]


def spec_rows(manifest: dict[str, Any]) -> list[list[str]]:
    """One row per swept parameter: its key path, nominal value and distribution."""
    rows = []
    for p in manifest["spec"]["parameters"]:
        d = dict(p["distribution"])
        kind = d.pop("kind")
        if kind == "tolerance":
            text = f"tolerance ±{d['percent']:g} %"
        elif kind in ("uniform", "log-uniform"):
            text = f"{kind} [{d['low']:.6g}, {d['high']:.6g})"
        elif kind == "normal":
            text = f"normal, mean {d['mean']:.6g}, std {d['std']:.6g}"
        else:
            text = f"{kind} of {len(d['values'])}: " + ", ".join(f"{v:.6g}" for v in d["values"])
        rows.append([parameter_label(str(p["key"])), f"{p['nominal']:.6g}", text])
    return rows


def worst_rows(bundle: SweepBundle, *, metric: str, count: int = WORST_ROWS) -> list[list[str]]:
    """The ``count`` stable runs of each controller with the largest ``metric``, worst first."""
    rows = []
    for r in bundle.runs:
        values = np.where(r.stable & np.isfinite(r.columns[metric]), r.columns[metric], -np.inf)
        order = np.argsort(-values, kind="stable")[:count]
        for i in order[np.isfinite(values[order])]:
            rows.append([display_name(r.controller), str(r.run[i]), str(r.seed[i]),
                         *(f"{r.columns[p][i]:.6g}" for p in bundle.parameters),
                         *(f"{scaled(m, r.columns[m][i]):.4g}" for m in bundle.metrics),
                         bundle.failed.get((r.controller, int(r.run[i])), "")])
    return rows


def unstable_rows(bundle: SweepBundle, *, count: int = UNSTABLE_ROWS) -> tuple[list[list[str]], int]:
    """The ``count`` unstable runs with the largest closed-loop spectral radius, with why they failed, and how many there are.

    Ties and runs without a radius (an invalid plant, a failed design: listed last) go by controller, then run.
    """
    found = [(r, i) for r in bundle.runs for i in np.flatnonzero(~r.stable)]
    radius = np.array([r.radius[i] for r, i in found], dtype=float)
    order = np.lexsort((np.arange(len(found)), np.where(np.isfinite(radius), -radius, np.inf)))[:count]
    rows = []
    for k in order:
        r, i = found[k]
        rows.append([display_name(r.controller), str(r.run[i]), str(r.seed[i]),
                     *(f"{r.columns[p][i]:.6g}" for p in bundle.parameters),
                     f"{r.radius[i]:.6g}" if np.isfinite(r.radius[i]) else "-", r.failure[i]])
    return rows, len(found)


def sweep_page(bundle: SweepBundle) -> Page:
    """The sweep's tables and figures."""
    metric = "los_rate_rms" if "los_rate_rms" in bundle.metrics else bundle.metrics[0]
    params = bundle.parameters
    labels = [parameter_label(p) for p in params]
    unstable, n_unstable = unstable_rows(bundle)
    n_runs = sum(len(r.run) for r in bundle.runs)
    listed = f"{len(unstable)} of {n_unstable} are listed; every one" if n_unstable > len(unstable) else "each"
    tables = [
        PageTable(id="summary", title="Stability and LOS-rate rms per controller",
                  header=("controller", "runs", "stable", "failed", "rms p50 (mrad/s)", "rms p90", "rms p99", "worst rms",
                          "worst run"),
                  rows=bundle.summary_rows, note=bundle.summary_note + "."),
        PageTable(id="worst", title=f"The worst runs by {metric}", header=("controller", "run", "seed", *labels,
                  *(metric_label(m) for m in bundle.metrics), "failed"), rows=worst_rows(bundle, metric=metric),
                  note=f"The {WORST_ROWS} stable runs of each controller with the largest {metric}, worst first; "
                       f"failed: why a stable run is flagged."),
    ]
    after = [
        PageTable(id="unstable", title=f"Unstable runs ({n_unstable} of {n_runs})",
                  header=("controller", "run", "seed", *labels, "spectral radius", "failure"), rows=unstable,
                  note=f"Runs that could not be built or were unstable, the largest closed-loop spectral radius first: "
                       f"{listed} is in {RESULTS}." if n_unstable
                  else "Every run was stable."),
        PageTable(id="sweep", title="The swept parameters", header=("parameter", "nominal", "distribution"),
                  rows=bundle.spec_rows, note=bundle.spec_note),
    ]
    figures = [PageFigure(html=figure_div(distributions_figure(bundle.runs, metrics=bundle.metrics), div_id="fig-distributions"),
                          caption="Stable runs only, binned on bins common to the controllers; hover a bin for its count.")]
    if params:
        fig = parameters_figure(bundle.runs, parameters=params, metric=metric)
        figures.append(PageFigure(html=figure_div(fig, div_id="fig-parameters"),
                                  caption=f"Hover a cell for how many runs fall in it, a point or a cross for its run "
                                          f"(the {WORST_MARKERS} worst stable runs, the {UNSTABLE_MARKERS} unstable ones with "
                                          f"the largest spectral radius); every run's row is in {RESULTS}."))
    if len(bundle.grid) == 2:
        fig = stability_map_figure(bundle.runs, x=bundle.grid[0], y=bundle.grid[1], metric=metric)
        figures.append(PageFigure(html=figure_div(fig, div_id="fig-stability_map"),
                                  caption="Each cell is one grid point; hover it for its runs."))
    names = ", ".join(display_name(r.controller) for r in bundle.runs)
    return Page(title=f"gimbalstab: robustness sweep, {len(bundle.runs[0].run)} runs of {names}",
                provenance=bundle.provenance, config_toml=bundle.config_toml, config_name=bundle.config_name,
                tables=tables, tables_after=after, figures=figures, png=bundle.png, missing_png=bundle.missing_png,
                data_note=f"Every run's row, at full precision, is in {RESULTS}; the figures hold counts and the marked runs.")


def _spec_note(manifest: dict[str, Any]) -> str:
    spec = manifest["spec"]
    return (f"{manifest.get('runs_per_controller', '?')} runs per controller ({spec.get('samples')} per grid point), "
            f"mode {spec.get('mode')}, {spec.get('duration')} s each; spec hash {str(manifest['spec_hash'])[:12]}.")


def write_sweep_report(directory: Path) -> Path:
    """Build ``report.html`` in a sweep's directory from the files there; returns its path.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    bundle = load_sweep_bundle(directory)  # every file is checked on reading
    return write_page(directory, lambda: sweep_page(bundle), source="results.parquet", malformed=())
