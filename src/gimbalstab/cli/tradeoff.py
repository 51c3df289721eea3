"""``gimbalstab tradeoff``: error against margin for the LQG, the PI + notch and the H-infinity design, at delta = 0 and T."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import typer

from gimbalstab.cli.advice import designed
from gimbalstab.cli.app import (
    app,
    check_run_length,
    comma_items,
    command_line,
    option_keys,
    out_path,
    progress_display,
    published,
    staged_output,
)
from gimbalstab.cli.compare import _floats
from gimbalstab.config import load_scenario
from gimbalstab.config.design_file import (
    DesignFile,
    hinf_design_file,
    lqg_design_file,
    pi_notch_design_file,
    save_design,
    scalar_margins,
)
from gimbalstab.config.dump import scenario_to_toml
from gimbalstab.design.hinf import HinfWeights
from gimbalstab.errors import ConfigError
from gimbalstab.report.tradeoff import restart_table, tradeoff_table, write_tradeoff
from gimbalstab.report.tradeoff_html import write_tradeoff_data, write_tradeoff_report
from gimbalstab.params import Scenario
from gimbalstab.tuning.evaluate import DEFAULT_TEST_SEEDS
from gimbalstab.tuning.hinf_space import hinf_design
from gimbalstab.tuning.lqg_space import lqg_design
from gimbalstab.tuning.search import make_spec
from gimbalstab.tuning.tradeoff import (
    DEFAULT_RESTARTS,
    DEFAULT_STARTS,
    FAMILIES,
    GAIN_MARGINS_DB,
    SENSORS,
    TRADEOFF_DESIGNS,
    TradeoffPoint,
    TradeoffSpec,
    tradeoff as run_tradeoff,
    with_sensors,
)

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset."
HINF_HELP = ("The H-infinity family's weights to start from, name=value,... (names of the mixed-sensitivity weights: "
             + ", ".join(f.name for f in dataclasses.fields(HinfWeights)) + "; the others keep their defaults).")


SENSORS_HELP = ("The sensor sets, comma-separated: gyro (the LOS gyro alone), gyro+base (with a base gyro and its "
                "friction feed-forward, [base_gyro]; docs/base-sensor.md); every family gets the same set.")


def parse_sensors(text: str) -> tuple[str, ...]:
    """``--sensors``: names from :data:`SENSORS`, comma-separated, each once; errors name the option and the choices."""
    names = comma_items(text, option="--sensors")
    bad = [x for x in names if x not in SENSORS]
    if not names or bad or len(set(names)) != len(names):
        found = ", ".join(bad) if bad else (text or "none")
        raise ConfigError(f"must be some of {', '.join(SENSORS)} (each once), found {found!r}", key="--sensors")
    return names


def parse_hinf_weights(text: str | None) -> HinfWeights | None:
    """``--hinf-weights``: ``name=value,...`` over :class:`HinfWeights`' defaults; errors name the option and weight."""
    if text is None:
        return None
    names = {f.name for f in dataclasses.fields(HinfWeights)}
    given: dict[str, float] = {}
    for item in comma_items(text, option="--hinf-weights"):
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or name not in names:
            raise ConfigError(f"must be name=value with a name among {', '.join(sorted(names))}, found {item!r}",
                              key="--hinf-weights")
        try:
            given[name] = float(value)
        except ValueError:
            raise ConfigError(f"must be a number, found {value.strip()!r}", key=f"--hinf-weights {name}") from None
    try:
        return HinfWeights(**given)
    except ConfigError as e:
        raise ConfigError(e.message, key=f"--hinf-weights {e.key}") from None


def check_hinf_weights(weights: HinfWeights, scenario: Scenario, delays: tuple[float, ...]) -> None:
    """Refuse, before the survey, weights whose synthesis fails at one of the delays, naming the weight to relax."""
    for d in delays:
        s = dataclasses.replace(scenario, sampling=dataclasses.replace(scenario.sampling, delay=d))
        try:
            hinf_design(s, dataclasses.asdict(weights), explain=True)
        except ConfigError as e:
            raise ConfigError(f"at delay {d:g} s: {e.message}", key=f"--hinf-weights {e.key}") from None


def point_design(point: TradeoffPoint, spec: TradeoffSpec, scenario: Scenario) -> DesignFile:
    """The design file of one found trade-off point, rebuilt from its parameters at its delay.

    The LQG is the delay-aware design with the point's weights, the PI + notch the tuned
    one with its gains: the controllers the trade-off evaluated.
    """
    s = dataclasses.replace(with_sensors(scenario, point.sensors),
                            sampling=dataclasses.replace(scenario.sampling, delay=point.delay))
    x = point.parameters
    made = {"source": "gimbalstab tradeoff", "sensors": point.sensors, "delay_aware": point.family == "lqg",
            "gain_margin_db": point.gain_margin_db,
            "phase_margin_deg": spec.min_phase_margin_deg, **x, "training_los_rate_rms": point.training_rms,
            "test_los_rate_rms_mean": point.test_mean, "test_los_rate_rms_std": point.test_std}
    margins = scalar_margins(dict(point.margins))
    if point.family == "hinf":
        return hinf_design_file(hinf_design(s, x), s, made=made, margins=margins)
    if point.family == "lqg":
        return lqg_design_file(lqg_design(s, x), s, made=made, margins=margins)
    pi = make_spec(s, spec.pi, kp=x["kp"], corner_hz=x["integral_corner_hz"], radius=x["notch_radius"])
    return pi_notch_design_file(pi, s, made=made, margins=margins)


def write_point_designs(points: list[TradeoffPoint], spec: TradeoffSpec, scenario: Scenario, folder: Path) -> list[Path]:
    """One design file per found point, at its :attr:`TradeoffPoint.design_file`; a point no design met has none."""
    return [
        save_design(folder / Path(str(p.design_file)).name, point_design(p, spec, scenario))
        for p in points if p.found
    ]


