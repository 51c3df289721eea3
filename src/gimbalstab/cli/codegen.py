"""The ``codegen`` command: emit C99 for a designed fixed-gain controller."""

from __future__ import annotations

import warnings
from enum import Enum
from pathlib import Path

import typer

from gimbalstab.analysis import linear_loop_check
from gimbalstab.cli.advice import designed
from gimbalstab.cli.app import app, check_out, option_keys, out_path
from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.cli.design_files import DESIGN_HELP, design_summary, margins_summary, read_design
from gimbalstab.codegen import CSources, Interface, Provenance, check_c_name, config_hash, generate_c
from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.config import load_scenario, scenario_to_dict
from gimbalstab.config.design_file import DesignFile, default_pi_design
from gimbalstab.controllers import FaultPolicy, InnovationMonitor, lqg_innovation_monitor
from gimbalstab.design import FixedGainForm, discretize_model, lqg_fixed_gain
from gimbalstab.design.pi_notch import check_design_period, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.model.plant import scenario_model
from gimbalstab.params import Scenario
from gimbalstab.selftune.build import design_selftune
from gimbalstab.selftune.c_emit import generate_selftune_c

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset."
INPUT_FAULT_LIMIT_HELP = (
    "Rejected samples in a row after which the output goes to the safe value; the next accepted sample "
    "restarts the controller from a zero state."
)


class CodegenController(str, Enum):
    lqg = "lqg"
    pi_notch = "pi-notch"
    selftune = "selftune"


class RealType(str, Enum):
    double = "double"
    float = "float"


def controller_form(
    controller: CodegenController | None, scenario: Scenario, *, design: Path | None = None
) -> tuple[FixedGainForm, InnovationMonitor | None, DesignFile | None]:
    """The fixed-gain form of the controller to emit, its innovation monitor, and the design file it came from.

    With ``design``, the design file's controller, of either family (refused if made for
    another period or plant; ``--controller``, if given, must name its family). Without, the LQG
    is designed from the scenario, with the monitor of its ``[monitor]`` keys, and the
    PI + notch is the shipped tuned brassboard design; it has no estimator, so no monitor.
    """
    if design is not None:
        chosen = read_design(design, scenario, can_test=False)
        if controller is not None and chosen.family != controller.value:
            raise ConfigError(
                f"the design file holds a {chosen.family} controller, not {controller.value}; "
                f"use --controller {chosen.family}",
                key="--controller",
            )
        return chosen.form, chosen.monitor, chosen
    if controller is not CodegenController.pi_notch:
        lqg = designed(scenario)
        return lqg_fixed_gain(lqg), lqg_innovation_monitor(lqg, scenario.monitor), None
    spec = default_pi_design(scenario)
    check_design_period(spec, scenario.sampling.period)
    return pi_notch_fixed_gain(spec), None, None


def _interface(scenario: Scenario, form: FixedGainForm, chosen: DesignFile | None, *, family: str,
               design: str | None = None) -> Interface:
    """The header's account of the signals, the timing and the design (``design``: its line, if not a file's)."""
    delay = scenario.loop_delay
    m = loop_margins(fixed_gain_loop(scenario, form, delay=delay))
    a = scenario.actuator
    return Interface(
        scale_factor=scenario.gyro.scale_factor, error_gain=scenario.gyro.error_gain,
        torque_per_volt=a.amplifier_gain * a.torque_constant, delay=delay,
        design=design_summary(chosen, family=family) if design is None else design, margins=margins_summary(m),
        plant=discretize_model(scenario_model(scenario), scenario.estimator, period=scenario.sampling.period, delay=delay),
    )


