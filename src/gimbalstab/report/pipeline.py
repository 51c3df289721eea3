"""``gimbalstab reproduce``: design the paper's LQG, run Sec. V's simulations, summarise."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gimbalstab import __version__
from gimbalstab.analysis import StepMetrics, friction_estimate_metrics, run_metrics, step_metrics
from gimbalstab.analysis.metrics import SATURATED_FRACTION, RunMetrics, statistics_window
from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.controllers import NoControl, PaperLQG, fixed_gain_form_of
from gimbalstab.controllers.base import Controller
from gimbalstab.design import LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.report import figures
from gimbalstab.report.jsonio import write_json
from gimbalstab.report.tables import claims_table
from gimbalstab.sim import Command, SampledPlant, SimResult, sampled_plant, simulate

#: What the paper says of its simulations (Sec. V) and its brassboard (Sec. VI).
PAPER_CLAIMS: dict[str, Any] = {
    "los_rate_bound": 5e-3,  # rad/s, Fig. 3: "within a bound of approximately +-5 mrad/s"
    "improvement_rms": 40.0,  # Fig. 5: "an improvement of as much as 40 times"
    "friction_estimate": "the estimate very accurately follows the actual friction (Fig. 6)",
    "friction_values": "between the bounds +-T_o, continuous near the origin (Fig. 7)",
    "step_command_rate": 0.05,  # rad/s, Fig. 8
    "step": "fast response to a 0.05 rad/s step (Fig. 8)",
    "hardware_rms_lqg_mV": 3.42,  # Fig. 9
    "hardware_rms_pi_notch_mV": 4.94,  # Fig. 10
}

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class Reproduction:
    """The runs behind the paper's Figs. 3-8 and their summary."""

    scenario: Scenario
    design: LQGDesign
    lqg: SimResult
    no_control: SimResult
    step: SimResult
    summary: dict[str, Any]


def _staged(progress: Progress | None, stage: str) -> Callable[[float], None] | None:
    if progress is None:
        return None
    return lambda fraction: progress(stage, fraction)


def reproduce(scenario: Scenario, *, progress: Progress | None = None) -> Reproduction:
    """Design the LQG and run the LQG, no-control and step simulations of Sec. V.

    The LQG and no-control runs share their random streams (seed
    ``scenario.simulation.seed``), so they see the same base motion and gyro noise.
    The step run has friction but no base motion or gyro noise, as in Fig. 8.

    Parameters
    ----------
    scenario
        From :func:`gimbalstab.config.load_scenario`.
    progress
        Called as ``progress(stage, fraction)`` while the runs go.
    """
    sim = scenario.simulation
    design = design_scenario(scenario)
    plant = sampled_plant(scenario)
    seed = sim.seed
    # The short step run goes first, so that a step test too short to measure fails
    # before the long runs; each run has its own stream, so the order changes no number.
    quiet = sampled_plant(scenario, base_motion=False, gyro_noise=False)
    command = Command.rate_step(sim.step_rate, scale_factor=scenario.gyro.scale_factor)
    step = simulate(
        quiet,
        PaperLQG(design),
        duration=sim.step_duration,
        rng=np.random.default_rng(seed),
        command=command,
        record_substeps=True,
        progress=_staged(progress, "step"),
    )
    measured_step(step, scenario)
    lqg = simulate(
        plant, PaperLQG(design), duration=sim.duration, rng=np.random.default_rng(seed), progress=_staged(progress, "lqg")
    )
    none = simulate(
        plant,
        NoControl(period=plant.period),
        duration=sim.duration,
        rng=np.random.default_rng(seed),
        progress=_staged(progress, "no control"),
    )
    summary = _summary(scenario, lqg=lqg, none=none, step=step, command=command)
    # Not a claim of the paper, but what a user deploying its design must know.
    loop = fixed_gain_loop(scenario, lqg_fixed_gain(design), delay=scenario.loop_delay)
    summary["margins"] = loop_margins(loop).to_dict()
    return Reproduction(scenario=scenario, design=design, lqg=lqg, no_control=none, step=step, summary=summary)


def measured_step(step: SimResult, scenario: Scenario) -> StepMetrics:
    """The step metrics of Fig. 8, or a ConfigError when the record is too short to show them.

    Raises
    ------
    ConfigError
        Naming ``simulation.step_duration`` when the response has not risen through
        90 % of the command or not settled within the first half of the record.
    """
    sim = scenario.simulation
    sm = step_metrics(step.substep_time, step.substep_los_rate, target=sim.step_rate)
    if not (math.isfinite(sm.rise_time) and math.isfinite(sm.settling_time)):
        what = (
            f"risen through 90 % of the commanded {sim.step_rate:g} rad/s within"
            if not math.isfinite(sm.rise_time)
            else f"settled within 2 % of the commanded {sim.step_rate:g} rad/s in the first half of"
        )
        raise ConfigError(
            f"the step response has not {what} the {sim.step_duration:g} s step test, so Fig. 8 cannot be "
            "measured; lengthen simulation.step_duration (the preset has 0.25 s) or command a smaller "
            "simulation.step_rate (the preset has 0.05 rad/s)",
            key="simulation.step_duration",
        )
    return sm