def provenance_configs(scenario: Scenario, sensors: tuple[str, ...]) -> tuple[str, dict[str, str]]:
    """The text of ``config.toml``, the config of the first sensor set's runs, and the other sets' files.

    Each is the scenario as the runs used it (:func:`with_sensors`: only ``base_gyro.enabled``
    differs), headed by a comment saying which runs used it. A two-sensor run's gyro+base runs
    have theirs in ``config_base.toml`` beside it, so ``simulate --config`` of either runs its designs.
    """
    names = {x: "config.toml" if i == 0 else "config_base.toml" for i, x in enumerate(sensors)}
    texts = {}
    for x, name in names.items():
        others = "; ".join(f"the {y} runs': {names[y]}" for y in sensors if y != x)
        head = f"# the config of the --sensors {x} runs (base_gyro.enabled = {str(x != 'gyro').lower()})"
        texts[name] = head + (f"; {others}" if others else "") + "\n" + scenario_to_toml(with_sensors(scenario, x))
    return texts.pop("config.toml"), texts


@app.command()
def tradeoff(
    ctx: typer.Context,
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    out: Path = typer.Option(Path("tradeoff"), "--out", parser=out_path, metavar="<path>", help="Directory for the figure, tradeoff.json and the table."),
    gm: str = typer.Option(",".join(f"{g:g}" for g in GAIN_MARGINS_DB), "--gm", help="Demanded gain margins, dB."),
    pm: float = typer.Option(40.0, "--pm", help="Demanded phase margin, deg."),
    delays: str | None = typer.Option(None, "--delays", help="Delays, s, comma-separated (default: 0 and T)."),
    test_seeds: int = typer.Option(4, "--test-seeds", help="Number of test seeds (101, 102, ...)."),
    test_duration: float | None = typer.Option(None, "--test-duration", help="Length of each test run, s."),
    refine: bool = typer.Option(True, "--refine/--no-refine", help="Pattern-search from each start."),
    starts: int = typer.Option(DEFAULT_STARTS, "--starts", help="Sobol starts over the LQG's weights (a power of two)."),
    restarts: int = typer.Option(DEFAULT_RESTARTS, "--restarts", help="Local searches per demand from the best starts."),
    html: bool = typer.Option(True, "--html/--no-html", help="Also write provenance.json, config.toml and report.html."),
    families: str = typer.Option(",".join(FAMILIES), "--families", help="The design families to survey, comma-separated."),
    hinf_weights: str | None = typer.Option(None, "--hinf-weights", metavar="name=value,...", help=HINF_HELP),
    sensors: str = typer.Option("gyro", "--sensors", help=SENSORS_HELP),
) -> None:
    """Best LOS-rate rms of the LQG, the PI + notch and the H-infinity design against the demanded gain margin, at delta = 0 and T."""
    chosen_sensors = parse_sensors(sensors)
    s = load_scenario(config)
    designed(s)  # an impossible plant is refused before the runs
    margins = _floats(gm, "--gm") or ()
    chosen = _floats(delays, "--delays")
    if chosen is None:
        chosen = (0.0, s.sampling.period)
    if not 1 <= test_seeds <= len(DEFAULT_TEST_SEEDS):
        raise ConfigError(f"must lie in [1, {len(DEFAULT_TEST_SEEDS)}], found {test_seeds}", key="--test-seeds")
    for d in chosen:
        if not 0.0 <= d <= s.sampling.period:
            raise ConfigError(f"each must lie in [0, T] = [0, {s.sampling.period}] s, found {d!r}", key="--delays")
    check_run_length(s, test_duration, option="--test-duration")
    start = parse_hinf_weights(hinf_weights)
    chosen_families = comma_items(families, option="--families")
    with option_keys(gain_margins_db="--gm", min_phase_margin_deg="--pm", delays="--delays", test_duration="--test-duration",
                     starts="--starts", restarts="--restarts", families="--families"):
        spec = TradeoffSpec(
            delays=tuple(chosen),
            gain_margins_db=tuple(margins),
            min_phase_margin_deg=pm,
            test_seeds=DEFAULT_TEST_SEEDS[:test_seeds],
            test_duration=test_duration,
            refine=refine,
            starts=starts,
            restarts=restarts,
            families=chosen_families,
            hinf_start=start,
            sensors=chosen_sensors,
        )
    if start is not None and "hinf" in spec.families:
        check_hinf_weights(start, s, spec.delays)
    with staged_output(out) as stage:  # fail on a bad --out before the survey, not after
        with progress_display() as bar:
            points = run_tradeoff(s, spec, progress=bar)
        files = write_tradeoff(points, spec, s, stage)
        files += write_point_designs(points, spec, s, stage / TRADEOFF_DESIGNS)
        if html:
            seeds = {"lqg and hinf training": spec.lqg.training_seed, "pi-notch training": spec.pi.training_seed,
                     "test": list(spec.test_seeds)}
            config_toml, others = provenance_configs(s, spec.sensors)
            files += write_tradeoff_data(stage, command=command_line(ctx), config_toml=config_toml, seeds=seeds)
            for name, text in others.items():
                (stage / name).write_text(text, encoding="utf-8")
                files.append(stage / name)
            files.append(write_tradeoff_report(stage))
        written = published(files, stage=stage, out=out)
    typer.echo(tradeoff_table(points))
    typer.echo("\nsearch: restarts per demand (a spread over 3 % is not converged)\n" + restart_table(points))
    typer.echo(f"\nwrote {len(written)} files to {out}/")
    if html:
        typer.echo(f"open {out / 'report.html'} in a browser")
