"""The core commands: ``design``, ``simulate`` and ``reproduce``."""

from __future__ import annotations

import json
import warnings
from contextlib import ExitStack
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import typer

from gimbalstab.cli.advice import designed, explain_design_error
from gimbalstab.cli.design_files import (
    DESIGN_HELP,
    OTHER_PLANT_HELP,
    advice_lines,
    controller_pole_radius,
    design_runtime,
    read_design,
    read_from_tradeoff,
    write_design_page,
)
from gimbalstab.cli.app import app, check_out, command_line, option_keys, out_path, progress_display, published, staged_output
from gimbalstab.config import load_faults, load_scenario
from gimbalstab.config.design_file import DesignFile, lqg_design_file, save_design, scalar_margins
from gimbalstab.config.dump import scenario_to_toml
from gimbalstab.controllers import Controller, InnovationMonitor, NoControl, PaperLQG, lqg_innovation_monitor
from gimbalstab.controllers.fixed_gain import FaultPolicy, FixedGainController
from gimbalstab.analysis import linear_loop_check
from gimbalstab.analysis.margins import LoopMargins, fixed_gain_loop, loop_margins
from gimbalstab.design import LQGDesign, design_scenario
from gimbalstab.errors import ConfigError, ConfigWarning, DesignError, WeightRangeError
from gimbalstab.model.faults import Fault
from gimbalstab.params import Scenario
from gimbalstab.report import reproduce as run_reproduction
from gimbalstab.report import write_reproduction
from gimbalstab.report.bundle import write_reproduction_data
from gimbalstab.report.html import write_reproduction_report
from gimbalstab.report.jsonio import json_safe, write_json
from gimbalstab.report.rebuild import write_report
from gimbalstab.report.pipeline import metrics_only_summary, run_summary
from gimbalstab.report.tables import claims_table, format_table
from gimbalstab.sim import sampled_plant, simulate as run_simulation

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset."


class DesignFamily(str, Enum):
    lqg = "lqg"
    pi_notch = "pi-notch"
    hinf = "hinf"


class ControllerName(str, Enum):
    lqg = "lqg"
    none = "none"


def _scenario(config: Path | None, *, duration: float | None = None, seed: int | None = None) -> Scenario:
    overrides: dict[str, Any] = {}
    if duration is not None:
        overrides.setdefault("simulation", {})["duration"] = duration
    if seed is not None:
        overrides.setdefault("simulation", {})["seed"] = seed
    return load_scenario(config, overrides=overrides)


def _faults_within(faults: tuple[Fault, ...], *, duration: float) -> tuple[Fault, ...]:
    """``faults``, refused (naming ``faults[i].start``) if one starts after the run has ended."""
    for i, f in enumerate(faults):
        if f.start >= duration:
            raise ConfigError(f"the fault starts at {f.start:g} s, after the run's end at simulation.duration = "
                              f"{duration:g} s", key=f"faults[{i}].start")
    return faults


def _poles(values: np.ndarray) -> list[list[float]]:
    return [[float(p.real), float(p.imag)] for p in values]


def design_json(design: LQGDesign, margins: LoopMargins, *, delay: float) -> dict[str, Any]:
    """The ``design --json`` contract: Ad, Bd (= B0 + B1), B0, B1, C, K, G, the gains, the poles and the margins."""
    p = design.plant
    out: dict[str, Any] = {
        "Ad": p.Ad.tolist(),
        "Bd": p.Bd.tolist(),
        "B0": p.B0.tolist(),
        "B1": p.B1.tolist(),
        "C": p.C.tolist(),
        "K": design.K.tolist(),
        "G": design.G.tolist(),
        "command_gain": design.command_gain,
        "previous_control_gain": design.previous_control_gain,
        "states": list(design.plant.states.names),
        "estimator_poles": _poles(design.estimator_poles),
        "regulator_poles": _poles(design.regulator_poles),
        "delay": delay,
        "margins": margins.to_dict(),
    }
    return out