def _summary(scenario: Scenario, *, lqg: SimResult, none: SimResult, step: SimResult, command: Command) -> dict[str, Any]:
    sim, u_max = scenario.simulation, scenario.actuator.saturation
    m_lqg = run_metrics(lqg, discard=sim.discard, saturation=u_max)
    m_none = run_metrics(none, discard=sim.discard, saturation=u_max)
    fe = friction_estimate_metrics(lqg, discard=sim.discard)
    sm = measured_step(step, scenario)
    keep = statistics_window(lqg, sim.discard)
    within = float(np.mean(np.abs(lqg.los_rate[keep]) <= PAPER_CLAIMS["los_rate_bound"]))
    partial = float(np.mean(np.abs(lqg.friction[keep]) < scenario.friction.coulomb_torque))
    return {
        "lqg": m_lqg.to_dict(),
        "no_control": m_none.to_dict(),
        "friction_estimate": fe.to_dict(),
        "improvement_rms": m_none.los_rate_rms / m_lqg.los_rate_rms,
        "improvement_peak": m_none.los_rate_peak / m_lqg.los_rate_peak,
        "los_rate_within_bound_fraction": within,
        "friction_partial_fraction": partial,
        "step": {
            "command": command.amplitude,
            "rate": sm.target,
            "rise_time": sm.rise_time,
            "overshoot": sm.overshoot,
            "settling_time": sm.settling_time,
        },
        "paper": PAPER_CLAIMS,
        "settings": {
            "duration": sim.duration,
            "seed": sim.seed,
            "discard": sim.discard,
            "period": scenario.sampling.period,
            "substeps": scenario.sampling.substeps,
            "eps": scenario.friction.smoothing_rate,
            "saturation": u_max,
            "coulomb_torque": scenario.friction.coulomb_torque,
            "version": __version__,
        },
    }


def run_summary(result: SimResult, scenario: Scenario) -> dict[str, Any]:
    """Metrics of one run, flat: the run metrics plus the friction-estimate ones if it has them."""
    sim = scenario.simulation
    out: dict[str, Any] = dict(run_metrics(result, discard=sim.discard, saturation=scenario.actuator.saturation).to_dict())
    if np.all(np.isfinite(result.friction_estimate)):
        fe = friction_estimate_metrics(result, discard=sim.discard)
        out["friction_estimate_rms_error"] = fe.rms_error
        out["friction_estimate_correlation"] = fe.correlation
    return out


def metrics_only_summary(
    plant: SampledPlant, controller: Controller, scenario: Scenario, *, progress: Callable[[float], None] | None = None
) -> dict[str, Any]:
    """:func:`run_summary` of the run ``simulate`` would make, from the kernel's accumulators alone.

    No signal is kept, so the memory does not grow with the duration; the figures equal
    :func:`run_summary`'s to rounding. ``controller`` must have a fixed-gain form.
    """
    from gimbalstab.sim.batch import simulate_batch  # numba, on first use

    form = fixed_gain_form_of(controller)
    if form is None:
        raise ConfigError(f"{type(controller).__name__} has no fixed-gain form")
    sim = scenario.simulation
    b = simulate_batch([plant], [form], duration=sim.duration, rngs=[np.random.default_rng(sim.seed)],
                       discard=sim.discard, workers=1, progress=progress)
    sat = float(b.saturation_fraction[0])
    out: dict[str, Any] = dict(RunMetrics(
        los_rate_rms=float(b.los_rate_rms[0]), los_rate_peak=float(b.los_rate_peak[0]),
        gyro_output_rms=float(b.gyro_output_rms[0]), control_rms=float(b.control_rms[0]), saturation_fraction=sat,
        diverged=bool(b.diverged[0]), saturated=sat > SATURATED_FRACTION,
    ).to_dict())
    if form.F_c is not None and np.isfinite(b.friction_estimate_rms_error[0]):
        out["friction_estimate_rms_error"] = float(b.friction_estimate_rms_error[0])
        out["friction_estimate_correlation"] = float(b.friction_estimate_correlation[0])
    return out


def reproduction_figures(rep: Reproduction) -> dict[str, Figure]:
    """The counterparts of Figs. 3-8, keyed by file stem."""
    s, summary = rep.scenario, rep.summary
    st = summary["step"]
    sm = StepMetrics(
        target=st["rate"], rise_time=st["rise_time"], overshoot=st["overshoot"], settling_time=st["settling_time"]
    )
    return {
        "fig3_los_rate": figures.los_rate_figure(rep.lqg, bound=PAPER_CLAIMS["los_rate_bound"]),
        "fig4_control": figures.control_figure(rep.lqg, saturation=s.actuator.saturation),
        "fig5_with_without_control": figures.comparison_figure(rep.lqg, rep.no_control, discard=s.simulation.discard),
        "fig6_friction_estimate": figures.friction_estimate_figure(rep.lqg),
        "fig7_friction": figures.friction_figure(
            rep.lqg, coulomb_torque=s.friction.coulomb_torque, smoothing_rate=s.friction.smoothing_rate
        ),
        "fig8_step": figures.step_figure(rep.step, sm),
    }


def write_reproduction(rep: Reproduction, out: Path) -> list[Path]:
    """Write the figures (PNG and SVG), ``summary.json`` and ``table.txt`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, fig in reproduction_figures(rep).items():
        written += figures.save_figure(fig, out / name)
    summary_path = write_json(out / "summary.json", rep.summary)
    table_path = out / "table.txt"
    table_path.write_text(claims_table(rep.summary) + "\n", encoding="utf-8")
    return written + [summary_path, table_path]
