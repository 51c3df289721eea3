"""``gimbalstab selftune``: the self-tuning LQG against the fixed and oracle LQGs, static mode offsets or drifts."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import typer

from gimbalstab.cli.app import app, command_line, option_keys, out_path, progress_display, published, staged_output
from gimbalstab.config.selftune import load_drift_config, load_selftune_config
from gimbalstab.errors import ConfigError
from gimbalstab.report.jsonio import write_json
from gimbalstab.report.selftune import drift_table, selftune_table, write_drift, write_selftune
from gimbalstab.report.tables import format_table
from gimbalstab.selftune.build import design_selftune
from gimbalstab.selftune.drift_runs import drift_scenarios
from gimbalstab.selftune.offsets import check_run_length, static_offsets
from gimbalstab.sweep.selftune_plants import (
    CONTROLLERS,
    PlantSweep,
    PlantSweepSpec,
    check_sweep_length,
    refuse_base_gyro,
    sweep_plants,
    sweep_record,
    write_runs,
)

T = TypeVar("T")
CONFIG_HELP = "TOML file overriding any subset of the brassboard preset, with an optional [selftune] table."


@app.command()
def selftune(
    ctx: typer.Context,
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    out: Path = typer.Option(Path("selftune"), "--out", parser=out_path, metavar="<path>",
                             help="Directory for selftune.json, selftune.txt and the figures (drift.* with --drift)."),
    duration: float | None = typer.Option(None, "--duration",
                                          help="Length of each run, s (default selftune.static_offsets.duration)."),
    drift: bool = typer.Option(False, "--drift",
                               help="Run the drift scenarios of [selftune.drift] instead of the static offsets."),
    sweep: int | None = typer.Option(None, "--sweep", metavar="N",
                                     help="Run N sampled plants (J, damping, modal gain +-30 %, mode frequency -30 "
                                          "to +15 %) instead: selftune_sweep.json and .parquet (default 20 s runs)."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Root seed of --sweep's draws (default 0)."),
) -> None:
    """Static mode offsets, drifts or a plant sweep: the self-tuning LQG against fixed LQGs."""
    if seed is not None and sweep is None:
        raise ConfigError("seeds --sweep's draws, and no --sweep N is given (the offsets and drifts take their "
                          "seeds from the config)", key="--seed")
    if sweep is not None:
        if drift:
            raise ConfigError("runs the plant sweep; --drift runs the drift scenarios, one at a time", key="--sweep")
        scenario, spec, _ = load_selftune_config(config)
        refuse_base_gyro(scenario)
        plants = PlantSweepSpec(runs=sweep, seed=0 if seed is None else seed, duration=20.0 if duration is None else duration)
        check_sweep_length(scenario, plants)
        design = design_selftune(scenario, spec)
        nominal = float(design.schedule.nominal_hz)
        _publish(ctx, out, lambda bar: sweep_plants(scenario, design, plants, progress=bar),
                 lambda result, stage, command: [
                     write_json(stage / "selftune_sweep.json", sweep_record(result, command=command, nominal_hz=nominal)),
                     write_runs(result, stage / "selftune_sweep.parquet")], _sweep_text)
        return
    if drift:
        if duration is not None:
            raise ConfigError("sets the static offsets' runs; a drift profile has its own run_time", key="--duration")
        scenario, spec, drifts = load_drift_config(config)
        refuse_base_gyro(scenario)
        design = design_selftune(scenario, spec)
        _publish(ctx, out, lambda bar: drift_scenarios(scenario, design, drifts, progress=bar),
                 lambda table, stage, command: write_drift(table, design, stage, command=command), drift_table)
        return
    scenario, spec, offsets = load_selftune_config(config)
    refuse_base_gyro(scenario)
    if duration is not None:
        with option_keys(duration="--duration", **{"selftune.static_offsets.duration": "--duration"}):
            offsets = dataclasses.replace(offsets, duration=duration)
            check_run_length(scenario, offsets)
    design = design_selftune(scenario, spec)  # a grid too coarse is refused before any output
    _publish(ctx, out, lambda bar: static_offsets(scenario, design, offsets, progress=bar),
             lambda table, stage, command: write_selftune(table, design, stage, command=command), selftune_table)


def _publish(ctx: typer.Context, out: Path, work: Callable[[Any], T], write: Callable[[T, Path, str], list[Path]],
             text: Callable[[T], str]) -> None:
    """Run ``work`` under a progress bar, write its outputs into ``out`` atomically, and print its table."""
    with staged_output(out) as stage:
        with progress_display() as bar:
            table = work(bar)
        written = published(write(table, stage, command_line(ctx)), stage=stage, out=out)
    typer.echo(text(table))
    typer.echo(f"\nwrote {len(written)} files to {out}/")


def _sweep_text(sweep: PlantSweep) -> str:
    """The summary as a text table, rms in mrad/s."""
    sm = sweep.summary(worst=1)
    rows = []
    for c in CONTROLLERS:
        d: Any = sm[c]
        st, al = d["los_rate_rms_stable"], d["los_rate_rms_all"]
        rows.append([c, f"{100 * d['stable_fraction']:.2f} %", f"{1e3 * st['p50']:.4f}", f"{1e3 * st['p99']:.4f}",
                     f"{1e3 * al['p50']:.4f}", f"{1e3 * al['p99']:.4f}"])
    return format_table(["controller", "stable", "p50 rms, stable", "p99 rms, stable", "p50 rms, all",
                         "p99 rms, all"], rows) + f"\n{sweep.spec.runs} plants of {sweep.spec.duration:g} s, rms in mrad/s"
