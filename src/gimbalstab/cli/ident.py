"""The ``experiment`` and ``identify`` commands: from a gimbal to a measured log, and from a log to a plant."""

from __future__ import annotations

import json
from dataclasses import replace
from enum import Enum
from pathlib import Path
from typing import Literal

import numpy as np
import typer

from gimbalstab.cli.app import app, progress_display
from gimbalstab.codegen import config_hash
from gimbalstab.config import load_scenario, scenario_to_dict
from gimbalstab.errors import ConfigError
from gimbalstab.ident import (
    ExcitationSpec, Identification, design_excitation, identify as run_identify, load_frf, load_log, plant_toml,
    run_experiment,
)
from gimbalstab.ident.experiment import DEFAULT_INTEGRAL_CORNER_HZ, DEFAULT_KP
from gimbalstab.report.tables import format_table

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset."


#: The option that sets each field of :class:`~gimbalstab.ident.ExcitationSpec`.
OPTION_OF = {"band_hz": "--band", "band_low_hz": "--band", "band_high_hz": "--band", "periods": "--duration",
             "period_s": "--period", "rms": "--rms", "signal": "--signal", "sample_period": "sampling.period"}


class SignalName(str, Enum):
    multisine = "multisine"
    chirp = "chirp"
    prbs = "prbs"


