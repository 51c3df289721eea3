"""``gimbalstab tune`` and ``gimbalstab compare``: the conventional baseline and the head-to-head."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from gimbalstab.cli.advice import designed
from gimbalstab.cli.design_files import BOTH_HELP, OTHER_PLANT_HELP, designs_by_family, pi_spec_of
from gimbalstab.cli.app import (
    app,
    check_run_length,
    comma_items,
    command_line,
    option_keys,
    check_out,
    out_path,
    progress_display,
    published,
    staged_output,
)
from gimbalstab.config import load_scenario
from gimbalstab.config.dump import scenario_to_toml
from gimbalstab.config.design_file import pi_notch_design_file, save_design, scalar_margins
from gimbalstab.design import pi_notch_fixed_gain
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.report.compare import compare as run_compare
from gimbalstab.report.compare import comparison_table, write_comparison
from gimbalstab.report.compare_html import write_comparison_data, write_comparison_report
from gimbalstab.tuning import TuningSpec, evaluate_seeds, tune_pi_notch

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset."
MAX_TEST_SEEDS = 1000  # each is a full-length run: 1000 of 20 s take minutes, more is a typo


def _floats(text: str | None, what: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    items = comma_items(text, option=what)  # a ConfigError is a ValueError too: outside the try
    try:
        return tuple(float(x) for x in items)
    except ValueError:
        raise ConfigError(f"must be comma-separated numbers, found {text!r}", key=what) from None


def _scenario(config: Path | None, *, duration: float | None = None, seed: int | None = None) -> Scenario:
    sim: dict[str, Any] = {}
    if duration is not None:
        sim["duration"] = duration
    if seed is not None:
        sim["seed"] = seed
    return load_scenario(config, overrides={"simulation": sim} if sim else None)


@app.command()
def tune(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    out: Path = typer.Option(
        Path("pi_notch.toml"), "--out", parser=out_path, metavar="<path>", help="Where to write the tuned design file (TOML; --design of every command reads it)."
    ),
    min_gm: float = typer.Option(6.0, "--min-gm", help="Least gain margin, both ways, dB."),
    min_pm: float = typer.Option(40.0, "--min-pm", help="Least |phase margin|, deg."),
    gain_stabilise: bool = typer.Option(False, "--gain-stabilise", help="Also demand |L| <= -6 dB across the mode band."),
    notch: str | None = typer.Option(
        None, "--notch", help="Notch frequencies, Hz, comma-separated (default: one at each of the config's modes)."
    ),
    train_seed: int = typer.Option(1, "--train-seed", help="Seed of the training runs."),
    train_duration: float = typer.Option(3.0, "--train-duration", help="Length of each training run, s."),
    kp_grid: str | None = typer.Option(None, "--kp-grid", help="Coarse grid of Kp, comma-separated."),
    corner_grid: str | None = typer.Option(None, "--corner-grid", help="Coarse grid of the integral corner, Hz."),
    radius_grid: str | None = typer.Option(None, "--radius-grid", help="Coarse grid of the notch pole radius."),
    test_seeds: int = typer.Option(8, "--test-seeds", help="Number of test seeds (101, 102, ...), at most 1000; 0 skips the evaluation."),
    test_duration: float | None = typer.Option(None, "--test-duration", help="Length of each test run, s (default: the config's)."),
) -> None:
    """Tune a PI + notch for least LOS-rate rms under margin limits, evaluate it on test seeds, save it."""
    s = _scenario(config)
    # Every option is checked here, before the tuning starts.
    if not 0 <= test_seeds <= MAX_TEST_SEEDS:
        raise ConfigError(f"must lie in [0, {MAX_TEST_SEEDS}] (0 skips the evaluation), found {test_seeds}", key="--test-seeds")
    if train_seed < 0:
        raise ConfigError(f"must be >= 0, found {train_seed}", key="--train-seed")
    notches = None if notch is None else (_floats(notch, "--notch") or ())  # None: one at each mode
    for f in notches or ():
        if not 0.0 < f < s.sampling.nyquist_hz:
            raise ConfigError(
                f"each must lie in (0, {s.sampling.nyquist_hz:g}) Hz, below the Nyquist frequency of "
                f"sampling.period = {s.sampling.period:g} s, found {f!r}",
                key="--notch",
            )
    check_run_length(s, train_duration, option="--train-duration")
    check_run_length(s, test_duration, option="--test-duration")
    kw: dict[str, Any] = {}
    for key, option, text in (
        ("kp_grid", "--kp-grid", kp_grid), ("corner_grid_hz", "--corner-grid", corner_grid),
        ("radius_grid", "--radius-grid", radius_grid),
    ):
        values = _floats(text, option)
        if values is not None:
            kw[key] = values
    with option_keys(
        min_gain_margin_db="--min-gm", min_phase_margin_deg="--min-pm", notch_frequencies_hz="--notch",
        training_seed="--train-seed", duration="--train-duration",
        kp_grid="--kp-grid", corner_grid_hz="--corner-grid", radius_grid="--radius-grid",
    ):
        tuning = TuningSpec(
            min_gain_margin_db=min_gm,
            min_phase_margin_deg=min_pm,
            gain_stabilise=gain_stabilise,
            notch_frequencies_hz=notches,
            training_seed=train_seed,
            duration=train_duration,
            **kw,
        )
    seeds = tuple(range(101, 101 + test_seeds)) if test_seeds > 0 else ()
    if train_seed in seeds:
        raise ConfigError(f"the training seed {train_seed} is among the test seeds 101..{100 + test_seeds}", key="--train-seed")
    check_out(out, is_file=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    with progress_display() as bar:
        result = tune_pi_notch(s, tuning, progress=bar)
        evaluation = None
        if seeds:
            evaluation = evaluate_seeds(pi_notch_fixed_gain(result.spec), scenario=s, seeds=seeds,
                                        duration=test_duration, training_seed=train_seed)
    m = result.margins
    meta: dict[str, Any] = {
        "delay_aware": False,
        "training_seed": train_seed,
        "training_duration": train_duration,
        "training_los_rate_rms": result.training_rms,
        "min_gain_margin_db": min_gm,
        "min_phase_margin_deg": min_pm,
        "gain_stabilise": gain_stabilise,
        "candidates": len(result.candidates),
    }
    if evaluation is not None:
        meta["test"] = evaluation.to_dict()
    meta["source"] = "gimbalstab tune"
    save_design(out, pi_notch_design_file(result.spec, s, made=meta, margins=scalar_margins(m.to_dict())))
    sp = result.spec
    typer.echo(f"Kp = {sp.kp:.6g}, integral corner = {sp.integral_corner_hz:.6g} Hz, notch radius = "
               f"{', '.join(f'{n.radius:.6g}' for n in sp.notches) or '-'}")
    typer.echo(f"margins: GM [{m.gain_margin_lower_db:+.2f}, {m.gain_margin_upper_db:+.2f}] dB, PM {m.phase_margin_deg:.2f} deg, "
               f"delay margin {m.delay_margin_s * 1e3:.3f} ms")
    typer.echo(f"training LOS-rate rms {result.training_rms * 1e3:.4f} mrad/s (seed {train_seed}, {train_duration:g} s)")
    if evaluation is not None:
        typer.echo(f"test LOS-rate rms over {len(seeds)} seeds ({evaluation.duration:g} s): mean "
                   f"{evaluation.mean * 1e3:.4f} mrad/s, std {evaluation.std * 1e3:.4f}, "
                   f"range [{evaluation.rms.min() * 1e3:.4f}, {evaluation.rms.max() * 1e3:.4f}]")
    typer.echo(f"wrote {out}")


@app.command()
def compare(
    ctx: typer.Context,
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    design: list[Path] | None = typer.Option(None, "--design", help=BOTH_HELP),
    other_plant: bool = typer.Option(False, "--other-plant", help=OTHER_PLANT_HELP),
    out: Path = typer.Option(Path("results/compare"), "--out", parser=out_path, metavar="<path>", help="Directory for the figures, table and compare.json."),
    duration: float | None = typer.Option(None, "--duration", help="Simulated time, s (default 20)."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of every random stream (default 1)."),
    html: bool = typer.Option(
        True, "--html/--no-html", help="Also write both runs' signals, config.toml and the one-page report.html."
    ),
) -> None:
    """Compare the paper's LQG with the PI + notch: PSDs (Figs 9, 10), time histories, margins, report.html."""
    s = _scenario(config, duration=duration, seed=seed)
    chosen = designs_by_family(design, s, other_plant=other_plant)
    spec = pi_spec_of(chosen, s)
    if "lqg" not in chosen:
        designed(s)  # an impossible plant is refused before the runs
    lqg_form = chosen["lqg"].form if "lqg" in chosen else None
    with staged_output(out) as stage:  # fail on a bad --out before the runs, not after
        with progress_display() as bar:
            cmp = run_compare(s, spec, lqg_form=lqg_form, progress=bar)
        files = write_comparison(cmp, stage)
        if html:
            files += write_comparison_data(cmp, stage, command=command_line(ctx), config_toml=scenario_to_toml(s))
            files.append(write_comparison_report(stage))
        written = published(files, stage=stage, out=out)
    typer.echo(comparison_table(cmp.summary))
    typer.echo(f"\nwrote {len(written)} files to {out}/")
    if html:
        typer.echo(f"open {out / 'report.html'} in a browser")
