"""Design files on the command line: ``--design FILE`` for any family, picking a trade-off point, advice.

Every command that runs a controller reads it through :func:`read_design`, so a design is
refused the same way everywhere when it was made for another period or plant.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from gimbalstab.cli.app import option_keys
from gimbalstab.analysis.margins import LoopMargins, MarginDemand, fixed_gain_loop, loop_margins
from gimbalstab.analysis.metrics import linear_loop_check
from gimbalstab.config.design_file import DesignFile, default_pi_design, dumps_design, load_design, plant_hash
from gimbalstab.controllers import FixedGainController
from gimbalstab.design.pi_notch import PINotchSpec
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario
from gimbalstab.tuning.tradeoff import TRADEOFF_DESIGNS, design_file_name, with_sensors
from gimbalstab.report.design_html import write_design_data, write_design_report

BOTH_HELP = "Design file of either family, LQG or PI + notch; give it twice for one of each (default: both designed for --config; the PI + notch is the shipped one for the brassboard's plant, else tuned now)."
DESIGN_HELP = "Design file (design.toml from `gimbalstab design --out`, `tune` or `tradeoff`), LQG or PI + notch."
ADVICE_DEMAND = MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)


OTHER_PLANT_HELP = "Run a --design made for another plant (same period) on this config's, warned: a mismatch test on purpose."


def read_design(path: Path, scenario: Scenario, *, option: str = "--design", other_plant: bool = False,
                can_test: bool = True) -> DesignFile:
    """The design file at ``path``, checked as a whole against ``scenario`` before any work.

    Refused, in one ConfigError naming ``option``, when any table is malformed or out of range,
    when it was made for another period or sensor set, or for another plant or none on record
    unless ``other_plant``, and when its linear loop on this plant is unstable: a run of it
    would show the saturation or a runaway, not the design. With ``other_plant`` the design is
    being tested on a plant it was not made for, so an unstable loop is run, and flagged by the
    command as any unstable loop is (simulate's ``linear_loop_stable``, compare's and the study's
    warnings).
    ``can_test`` says whether the command takes ``--other-plant`` (codegen does not), for the advice.
    """
    d = load_design(path, option=option, require_plant=not other_plant)
    d.check(scenario, option=option, other_plant=other_plant)
    try:
        with np.errstate(all="ignore"):
            check = linear_loop_check(scenario, d.form)
        finite = bool(np.isfinite(check.linear_loop_spectral_radius))
    except np.linalg.LinAlgError:  # eig of a closed-loop matrix that overflowed to inf
        finite = False
    if not finite:
        raise ConfigError("the design's gains overflow its closed loop on this plant (a closed-loop pole is not finite); "
                          "check the [controller] matrices", key=option)
    if not check.linear_loop_stable and not other_plant:
        raise ConfigError(
            f"the {d.family} design's linear loop is unstable on this config's plant (closed-loop spectral radius "
            f"{check.linear_loop_spectral_radius:.4f} at a loop delay of {scenario.loop_delay:g} s), so a run would show "
            "the saturation or a runaway, not the design; make a stable one with 'gimbalstab design --config ... "
            "--out design.toml' (or tradeoff)" + (", or pass --other-plant to run it anyway, as a test" if can_test else ""),
            key=option)
    return d


def design_runtime(d: DesignFile) -> FixedGainController:
    """The controller of a design file as the simulator runs it (the bare form, as for a design made in process)."""
    return FixedGainController(d.form, faults=None)


def pick_from_tradeoff(directory: Path, *, family: str, delay: float, gain_margin_db: float, sensors: str = "gyro") -> Path:
    """The design file ``gimbalstab tradeoff`` wrote for one family, delay, margin demand and sensor set.

    Raises
    ------
    ConfigError
        Naming ``--from-tradeoff`` (no such directory or no designs in it) or ``--gm``/``--delay``
        (no point at that demand), with the points there are.
    """
    folder = Path(directory) / TRADEOFF_DESIGNS
    if not folder.is_dir():
        raise ConfigError(f"{folder} not found: pass a directory written by 'gimbalstab tradeoff --out'", key="--from-tradeoff")
    path = folder / design_file_name(family, delay=delay, gain_margin_db=gain_margin_db, sensors=sensors)
    if not path.is_file():
        there = ", ".join(sorted(p.stem for p in folder.glob("*.toml"))) or "none"
        raise ConfigError(
            f"no {family}{'' if sensors == 'gyro' else ' ' + sensors} design at delay {delay * 1e3:g} ms and "
            f"GM {gain_margin_db:g} dB in {folder} "
            f"(a demand no design met is not written); found: {there}",
            key="--gm, --delay",
        )
    return path


def read_from_tradeoff(directory: Path, scenario: Scenario, *, family: str, delay: float, gain_margin_db: float,
                       sensors: str) -> tuple[Path, DesignFile]:
    """``design --from-tradeoff``: the picked point's file, read against ``scenario`` with the point's sensors.

    The margins do not read ``[base_gyro]`` (docs/base-sensor.md), so a gyro+base design is
    picked under any config; its file records the sensors, and a run refuses it without them.

    Raises
    ------
    ConfigError
        Naming ``--sensors`` for a name not in :data:`SENSORS`, else as :func:`pick_from_tradeoff`.
    """
    with option_keys(sensors="--sensors"), warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # the scenario's own warnings were shown as it was loaded
        run_as = with_sensors(scenario, sensors)
    path = pick_from_tradeoff(directory, family=family, delay=delay, gain_margin_db=gain_margin_db, sensors=sensors)
    return path, read_design(path, run_as, option="--from-tradeoff", can_test=False)


def controller_pole_radius(d: DesignFile) -> float:
    """The controller's own largest |pole|, max |eig(A_c)| (0 for a static controller)."""
    return float(max(abs(np.linalg.eigvals(d.form.A_c)), default=0.0)) if d.form.order else 0.0


