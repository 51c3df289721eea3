"""``experiment``, ``identify`` and ``validate``: from a gimbal to a log, from a log to a plant, and the plant against the log."""

from __future__ import annotations

import json
from dataclasses import replace
from enum import Enum
from pathlib import Path
from typing import Any, Literal

import numpy as np
import typer

from gimbalstab.cli.app import app, check_out, check_run_size, out_path, progress_display
from gimbalstab.codegen import config_hash
from gimbalstab.config import load_scenario, scenario_to_dict
from gimbalstab.errors import ConfigError, check_readable
from gimbalstab.ident import (
    ExcitationSpec, ExperimentLog, FRFEstimate, Identification, closed_loop_bias, design_excitation, frf_of_log,
    identify as run_identify, linear_truth, load_frf, load_log, plant_toml, run_experiment, validate as run_validate,
)
from gimbalstab.ident.experiment import DEFAULT_INTEGRAL_CORNER_HZ, DEFAULT_KP
from gimbalstab.ident.identify import check_modes
from gimbalstab.report.jsonio import write_json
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
    out: Path = typer.Option(..., "--out", parser=out_path, metavar="<path>", help="Directory for experiment.csv/.json and excitation.csv/.h."),
    band: tuple[float, float] | None = typer.Option(
        None, "--band", help="Excited band LOW HIGH, Hz (default 5 Hz to 95 % of Nyquist)."),
    rms: float = typer.Option(2.0, "--rms", help="rms of the excitation at the motor command, V."),
    period: float = typer.Option(1.0, "--period", help="Length of one excitation period, s (resolution 1/period)."),
    duration: float = typer.Option(30.0, "--duration", help="Length of the experiment, s (whole periods)."),
    kp: float = typer.Option(DEFAULT_KP, "--kp", help="Proportional gain of the stabilising PI, V/V."),
    integral_corner: float = typer.Option(DEFAULT_INTEGRAL_CORNER_HZ, "--integral-corner", help="Integral corner of the PI, Hz."),
    rate_bias: str = typer.Option("auto", "--rate-bias", help="Constant rate the PI holds, rad/s, so that the friction "
                                  "never reverses; 'auto': 6 rms of the base rate (0 without Coulomb friction); 0: none."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Seed of the base motion and gyro noise (default: config's)."),
) -> None:
    """Design an excitation and run the identification experiment on the simulator, in closed loop."""
    s = load_scenario(config)
    T = s.sampling.period
    low, high = band if band is not None else (5.0, 0.95 * 0.5 / T)
    if not duration > 0:
        raise ConfigError(f"must be > 0 s, found {duration}", key="--duration")
    if not period > 0:
        raise ConfigError(f"must be > 0 s, found {period}", key="--period")
    check_run_size(s, duration, option="--duration")  # before the excitation's samples are made
    try:
        spec = ExcitationSpec(signal=signal.value, band_low_hz=low, band_high_hz=high, rms=rms, period_s=period,
                              periods=int(round(duration / period)), sample_period=T)
    except ConfigError as error:  # name the option, not the field
        raise ConfigError(error.message, key=OPTION_OF.get(error.key or "", "--band")) from None
    for option, value, unit in (("--kp", kp, "V/V"), ("--integral-corner", integral_corner, "Hz")):
        if not (np.isfinite(value) and value > 0):
            raise ConfigError(f"the stabilising PI needs a finite value > 0 {unit}, found {value:g}", key=option)
    bias = _parse_rate_bias(rate_bias)
    check_out(out)
    excitation = design_excitation(spec)
    peak, limit = float(np.max(np.abs(excitation.r))), s.actuator.saturation
    if peak >= limit:  # the PI's own output comes on top: the log would hold the limit, not the plant
        raise ConfigError(f"the excitation's peak of {peak:.3g} V reaches actuator.saturation = {limit:g} V, so the "
                          f"experiment would measure the limit, not the plant; use at most {rms * limit / peak:.3g} V",
                          key="--rms")
    rng = np.random.default_rng(s.simulation.seed if seed is None else seed)
    with progress_display() as bar:
        log = run_experiment(s, excitation, rng=rng, kp=kp, integral_corner_hz=integral_corner, rate_bias=bias,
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
    b = log.meta["rate_bias"]
    typer.echo(f"rate bias {b['rate']:.3g} rad/s (travel {b['travel_rad']:.3g} rad); the friction's relative rate "
               f"reversed {b['relative_rate_reversals']} times after the dropped periods")
    typer.echo(f"wrote {', '.join(p.name for p in written)} to {out}/")


def _check_band(band: tuple[float, float], *, nyquist: float) -> None:
    """Refuse a ``--band`` that is not 0 < LOW < HIGH <= Nyquist, saying which."""
    low, high = band
    if not (np.isfinite(low) and np.isfinite(high)):
        raise ConfigError(f"must be finite frequencies, found {low:g} {high:g}", key="--band")
    if not low < high:
        raise ConfigError(f"is inverted or empty: LOW {low:g} Hz must be below HIGH {high:g} Hz", key="--band")
    if not 0 < low:
        raise ConfigError(f"LOW must be > 0 Hz (the rigid body's response is infinite at 0), found {low:g}", key="--band")
    if high > nyquist:
        raise ConfigError(f"HIGH {high:g} Hz lies above the Nyquist frequency {nyquist:g} Hz of sampling.period",
                          key="--band")


def _parse_rate_bias(text: str) -> float | None:
    if text == "auto":
        return None
    try:
        rate = float(text)
    except ValueError:
        raise ConfigError(f"must be a rate in rad/s or 'auto', found {text!r}", key="--rate-bias") from None
    if not np.isfinite(rate):
        raise ConfigError(f"must be a finite rate in rad/s or 'auto', found {text!r}", key="--rate-bias")
    return rate


def _parse_modes(modes: str) -> int | Literal["auto"]:
    value: object = modes
    if modes != "auto":
        try:
            value = int(modes)
        except ValueError:
            pass  # refused below, as it was given
    try:
        return check_modes(value)
    except ConfigError as exc:
        raise ConfigError(exc.message, key="--modes") from None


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
    out: Path = typer.Option(..., "--out", parser=out_path, metavar="<path>", help="plant.toml to write; the fit report goes beside it as .json."),
    figure: bool = typer.Option(False, "--figure", help="Also write the FRF against the fit as STEM_frf.png/.svg."),
) -> None:
    """Fit the gimbal's rigid body and modes to a closed-loop log or an FRF, and write plant.toml."""
    s = load_scenario(config)
    n = _parse_modes(modes)
    if band is not None:
        _check_band(band, nyquist=0.5 / s.sampling.period)
    check_readable(data, what="file")
    check_out(out, is_file=True)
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
        bias, truth, coulomb = None, None, False
    else:
        log = load_log(data)
        if abs(log.period - s.sampling.period) > 1e-9 * s.sampling.period:
            raise ConfigError(
                f"sampling.period = {s.sampling.period:g} s differs from the log's sample period {log.period:g} s: the "
                "fit holds the config's period, and a plant fitted at the wrong one is wrong; give the config the log "
                "was recorded with", key="--config" if config is not None else "sampling.period")
        result = run_identify(_frf_or_coherence_figure(log, band=band, out=out, figure=figure), scenario=s, modes=n,
                              fit_delay=delay)
        # A log simulated from this very config has a known truth: the closed-loop bias, shown
        truth = linear_truth(s, result.frf.frequency_hz) if log.meta.get("config_hash") == config_hash(
            scenario_to_dict(s)) else None
        bias = closed_loop_bias(result.frf, truth) if truth is not None else None
        rate_bias = log.meta.get("rate_bias")
        reversals = rate_bias.get("relative_rate_reversals", 1) if isinstance(rate_bias, dict) else 1  # unknown: 1
        coulomb = (s.friction.law != "coulomb_viscous" or s.friction.coulomb_torque > 0) and reversals != 0
    text = plant_toml(result, source=data.name)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    report = out.with_suffix(".json")
    write_json(report, {**result.report(), **({"closed_loop_bias": bias} if bias is not None else {})})
    written = [out, report]
    if figure:
        from gimbalstab.report.figures import save_figure
        from gimbalstab.report.ident_figures import identification_figure

        written += save_figure(identification_figure(result, truth=truth, truth_label="the config's plant, "
                                                     "no Coulomb friction"), out.with_name(f"{out.stem}_frf"))
    typer.echo(identification_table(result))
    if bias is not None:
        typer.echo(bias_note(bias) + (" The config's Coulomb friction is not in that plant; near the crossover it acts "
                                      "as a damping, which the indirect estimate measures and the fit reports as "
                                      "friction_damping." if coulomb else ""))
    typer.echo(f"wrote {', '.join(str(p) for p in written)}")


def _frf_or_coherence_figure(log: ExperimentLog, *, band: tuple[float, float] | None, out: Path,
                             figure: bool) -> FRFEstimate:
    """The log's FRF; when its coherence is too low, the error names the figure of it (with --figure)."""
    try:
        return frf_of_log(log, band_hz=band)
    except ConfigError as error:
        if error.key != "coherence":
            raise
        if not figure:
            raise ConfigError(error.message + " (--figure draws the coherence)", key=error.key) from None
        from gimbalstab.report.figures import save_figure
        from gimbalstab.report.ident_figures import coherence_figure

        out.parent.mkdir(parents=True, exist_ok=True)
        png, _ = save_figure(coherence_figure(frf_of_log(log, band_hz=band, check_coherence=False)),
                             out.with_name(f"{out.stem}_coherence"))
        raise ConfigError(f"{error.message}; see {png}", key=error.key) from None


def bias_note(bias: dict[str, Any]) -> str:
    """One paragraph: the errors of the indirect and the direct estimate against the config's own plant."""
    parts = []
    for name, what in (("near_crossover", "near the loop's crossover"), ("band", "over the band")):
        b = bias[name]
        if not b["lines"]:
            parts.append(f"{what}: no line")
            continue
        lo, hi = b["frequency_hz"]
        parts.append(f"{what} ({b['lines']} lines, {lo:g}-{hi:g} Hz): indirect "
                     f"{100 * b['indirect']['rms_relative_error']:.1f} % rms, direct "
                     f"{100 * b['direct']['rms_relative_error']:.1f} % rms (mean |error|^2 / sigma^2 "
                     f"{b['indirect']['mean_error_over_sigma_squared']:.2f} and "
                     f"{b['direct']['mean_error_over_sigma_squared']:.2f})")
    return ("closed-loop bias, against the config's plant (the log was simulated from it): " + "; ".join(parts))


@app.command()
def validate(
    plant: Path = typer.Argument(..., help="plant.toml from identify (or any config); its .json gives the friction damping."),
    data: Path = typer.Argument(..., help="Experiment log CSV (t, r, u, z, with its .json sidecar)."),
    out: Path | None = typer.Option(None, "--out", parser=out_path, metavar="<path>", help="JSON report to write (default: PLANT_validation.json)."),
    figure: bool = typer.Option(False, "--figure", help="Also write the period average and the FRF against the model(s)."),
) -> None:
    """Simulate the plant on the log's excitation in its closed loop, and report the fit (NRMSE, %)."""
    if not plant.is_file():
        raise ConfigError(f"file not found: {plant}")
    s = load_scenario(plant)
    check_readable(data, what="file")
    with data.open(encoding="utf-8") as fh:
        if "frequency_hz" in fh.readline().strip().split(","):
            raise ConfigError("is an FRF; validate needs an experiment log (t, r, u, z with its .json sidecar)",
                              key=data.name)
    log = load_log(data)
    damping = _fitted_friction_damping(plant.with_suffix(".json"))
    target = out if out is not None else plant.with_name(f"{plant.stem}_validation.json")
    check_out(target, option="--out" if out is not None else "PLANT", is_file=True)
    try:
        with progress_display() as bar:
            result = run_validate(log, scenario=s, friction_damping=damping, progress=lambda f: bar("validate", f))
    except ConfigError as error:  # name the file that holds the bad value
        key = {"controller": f"{data.with_suffix('.json').name}:controller",
               "sampling.period": f"{plant.name}:sampling.period"}.get(error.key or "", error.key)
        raise ConfigError(error.message, key=key) from None
    target.parent.mkdir(parents=True, exist_ok=True)
    written = [write_json(target, result.report())]
    if figure:
        from gimbalstab.report.figures import save_figure
        from gimbalstab.report.ident_figures import validation_figure

        written += save_figure(validation_figure(result), target.with_suffix(""))
    rows = [[m.label, f"{m.time_percent:.1f}", f"{m.period_percent:.1f}", f"{m.frf_percent:.1f}"] for m in result.models]
    rows.append(["noise limit (an exact model, on average)", *(f"{v:.1f}" for v in result.noise_limit)])
    typer.echo(format_table(["model", "time domain %", "period average %", "FRF %"], rows))
    for note in result.notes:
        typer.echo(note)
    typer.echo(f"wrote {', '.join(str(p) for p in written)}")


def _fitted_friction_damping(report: Path) -> float | None:
    """b from identify's report beside the plant, or None when there is none."""
    if not report.is_file():
        return None
    try:
        doc = json.loads(report.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{report} is not valid JSON: {exc}") from None
    value = doc.get("parameters", {}).get("friction_damping", {}).get("value") if isinstance(doc, dict) else None
    if value is not None and not isinstance(value, (int, float)):
        raise ConfigError(f"must be a number, found {value!r}", key=f"{report.name}:parameters.friction_damping.value")
    return None if value is None else float(value)
