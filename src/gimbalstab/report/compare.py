"""``gimbalstab compare``: the paper's LQG against the tuned PI + notch, as the paper shows it.

Both controllers see the same base motion, friction and gyro noise (one seed). The comparison
is made on the gyro-output error in mV (the paper's Figs. 9 and 10), on the LOS rate, and on
the loop margins, each loop analysed by the same routine.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gimbalstab import __version__
from gimbalstab.analysis.margins import Loop, LoopMargins, fixed_gain_loop, loop_margins
from gimbalstab.analysis.metrics import run_metrics, statistics_window
from gimbalstab.analysis.psd import PSD, band_table, psd_bands, welch_psd
from gimbalstab.controllers import Controller, FixedGainController, PaperLQG
from gimbalstab.design import FixedGainForm, design_scenario, lqg_fixed_gain
from gimbalstab.design.pi_notch import PINotchSpec, check_design_period, pi_notch_fixed_gain
from gimbalstab.errors import ConfigWarning
from gimbalstab.params import Scenario
from gimbalstab.report import compare_figures as cf
from gimbalstab.report.figures import save_figure
from gimbalstab.report.jsonio import write_json
from gimbalstab.report.tables import format_table
from gimbalstab.sim import SimResult, sampled_plant, simulate

#: The paper's brassboard figures (Sec. VI, Figs. 9 and 10).
PAPER_HARDWARE: dict[str, float] = {
    "lqg_rms_mV": 3.42,
    "pi_notch_rms_mV": 4.94,
    "lqg_mean_square_mV2": 11.67,
    "pi_notch_mean_square_mV2": 24.41,
    "rms_ratio_pi_over_lqg": 4.94 / 3.42,
    "mean_square_ratio_pi_over_lqg": 24.41 / 11.67,
}

NAMES = ("LQG", "PI + notch")
KEYS = {"LQG": "lqg", "PI + notch": "pi_notch"}
MARGIN_KEYS = ("gain_margin_upper_db", "gain_margin_lower_db", "phase_margin_deg", "delay_margin_s", "crossovers_hz")

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class Comparison:
    """Runs, spectra, loops and the summary of one comparison."""

    scenario: Scenario
    pi_spec: PINotchSpec
    runs: dict[str, SimResult]
    psds: dict[str, PSD]
    loops: dict[str, tuple[Loop, LoopMargins]]
    summary: dict[str, Any]


def _error_V(result: SimResult, discard: float) -> np.ndarray:
    """Gyro output minus command after the start-up, V: the rate error as the gyro reads it (-z / 10)."""
    keep = statistics_window(result, discard)
    return np.asarray(result.gyro_output[keep] - result.command[keep])


def compare(
    scenario: Scenario,
    pi_spec: PINotchSpec,
    *,
    lqg_form: FixedGainForm | None = None,
    segment: int = 1024,
    progress: Progress | None = None,
) -> Comparison:
    """Simulate the LQG and the PI + notch on the scenario's seed and analyse both loops.

    Parameters
    ----------
    scenario
        Plant, disturbances, duration and seed.
    pi_spec
        The PI + notch design (e.g. from :func:`gimbalstab.config.designs.load_pi_design`).
    lqg_form
        The LQG to run, in the fixed-gain form (e.g. a design file's); None designs the
        paper's LQG for the scenario.
    segment
        Welch segment length, samples.
    progress
        Called as ``progress(stage, fraction)``.
    """
    check_design_period(pi_spec, scenario.sampling.period)
    sim = scenario.simulation
    lqg_ctrl: Controller
    if lqg_form is None:
        design = design_scenario(scenario)
        lqg, lqg_ctrl = lqg_fixed_gain(design), PaperLQG(design)
    else:
        lqg, lqg_ctrl = lqg_form, FixedGainController(lqg_form, faults=None)  # run as a design made here is
    forms = {"LQG": lqg, "PI + notch": pi_notch_fixed_gain(pi_spec)}
    # The loops first: an unstable one is said before the runs, whose result it explains.
    loops = {}
    for n, f in forms.items():
        loop = fixed_gain_loop(scenario, f, delay=scenario.loop_delay)
        loops[n] = (loop, loop_margins(loop))
        if not loops[n][1].stable:
            radius = float(max(abs(loops[n][1].closed_loop_poles)))
            warnings.warn(
                f"the {n} loop is unstable on this plant (closed-loop spectral radius {radius:.4f}): "
                "its margins are undefined, and its run shows an unstable loop held by the saturation or running away",
                ConfigWarning,
                stacklevel=2,
            )
    ctrls: dict[str, Controller] = {
        "LQG": lqg_ctrl,
        "PI + notch": FixedGainController(forms["PI + notch"]),
    }
    plant = sampled_plant(scenario)
    runs: dict[str, SimResult] = {}
    for name, ctrl in ctrls.items():
        stage = (lambda f, n=name: progress(n, f)) if progress is not None else None
        runs[name] = simulate(plant, ctrl, duration=sim.duration, rng=np.random.default_rng(sim.seed), progress=stage)
    psds = {n: welch_psd(_error_V(r, sim.discard), period=plant.period, unit="mV", scale=1e3, segment=segment)
            for n, r in runs.items()}
    summary = _summary(scenario, pi_spec, runs, psds, loops)
    return Comparison(scenario=scenario, pi_spec=pi_spec, runs=runs, psds=psds, loops=loops, summary=summary)


def _summary(scenario: Scenario, pi_spec: PINotchSpec, runs: dict[str, SimResult], psds: dict[str, PSD],
             loops: dict[str, tuple[Loop, LoopMargins]]) -> dict[str, Any]:
    sim = scenario.simulation
    out: dict[str, Any] = {}
    for n in NAMES:
        rm = run_metrics(runs[n], discard=sim.discard, saturation=scenario.actuator.saturation)
        err = _error_V(runs[n], sim.discard) * 1e3
        m = loops[n][1].to_dict()
        out[KEYS[n]] = {
            "metrics": {
                "gyro_error_rms_mV": float(np.sqrt(np.mean(err**2))),
                "gyro_error_mean_square_mV2": float(np.mean(err**2)),
                "psd_mean_square_mV2": psds[n].mean_square,
                "los_rate_rms": rm.los_rate_rms,
                "los_rate_peak": rm.los_rate_peak,
                "control_rms": rm.control_rms,
                "saturation_fraction": rm.saturation_fraction,
                "diverged": rm.diverged,
                "saturated": rm.saturated,
            },
            "margins": m,
        }
    lq, pi = out["lqg"]["metrics"], out["pi_notch"]["metrics"]
    out["ratios_pi_over_lqg"] = {
        "gyro_error_rms": pi["gyro_error_rms_mV"] / lq["gyro_error_rms_mV"],
        "gyro_error_mean_square": pi["gyro_error_mean_square_mV2"] / lq["gyro_error_mean_square_mV2"],
        "los_rate_rms": pi["los_rate_rms"] / lq["los_rate_rms"],
    }
    bands = psd_bands([m.frequency_hz for m in scenario.gimbal.modes], scenario.sampling.nyquist_hz)
    out["bands"] = band_table({KEYS[n]: psds[n] for n in NAMES}, bands)
    out["paper_hardware"] = PAPER_HARDWARE
    out["pi_design"] = {
        "kp": pi_spec.kp,
        "integral_corner_hz": pi_spec.integral_corner_hz,
        "notches": [{"frequency_hz": x.frequency_hz, "radius": x.radius} for x in pi_spec.notches],
        "tracking_time": pi_spec.tracking_time,
    }
    out["settings"] = {"duration": sim.duration, "seed": sim.seed, "discard": sim.discard,
                       "period": scenario.sampling.period, "version": __version__}
    return out


def _db(x: Any) -> str:
    return x if isinstance(x, str) else ("-" if x is None else f"{x:+.2f}")


def _ms(x: Any) -> str:
    return x if isinstance(x, str) else ("-" if x is None else f"{x * 1e3:.3f}")


def _margin(margins: dict[str, Any], key: str, show: Any) -> str:
    """A margin for the table; an unstable loop has none."""
    return "unstable" if not margins["stable"] else show(margins[key])


COMPARISON_HEADER = ("quantity", "LQG", "PI + notch", "PI / LQG", "paper hardware (LQG / PI)")
BAND_HEADER = ("band (Hz)", "LQG mean square (mV^2)", "PI + notch (mV^2)", "lower")


def comparison_table(summary: dict[str, Any]) -> str:
    """rms, mean square, ratios and margins of both loops, with the paper's hardware figures."""
    main = format_table(COMPARISON_HEADER, comparison_rows(summary))
    return main + "\n\n" + format_table(BAND_HEADER, band_rows(summary))


def comparison_rows(summary: dict[str, Any]) -> list[list[str]]:
    """The rows of the first table of :func:`comparison_table`: :data:`COMPARISON_HEADER`'s columns."""
    lq, pi, r, hw = summary["lqg"], summary["pi_notch"], summary["ratios_pi_over_lqg"], summary["paper_hardware"]
    rows = [
        ["gyro-output error rms (mV)", f"{lq['metrics']['gyro_error_rms_mV']:.3f}",
         f"{pi['metrics']['gyro_error_rms_mV']:.3f}", f"{r['gyro_error_rms']:.3f}",
         f"{hw['lqg_rms_mV']:.2f} / {hw['pi_notch_rms_mV']:.2f} = {hw['rms_ratio_pi_over_lqg']:.3f}"],
        ["gyro-output error mean square (mV^2)", f"{lq['metrics']['gyro_error_mean_square_mV2']:.3f}",
         f"{pi['metrics']['gyro_error_mean_square_mV2']:.3f}", f"{r['gyro_error_mean_square']:.3f}",
         f"{hw['lqg_mean_square_mV2']:.2f} / {hw['pi_notch_mean_square_mV2']:.2f} = {hw['mean_square_ratio_pi_over_lqg']:.3f}"],
        ["LOS rate rms (mrad/s)", f"{lq['metrics']['los_rate_rms'] * 1e3:.3f}", f"{pi['metrics']['los_rate_rms'] * 1e3:.3f}",
         f"{r['los_rate_rms']:.3f}", "-"],
    ]
    for key, label in [("gain_margin_upper_db", "upper gain margin (dB)"), ("gain_margin_lower_db", "lower gain margin (dB)"),
                       ("phase_margin_deg", "phase margin, min |PM| (deg)")]:
        rows.append([label, _margin(lq["margins"], key, _db), _margin(pi["margins"], key, _db), "", "-"])
    rows.append(["delay margin (ms)", _margin(lq["margins"], "delay_margin_s", _ms),
                 _margin(pi["margins"], "delay_margin_s", _ms), "", "-"])
    hz = lambda v: ", ".join(f"{x:.1f}" for x in v)  # noqa: E731
    rows.append(["gain crossovers (Hz)", hz(lq["margins"]["crossovers_hz"]), hz(pi["margins"]["crossovers_hz"]), "", "-"])
    rows.append(["min |1 + L|", f"{lq['margins']['min_return_difference']:.3f}", f"{pi['margins']['min_return_difference']:.3f}", "", "-"])
    rows.append(["largest controller |pole|", f"{lq['margins']['max_controller_pole_radius']:.4f}",
                 f"{pi['margins']['max_controller_pole_radius']:.4f}", "", "-"])
    return rows


def band_rows(summary: dict[str, Any]) -> list[list[str]]:
    """Mean square of the gyro-output error of both loops per band: :data:`BAND_HEADER`'s columns."""
    return [[f"{b['band_hz'][0]:g}-{b['band_hz'][1]:g}", f"{b['mean_square']['lqg']:.4f}",
              f"{b['mean_square']['pi_notch']:.4f}", "LQG" if b["lowest"] == "lqg" else "PI + notch"]
            for b in summary["bands"]]


def comparison_figures(cmp: Comparison) -> dict[str, Figure]:
    """The figures, keyed by file stem."""
    mode = tuple(m.frequency_hz for m in cmp.scenario.gimbal.modes)
    both = {n: cmp.psds[n] for n in NAMES}
    return {
        "psd_both": cf.psd_figure(both, title="Figs. 9 and 10 — PSD of the gyro-output error", mode_hz=mode),
        "fig9_psd_lqg": cf.psd_figure({"LQG": both["LQG"]}, title="PSD of the gyro-output error, LQG (the paper's Fig. 9)", mode_hz=mode),
        "fig10_psd_pi_notch": cf.psd_figure({"PI + notch": both["PI + notch"]},
                                            title="PSD of the gyro-output error, PI + notch (the paper's Fig. 10)", mode_hz=mode),
        "cumulative_rms": cf.cumulative_rms_figure(both),
        "time_histories": cf.time_histories_figure(cmp.runs, discard=cmp.scenario.simulation.discard),
        "bode": cf.bode_figure(cmp.loops),
        "nyquist": cf.nyquist_figure(cmp.loops),
    }


def write_comparison(cmp: Comparison, out: Path) -> list[Path]:
    """Write the figures (PNG and SVG), ``compare.json`` and ``compare_table.txt`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, fig in comparison_figures(cmp).items():
        written += save_figure(fig, out / name)
    j = write_json(out / "compare.json", cmp.summary)
    t = out / "compare_table.txt"
    t.write_text(comparison_table(cmp.summary) + "\n", encoding="utf-8")
    return written + [j, t]