def advice_lines(
    m: LoopMargins, *, period: float, delay: float, delay_aware: bool, pole_radius: float, from_tradeoff: bool = False
) -> list[str]:
    """The controller's own largest pole and, when the margins are short, the next command to run."""
    if pole_radius > 1.0 + 1e-9:
        note = " (the controller alone is unstable; the loop may still be stable)"
    elif pole_radius > 1.0 - 1e-9:
        note = " (on the unit circle: the controller integrates)"
    else:
        note = ""
    lines = [f"controller's own largest |pole| {pole_radius:.6f}{note}"]
    short = []
    if not ADVICE_DEMAND.met_by_margins(m):
        short.append(f"margins below GM {ADVICE_DEMAND.gain_margin_db:g} dB / PM {ADVICE_DEMAND.phase_margin_deg:g} deg")
    if not (m.stable and m.delay_margin_s >= period):
        short.append("delay margin under one sample")
    if not short:
        return lines
    if from_tradeoff:
        steps = ["'gimbalstab design --from-tradeoff DIR' with a larger --gm (survey more with 'gimbalstab tradeoff --gm ...')"]
    else:
        steps = ["'gimbalstab design --config ... --delay-aware' (designs for sampling.delay)"] if delay > 0.0 and not delay_aware else []
        steps.append(
            f"'gimbalstab tradeoff --config ... --out tradeoff' then 'gimbalstab design --config ... --from-tradeoff tradeoff "
            f"--gm {ADVICE_DEMAND.gain_margin_db:g} --out design.toml'"  # --delay defaults to the config's sampling.delay
        )
    lines.append(f"advice: {' and '.join(short)}; next run " + ", or ".join(steps))
    return lines


def designs_by_family(paths: list[Path] | None, scenario: Scenario, *, other_plant: bool = False) -> dict[str, DesignFile]:
    """The ``--design`` files of a command that runs both families, at most one of each, keyed by family."""
    out: dict[str, DesignFile] = {}
    for path in paths or []:
        d = read_design(path, scenario, other_plant=other_plant)
        if d.family in out:
            raise ConfigError(f"two {d.family} designs given; pass at most one of each family", key="--design")
        out[d.family] = d
    return out


def pi_spec_of(designs: dict[str, DesignFile], scenario: Scenario) -> PINotchSpec:
    """The PI + notch of the ``--design`` files, or one designed for the config (:func:`default_pi_design`)."""
    d = designs.get("pi-notch")
    spec = None if d is None else d.pi_spec  # a pi-notch design file always holds its [pi_notch]
    return default_pi_design(scenario) if spec is None else spec


def design_summary(d: DesignFile | None, *, family: str) -> str:
    """One line on how a controller was made: its family and record, for a header or a report."""
    if d is None:
        return ("lqg, the paper's zero-delay design from the config's [estimator] and [regulator]" if family == "lqg"
                else "pi-notch, designed for this config: the shipped one for the brassboard's plant, else tuned now")
    keys = ("source", "delay_aware", "input_noise_psd", "control_weight", "process_noise_psd", "mode_weight", "friction_rate",
            "gain_margin_db",
            "kp", "integral_corner_hz", "notch_radius")
    shown = [f"{k} = {d.made[k]:g}" if isinstance(d.made[k], float) else f"{k} = {d.made[k]}" for k in keys if k in d.made]
    return ", ".join([d.family, *shown])


def margins_summary(m: LoopMargins) -> str:
    """One line: the loop's stable gain interval, least |PM| and delay margin, or that it is unstable."""
    if not m.stable:
        return f"UNSTABLE (closed-loop spectral radius {max(abs(m.closed_loop_poles)):.4f})"
    return (f"GM [{m.gain_margin_lower_db:+.2f}, {m.gain_margin_upper_db:+.2f}] dB, PM {m.phase_margin_deg:.1f} deg, "
            f"delay margin {m.delay_margin_s * 1e3:.3f} ms")


def write_design_page(d: DesignFile, scenario: Scenario, out: Path, *, command: str, config_toml: str) -> list[Path]:
    """A design's files and page (:mod:`gimbalstab.report.design_html`) in ``out``, the page last.

    The margins are measured on ``scenario``'s plant at its delay; the file's own are shown beside
    them where they differ (a design tested on another plant on purpose).
    """
    delay = scenario.loop_delay
    loop = fixed_gain_loop(scenario, d.form, delay=delay)
    summary = {"family": d.family, "order": d.form.order, "period": d.form.period, "delay": delay, "made": d.made,
               "plant_matches": not d.plant_hash or d.plant_hash == plant_hash(scenario),
               "margins": loop_margins(loop).to_dict(), "margins_in_file": d.margins}
    files = write_design_data(out, summary=summary, design_toml=dumps_design(d), loop=loop, command=command,
                              config_toml=config_toml)
    return files + [write_design_report(out)]