def margin_lines(m: LoopMargins, *, delay: float, period: float) -> list[str]:
    """The loop margins of a design, as a reader wants them, one line each."""
    if not m.stable:
        radius = max(abs(m.closed_loop_poles))
        return [
            f"loop at the plant input, delay {delay * 1e3:g} ms: UNSTABLE (closed-loop spectral radius {radius:.4f});"
            " this design does not tolerate this delay: try --delay-aware"
        ]
    pms = ", ".join(f"{c.value:+.1f} deg at {c.frequency_hz:.1f} Hz" for c in m.gain_crossovers)
    lines = [
        f"loop at the plant input, delay {delay * 1e3:g} ms: {'stable' if m.stable else 'UNSTABLE'}",
        f"  stable gain interval [{m.gain_margin_lower_db:+.2f}, {m.gain_margin_upper_db:+.2f}] dB",
        f"  phase margins {pms} (smallest |PM| {m.phase_margin_deg:.1f} deg)",
        f"  delay margin {m.delay_margin_s * 1e3:.3f} ms on top of the {delay * 1e3:g} ms delay; min |1 + L| = {m.min_return_difference:.3f}",
    ]
    if m.stable and m.delay_margin_s < period:
        lines.append("  warning: less than one sample of extra computation delay destabilises this design")
    return lines


@app.command()
def design(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print the design as one JSON object."),
    delay_aware: bool = typer.Option(
        False, "--delay-aware", help="Design for the config's sampling.delay (u_{k-1} in the model) instead of the paper's zero-delay LQG."
    ),
    ltr: float = typer.Option(0.0, "--ltr", help="Loop-transfer recovery: input torque noise PSD, (in-oz)^2/Hz (with --delay-aware)."),
    out: Path | None = typer.Option(
        None, "--out", parser=out_path, metavar="<path>", help="Write the design file (e.g. design.toml) that --design of every command reads."
    ),
    from_tradeoff: Path | None = typer.Option(
        None, "--from-tradeoff", metavar="DIR", help="Take the design a `gimbalstab tradeoff --out DIR` chose (with --gm, --delay)."
    ),
    gm: float | None = typer.Option(None, "--gm", help="With --from-tradeoff: the demanded gain margin of the point, dB."),
    delay_point: float | None = typer.Option(
        None, "--delay", help="With --from-tradeoff: the delay of the point, s (default the config's sampling.delay)."
    ),
    family: DesignFamily = typer.Option(DesignFamily.lqg, "--family", help="With --from-tradeoff: which family's point."),
    sensors: str | None = typer.Option(
        None, "--sensors", help="With --from-tradeoff: the point's sensor set, gyro or gyro+base (default gyro)."
    ),
) -> None:
    """Design the paper's LQG: Kalman filter and LQR with friction cancellation (eq 16), with its margins."""
    s = _scenario(config)
    if out is not None:
        check_out(out, is_file=True)
    delay = s.loop_delay
    if from_tradeoff is None:
        for option, value in (("--gm", gm), ("--delay", delay_point), ("--sensors", sensors)):
            if value is not None:
                raise ConfigError("picks a trade-off point: use it with --from-tradeoff DIR", key=option)
    if from_tradeoff is not None:
        if delay_aware or ltr != 0.0 or as_json:
            raise ConfigError("takes the design as the trade-off made it: drop --delay-aware, --ltr and --json",
                              key="--from-tradeoff")
        if gm is None:
            raise ConfigError("required with --from-tradeoff: the demanded gain margin of the point, dB", key="--gm")
        path, chosen = read_from_tradeoff(from_tradeoff, s, family=family.value, gain_margin_db=gm, sensors=sensors or "gyro",
                                          delay=delay if delay_point is None else delay_point)
        margins = loop_margins(fixed_gain_loop(s, chosen.form, delay=delay))
        typer.echo(f"{chosen.family} design from {path}: order {chosen.form.order}, "
                   + ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in chosen.made.items()))
        if chosen.sensors == "gyro+base":
            typer.echo("it runs with the base gyro's feed-forward: give each run a config with [base_gyro] enabled = true "
                       "(the trade-off's config.toml or config_base.toml)")
        _design_report(margins, chosen, s, delay_aware=bool(chosen.made.get("delay_aware", False)), out=out)
        return
    if ltr != 0.0 and not delay_aware:
        raise ConfigError("loop-transfer recovery needs --delay-aware", key="--ltr")
    if not delay_aware:
        d = designed(s)  # a plant no LQG can be designed for is explained in the plant's keys
    else:
        with option_keys(input_noise_psd="--ltr"):
            try:
                d = design_scenario(s, delay_aware=True, input_noise_psd=ltr)
            except WeightRangeError as exc:  # out of its valid range: --ltr by option_keys, a config's weight explained
                if exc.key == "input_noise_psd":
                    raise
                raise explain_design_error(s, exc) from None
            except DesignError as exc:
                if ltr == 0.0:
                    raise explain_design_error(s, exc) from None
                designed(s)  # a plant no LQG can be designed for is explained in the plant's keys
                raise ConfigError(
                    f"no stabilising delay-aware design with this loop-transfer recovery, found {ltr:g}; "
                    "use a smaller --ltr (0 recovers nothing)",
                    key="--ltr",
                ) from None
    form = d.controller()
    margins = loop_margins(fixed_gain_loop(s, form, delay=delay))
    made = {"source": "gimbalstab design", "delay_aware": delay_aware, "input_noise_psd": ltr,
            "control_weight": s.regulator.control_weight, "process_noise_psd": s.estimator.process_noise_psd,
            "measurement_noise_psd": s.estimator.measurement_noise_psd}
    written = lqg_design_file(d, s, made=made, margins=scalar_margins(margins.to_dict()))
    if as_json:
        if out is not None:
            save_design(out, written)
        typer.echo(json.dumps(json_safe(design_json(d, margins, delay=delay)), allow_nan=False))
        return
    names = [f"x{i + 1} {name}" for i, name in enumerate(d.plant.states.names)]
    rows = [[n, f"{k:+.6e}", f"{g:+.6e}"] for n, k, g in zip(names, d.K, d.G)]
    typer.echo(format_table(["state", "K (current form)", "G"], rows))
    typer.echo(f"command gain g1/K_G = {d.command_gain:.6g}")
    if delay_aware:
        typer.echo(f"gain on the previous control g_u = {d.previous_control_gain:.6g}")
    est = max(abs(d.estimator_poles))
    reg = max(abs(d.regulator_poles))
    typer.echo(f"largest |pole|: estimator {est:.6f}, regulator {reg:.6f}")
    _design_report(margins, written, s, delay_aware=delay_aware, out=out)