@app.command()
def experiment(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    signal: SignalName = typer.Option(SignalName.multisine, "--signal", help="Excitation signal."),
    out: Path = typer.Option(..., "--out", help="Directory for experiment.csv/.json and excitation.csv/.h."),
    band: tuple[float, float] | None = typer.Option(
        None, "--band", help="Excited band LOW HIGH, Hz (default 5 Hz to 95 % of Nyquist)."),
    rms: float = typer.Option(2.0, "--rms", help="rms of the excitation at the motor command, V."),
    period: float = typer.Option(1.0, "--period", help="Length of one excitation period, s (resolution 1/period)."),
    duration: float = typer.Option(30.0, "--duration", help="Length of the experiment, s (whole periods)."),
    kp: float = typer.Option(DEFAULT_KP, "--kp", help="Proportional gain of the stabilising PI, V/V."),
    integral_corner: float = typer.Option(DEFAULT_INTEGRAL_CORNER_HZ, "--integral-corner", help="Integral corner of the PI, Hz."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of the base motion and gyro noise (default: config's)."),
) -> None:
    """Design an excitation and run the identification experiment on the simulator, in closed loop."""
    s = load_scenario(config)
    T = s.sampling.period
    low, high = band if band is not None else (5.0, 0.95 * 0.5 / T)
    if not duration > 0:
        raise ConfigError(f"must be > 0 s, found {duration}", key="--duration")
    if not period > 0:
        raise ConfigError(f"must be > 0 s, found {period}", key="--period")
    try:
        spec = ExcitationSpec(signal=signal.value, band_low_hz=low, band_high_hz=high, rms=rms, period_s=period,
                              periods=int(round(duration / period)), sample_period=T)
    except ConfigError as error:  # name the option, not the field
        raise ConfigError(error.message, key=OPTION_OF.get(error.key or "", "--band")) from None
    if not (kp > 0 and integral_corner > 0):
        raise ConfigError(f"the stabilising PI needs kp > 0 and an integral corner > 0 Hz, found {kp}, "
                          f"{integral_corner}", key="--kp")
    excitation = design_excitation(spec)
    rng = np.random.default_rng(s.simulation.seed if seed is None else seed)
    with progress_display() as bar:
        log = run_experiment(s, excitation, rng=rng, kp=kp, integral_corner_hz=integral_corner,
                             config_hash=config_hash(scenario_to_dict(s)), progress=lambda f: bar("experiment", f))
    written = log.save(out)
    table = out / "excitation.csv"
    P = spec.samples_per_period
    table.write_text("t,r\n" + "".join(f"{t!r},{r!r}\n" for t, r in zip(excitation.time[:P], excitation.r[:P])), encoding="utf-8")
    header = out / "excitation.h"
    header.write_text(excitation.to_c_array(), encoding="utf-8")
    written += [table, header]
    typer.echo(f"{signal.value}: {len(excitation.lines_hz)} lines in [{low:g}, {high:g}] Hz, {rms:g} V rms, "
               f"{spec.periods} periods of {period:g} s at T = {T:g} s; u saturated "
               f"{100 * log.meta['saturated_fraction']:.2f} % of the time")
    typer.echo(f"wrote {', '.join(p.name for p in written)} to {out}/")


def _parse_modes(modes: str) -> int | Literal["auto"]:
    if modes == "auto":
        return "auto"
    try:
        n = int(modes)
    except ValueError:
        raise ConfigError(f"must be an integer >= 0 or 'auto', found {modes!r}", key="--modes") from None
    if n < 0:
        raise ConfigError(f"must be an integer >= 0 or 'auto', found {modes!r}", key="--modes")
    return n


def identification_table(result: Identification) -> str:
    """Every fitted parameter with its standard error, and the fit's figures."""
    rows = [[n, f"{v:+.6g}", f"{e:.3g}"] for n, v, e in
            zip(result.fit.structure.names, result.fit.theta, result.fit.standard_errors)]
    inertia = result.report()["physical"]["inertia"]
    J, J_se = inertia["value"], inertia["standard_error"]
    rows.append(["inertia (in-oz-s^2)", f"{J:+.6g}", f"{J_se:.3g}"])
    for i, m in enumerate(result.gimbal.modes):
        rows.append([f"modes[{i}].modal_gain ((rad/s)/(in-oz s))", f"{m.modal_gain:+.6g}",
                     f"{result.parameter(f'modes[{i}].gain_per_volt')[1] / result.fit.structure.torque_gain:.3g}"])
    lines = [format_table(["parameter", "value", "standard error"], rows),
             f"FRF fit {result.fit.fit_percent:.1f} %, reduced chi-square {result.fit.chi2_reduced:.3g}, "
             f"{len(result.frf.frequency_hz)} lines, {result.frf.averages} averages"]
    if result.candidates:
        lines.append("modes by BIC: " + ", ".join(f"{n}: {a:.1f}" for n, a in result.candidates))
    return "\n".join(lines)


@app.command()
def identify(
    data: Path = typer.Argument(..., help="Experiment log CSV (t, r, u, z, with its .json sidecar) or FRF CSV."),
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP + " Its gyro, gains and period are held."),
    modes: str = typer.Option(..., "--modes", help="Number of flexible modes, or 'auto' (least BIC over 0-4, every mode resolved)."),
    delay: bool = typer.Option(False, "--delay", help="Fit the computation delay in [0, T]."),
    band: tuple[float, float] | None = typer.Option(None, "--band", help="Lines to fit LOW HIGH, Hz (default: the excitation's band)."),
    out: Path = typer.Option(..., "--out", help="plant.toml to write; the fit report goes beside it as .json."),
    figure: bool = typer.Option(False, "--figure", help="Also write the FRF against the fit as STEM_frf.png/.svg."),
) -> None:
    """Fit the gimbal's rigid body and modes to a closed-loop log or an FRF, and write plant.toml."""
    s = load_scenario(config)
    n = _parse_modes(modes)
    if not data.is_file():
        raise ConfigError(f"file not found: {data}")
    with data.open(encoding="utf-8") as fh:
        header = fh.readline().strip()
    if "frequency_hz" in header.split(","):
        source = load_frf(data, period=s.sampling.period)
        if band is not None:
            keep = (source.frequency_hz >= band[0]) & (source.frequency_hz <= band[1])
            if not np.any(keep):
                raise ConfigError(f"no line of {data.name} lies in [{band[0]:g}, {band[1]:g}] Hz", key="--band")
            source = replace(source, frequency_hz=source.frequency_hz[keep], response=source.response[keep],
                             direct=source.direct[keep], sigma=source.sigma[keep], coherence=source.coherence[keep])
        result = run_identify(source, scenario=s, modes=n, fit_delay=delay)
    else:
        result = run_identify(load_log(data), scenario=s, modes=n, fit_delay=delay, band_hz=band)
    text = plant_toml(result, source=data.name)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    report = out.with_suffix(".json")
    report.write_text(json.dumps(result.report(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    written = [out, report]
    if figure:
        from gimbalstab.report.figures import save_figure
        from gimbalstab.report.ident_figures import identification_figure

        written += save_figure(identification_figure(result), out.with_name(f"{out.stem}_frf"))
    typer.echo(identification_table(result))
    typer.echo(f"wrote {', '.join(str(p) for p in written)}")
