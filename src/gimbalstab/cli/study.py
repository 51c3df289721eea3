"""``gimbalstab study ...``: studies that answer one of the paper's claims with numbers.

``study`` is a command group so that later studies join it as sub-commands; its first
is ``study friction``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from gimbalstab.cli.advice import designed
from gimbalstab.cli.design_files import BOTH_HELP, OTHER_PLANT_HELP, designs_by_family, pi_spec_of
from gimbalstab.cli.app import app, command_line, out_path, progress_display, published, staged_output
from gimbalstab.config import load_scenario
from gimbalstab.config.dump import scenario_to_toml
from gimbalstab.report.study import friction_study, parse_laws, study_table, write_study
from gimbalstab.report.study_html import write_study_data, write_study_report

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset."

study_app = typer.Typer(
    help="Studies of the paper's claims across the model library.",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(study_app, name="study")


@study_app.command("friction")
def friction(
    ctx: typer.Context,
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    out: Path = typer.Option(Path("results/study_friction"), "--out", parser=out_path, metavar="<path>", help="Directory for the figures, study.json and the table."),
    duration: float | None = typer.Option(None, "--duration", help="Simulated time of each run, s (default 20)."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of every random stream (default 1); shared by all runs."),
    laws: str | None = typer.Option(None, "--laws", help="Friction laws, comma-separated (default: every registered law)."),
    design: list[Path] | None = typer.Option(None, "--design", help=BOTH_HELP),
    other_plant: bool = typer.Option(False, "--other-plant", help=OTHER_PLANT_HELP),
    html: bool = typer.Option(
        True, "--html/--no-html", help="Also write every run's signals, config.toml and the one-page report.html."
    ),
) -> None:
    """Run the paper's LQG, no control and the PI + notch under every friction law, and tabulate."""
    chosen = parse_laws(laws)
    sim: dict[str, Any] = {}
    if duration is not None:
        sim["duration"] = duration
    if seed is not None:
        sim["seed"] = seed
    s = load_scenario(config, overrides={"simulation": sim} if sim else None)
    designs = designs_by_family(design, s, other_plant=other_plant)
    spec = pi_spec_of(designs, s)
    designed(s)  # an impossible plant is refused before the runs (the study keeps the paper's design)
    lqg_form = designs["lqg"].form if "lqg" in designs else None
    with staged_output(out) as stage:  # fail on a bad --out before the runs, not after
        with progress_display() as bar:
            study = friction_study(s, spec, laws=chosen, lqg_form=lqg_form, progress=bar)
        files = write_study(study, stage)
        if html:
            files += write_study_data(study, stage, command=command_line(ctx), config_toml=scenario_to_toml(s))
            files.append(write_study_report(stage))
        written = published(files, stage=stage, out=out)
    typer.echo(study_table(study.rows))
    typer.echo(f"\nwrote {len(written)} files to {out}/")
    if html:
        typer.echo(f"open {out / 'report.html'} in a browser")