@app.command()
def codegen(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    controller: CodegenController | None = typer.Option(
        None, "--controller", help="Controller to emit (default: the --design file's family, else lqg); "
        "selftune: the self-tuning LQG of the config's [selftune] table."
    ),
    design: Path | None = typer.Option(
        None, "--design", help=DESIGN_HELP + " Default: both designed for --config (the PI + notch: the shipped one for the brassboard's plant, else tuned now)."
    ),
    real: RealType = typer.Option(RealType.double, "--real", help="C type of gains, state and arithmetic."),
    name: str | None = typer.Option(
        None, "--name", help="C identifier prefixing the files and symbols (default gs_lqg, gs_pi_notch or gs_selftune)."
    ),
    z_limit: float = typer.Option(10.0, "--z-limit", help="|z| above this, V, is an input fault (the ADC's range)."),
    cmd_limit: float = typer.Option(10.0, "--cmd-limit", help="|cmd| above this, V, is an input fault."),
    safe_output: float = typer.Option(0.0, "--safe-output", help="Output after a state fault until reset, V."),
    input_fault_limit: int = typer.Option(FaultPolicy.input_fault_limit, "--input-fault-limit", help=INPUT_FAULT_LIMIT_HELP),
    out: Path = typer.Option(Path("generated_c"), "--out", parser=out_path, metavar="<path>", help="Directory for <name>.h, <name>.c, main_example.c."),
) -> None:
    """Emit plain C99 (no malloc; no libm but for the self-tuning LQG's sqrt) for the designed controller, with its provenance and fault policy."""
    try:
        if name is not None:
            check_c_name(name)  # before the design work (the default names are valid)
    except ConfigError as exc:
        raise ConfigError(exc.message, key="--name") from None
    with option_keys(z_limit="--z-limit", cmd_limit="--cmd-limit", safe_output="--safe-output",
                     input_fault_limit="--input-fault-limit"):
        faults = FaultPolicy(z_limit=z_limit, cmd_limit=cmd_limit, safe_output=safe_output,
                             input_fault_limit=input_fault_limit)
    check_out(out)
    if controller is CodegenController.selftune:
        sources, what = _selftune_sources(config, design=design, real=real, name=name, faults=faults)
    else:
        sources, what = _fixed_gain_sources(config, controller=controller, design=design, real=real, name=name,
                                            faults=faults)
    try:
        written = sources.write(out)
    except ConfigError as exc:
        raise ConfigError(exc.message, key="--out") from None
    typer.echo(f"{what}: {sources.cost.summary()} per step")
    for path in written:
        typer.echo(f"wrote {path}")


def _selftune_sources(config: Path | None, *, design: Path | None, real: RealType, name: str | None,
                      faults: FaultPolicy) -> tuple[CSources, str]:
    """The C of the self-tuning LQG of the config's ``[selftune]`` table (every key optional)."""
    if design is not None:
        raise ConfigError("takes a fixed-gain design file; the self-tuning LQG is designed from "
                          "the config's [selftune] table", key="--design")
    if real is not RealType.double:
        raise ConfigError("the self-tuning LQG is generated in double only (its likelihoods sum about "
                          "1/(1 - forgetting_factor) samples)", key="--real")
    scenario, spec, _ = load_selftune_config(config)
    with option_keys(safe_output="--safe-output"):
        faults.check_output(scenario.actuator.saturation)
    st = design_selftune(scenario, spec)  # a grid too coarse is refused here
    lo, hi = st.schedule.range_hz
    line = (f"selftune, {len(st.schedule.grid_hz)} paper LQGs over gimbal.modes[{spec.mode}] = {lo:g} to {hi:g} Hz "
            f"(nominal {st.schedule.nominal_hz:g} Hz), worst checked spectral radius {st.check.worst_radius:.4f}; "
            f"fallback control_weight = {spec.fallback.control_weight:g}, input_noise_psd = "
            f"{spec.fallback.input_noise_psd:g}; the margins are the fallback's, at the nominal plant")
    interface = _interface(scenario, st.fallback.controller(), None, family="selftune", design=line)
    sources = generate_selftune_c(
        st, name=name if name is not None else "gs_selftune", faults=faults,
        provenance=Provenance(controller="selftune", config_hash=config_hash(scenario_to_dict(scenario)),
                              interface=interface))
    return sources, f"selftune (double, {len(st.schedule.grid_hz)} filters of order {st.fallback.K.size})"


def _fixed_gain_sources(config: Path | None, *, controller: CodegenController | None, design: Path | None,
                        real: RealType, name: str | None, faults: FaultPolicy) -> tuple[CSources, str]:
    """The C of a fixed-gain controller: the design file's, or the one designed for the config."""
    scenario = load_scenario(config)
    if scenario.base_gyro.enabled:  # the C is the form's step alone: it has no base-gyro input
        raise ConfigError("the base gyro's friction feed-forward is not emitted as C yet; set it to false to generate "
                          "the controller without it", key="base_gyro.enabled")
    with option_keys(safe_output="--safe-output"):
        faults.check_output(scenario.actuator.saturation)  # before the design work
        form, monitor, chosen = controller_form(controller, scenario, design=design)
        family = chosen.family if chosen is not None else (controller or CodegenController.lqg).value
        c_name = name if name is not None else "gs_" + family.replace("-", "_")
        sources = generate_c(
            form,
            name=c_name,
            real=real.value,
            provenance=Provenance(
                controller=family, config_hash=config_hash(scenario_to_dict(scenario)),
                interface=_interface(scenario, form, chosen, family=family),
            ),
            faults=faults,
            monitor=monitor,
        )
    check = linear_loop_check(scenario, form)
    if not check.linear_loop_stable:
        warnings.warn(
            check.warning(family, delay=scenario.loop_delay) + "; the generated controller will not "
            "stabilise the gimbal",
            ConfigWarning,
            stacklevel=1,
        )
    return sources, f"{family} ({real.value}, order {form.order})"
