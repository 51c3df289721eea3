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
from gimbalstab.report.selftune import drift_table, selftune_table, write_drift, write_selftune
from gimbalstab.selftune.build import design_selftune
from gimbalstab.selftune.drift_runs import drift_scenarios
from gimbalstab.selftune.offsets import check_run_length, static_offsets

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
) -> None:
    """Static mode offsets or drifts: the self-tuning LQG, the paper's fixed LQG, the robust fallback and the oracle."""
    if drift:
        if duration is not None:
            raise ConfigError("sets the static offsets' runs; a drift profile has its own run_time", key="--duration")
        scenario, spec, drifts = load_drift_config(config)
        design = design_selftune(scenario, spec)
        _publish(ctx, out, lambda bar: drift_scenarios(scenario, design, drifts, progress=bar),
                 lambda table, stage, command: write_drift(table, design, stage, command=command), drift_table)
        return
    scenario, spec, offsets = load_selftune_config(config)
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
