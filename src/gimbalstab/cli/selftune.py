"""``gimbalstab selftune``: the self-tuning LQG against the fixed and oracle LQGs over static mode offsets."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import typer

from gimbalstab.cli.app import app, command_line, option_keys, out_path, progress_display, published, staged_output
from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.report.selftune import selftune_table, write_selftune
from gimbalstab.selftune.build import design_selftune
from gimbalstab.selftune.offsets import check_run_length, static_offsets

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset, with an optional [selftune] table."


@app.command()
def selftune(
    ctx: typer.Context,
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    out: Path = typer.Option(Path("selftune"), "--out", parser=out_path, metavar="<path>",
                             help="Directory for selftune.json, selftune.txt and the figure."),
    duration: float | None = typer.Option(None, "--duration",
                                          help="Length of each run, s (default selftune.static_offsets.duration)."),
) -> None:
    """Static mode offsets: the self-tuning LQG, the paper's fixed LQG, the robust fallback and the oracle LQG."""
    scenario, spec, offsets = load_selftune_config(config)
    if duration is not None:
        with option_keys(duration="--duration", **{"selftune.static_offsets.duration": "--duration"}):
            offsets = dataclasses.replace(offsets, duration=duration)
            check_run_length(scenario, offsets)
    design = design_selftune(scenario, spec)  # a grid too coarse is refused before any output
    with staged_output(out) as stage:
        with progress_display() as bar:
            table = static_offsets(scenario, design, offsets, progress=bar)
        written = published(write_selftune(table, design, stage, command=command_line(ctx)), stage=stage, out=out)
    typer.echo(selftune_table(table))
    typer.echo(f"\nwrote {len(written)} files to {out}/")