def _design_report(margins: LoopMargins, d: DesignFile, s: Scenario, *, delay_aware: bool, out: Path | None) -> None:
    """The margins, the controller's own pole, the advice, and the design file written to ``out``."""
    period, delay = s.sampling.period, s.loop_delay
    for line in margin_lines(margins, delay=delay, period=period):
        typer.echo(line)
    for line in advice_lines(margins, period=period, delay=delay, delay_aware=delay_aware,
                             pole_radius=controller_pole_radius(d), from_tradeoff=d.made.get("source") == "gimbalstab tradeoff"):
        typer.echo(line)
    if out is not None:
        typer.echo(f"wrote {save_design(out, d)}")


@app.command()
def simulate(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    controller: ControllerName = typer.Option(ControllerName.lqg, "--controller", help="Controller to run."),
    duration: float | None = typer.Option(None, "--duration", help="Simulated time, s (default from the config)."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of every random stream."),
    out: Path | None = typer.Option(None, "--out", parser=out_path, metavar="<path>", help="Directory for signals.csv, run.json and metrics.json."),
    design: Path | None = typer.Option(None, "--design", help=DESIGN_HELP),
    other_plant: bool = typer.Option(False, "--other-plant", help=OTHER_PLANT_HELP),
) -> None:
    """Simulate the closed loop under base motion, friction and gyro noise, and the config's [[faults]] if it has any.

    With [[faults]] the controller runs as `gimbalstab faults` and the generated C run it: with
    the fail-safe input checks and, for an LQG, its innovation monitor (docs/faults.md).
    """
    s = _scenario(config, duration=duration, seed=seed)
    faults = _faults_within(load_faults(config) if config is not None else (), duration=s.simulation.duration)
    plant = sampled_plant(s)
    ctrl: Controller
    monitor: InnovationMonitor | None = None
    if design is not None:
        if controller is not ControllerName.lqg:
            raise ConfigError("runs the design file's controller: drop --controller", key="--design")
        chosen = read_design(design, s, other_plant=other_plant)
        ctrl, name, form, monitor = design_runtime(chosen), chosen.family, chosen.form, chosen.monitor
    elif controller is ControllerName.lqg:
        lqg = designed(s)
        ctrl, name, form = PaperLQG(lqg), "LQG", lqg.controller()
        monitor = lqg_innovation_monitor(lqg, s.monitor) if faults else None
    else:
        ctrl, name, form = NoControl(period=plant.period), "none", None
    if faults and form is not None:
        ctrl = FixedGainController(form, faults=FaultPolicy(), monitor=monitor)
    loop = linear_loop_check(s, form) if form is not None else None
    if loop is not None and not loop.linear_loop_stable:  # said before the run, whose result it explains
        warnings.warn(loop.warning(name, delay=s.loop_delay), ConfigWarning, stacklevel=1)
    with ExitStack() as stack:
        # The directory is made before the run (so a bad --out fails first); the files
        # appear in it only once all of them are complete.
        stage = stack.enter_context(staged_output(out)) if out is not None else None
        with progress_display() as bar:
            if stage is None and not faults:  # the run's metrics alone, in memory that does not grow with it
                metrics = metrics_only_summary(plant, ctrl, s, progress=lambda f: bar(name, f))
            else:  # the kernel runs no faults: the reference loop, with its signals
                result = run_simulation(
                    plant,
                    ctrl,
                    duration=s.simulation.duration,
                    rng=np.random.default_rng(s.simulation.seed),
                    progress=lambda f: bar(name, f),
                    faults=faults,
                )
                metrics = run_summary(result, s)
        if loop is not None:
            metrics.update(loop.to_dict())
        if faults:
            metrics["faults"] = "; ".join(f.describe() for f in faults)
        if stage is not None:
            result.save(stage)
            write_json(stage / "metrics.json", metrics)
    rows = [[k, f"{v:.6g}" if isinstance(v, float) else str(v)] for k, v in metrics.items()]
    typer.echo(format_table(["metric", controller.value if design is None else name], rows))


@app.command()
def reproduce(
    ctx: typer.Context,
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    out: Path = typer.Option(Path("results"), "--out", parser=out_path, metavar="<path>", help="Directory for the figures and summary.json."),
    duration: float | None = typer.Option(None, "--duration", help="Simulated time, s (default 20)."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of every random stream (default 1)."),
    html: bool = typer.Option(
        True, "--html/--no-html", help="Also write the runs' signals, config.toml and the one-page report.html."
    ),
) -> None:
    """Reproduce the paper's simulations (Figs 3-8), with summary.json, a table of its claims and report.html."""
    s = _scenario(config, duration=duration, seed=seed)
    designed(s)  # an impossible plant is refused before the runs
    with staged_output(out) as stage:  # fail on a bad --out before the runs, not after them
        with progress_display() as bar:
            rep = run_reproduction(s, progress=bar)
        files = write_reproduction(rep, stage)
        if html:
            files += write_reproduction_data(rep, stage, command=command_line(ctx), config_toml=scenario_to_toml(s))
            files.append(write_reproduction_report(stage))
        written = published(files, stage=stage, out=out)
    typer.echo(claims_table(rep.summary))
    typer.echo(f"\nwrote {len(written)} files to {out}/")
    if html:
        typer.echo(f"open {out / 'report.html'} in a browser")


@app.command()
def report(
    ctx: typer.Context,
    directory: Path | None = typer.Argument(None, metavar="[DIR]", help="A directory written by reproduce, compare, tradeoff, study friction, sweep or report --design."),
    design: Path | None = typer.Option(None, "--design", help=DESIGN_HELP + " Writes a page of its loop on --config's plant into --out."),
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP + " With --design only."),
    out: Path = typer.Option(Path("design_report"), "--out", parser=out_path, metavar="<path>", help="With --design: the directory for the page and its files."),
    other_plant: bool = typer.Option(False, "--other-plant", help=OTHER_PLANT_HELP),
) -> None:
    """Rebuild DIR/report.html from the JSON and signal files in DIR; or, with --design, a design's page."""
    if design is None:
        if directory is None:
            raise ConfigError("give a directory to rebuild, or --design FILE for a design's page", key="DIR")
        for option, given in (("--config", config is not None), ("--other-plant", other_plant)):
            if given:
                raise ConfigError("is for a design's page: use it with --design", key=option)
        path = write_report(directory)
    else:
        if directory is not None:
            raise ConfigError("give either a directory to rebuild or --design, not both", key="DIR")
        s = _scenario(config)
        chosen = read_design(design, s, other_plant=other_plant)
        with staged_output(out) as stage:
            files = write_design_page(chosen, s, stage, command=command_line(ctx), config_toml=scenario_to_toml(s))
            path = published(files, stage=stage, out=out)[-1]
    typer.echo(f"wrote {path}")
