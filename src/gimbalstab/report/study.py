"""``gimbalstab study friction``: the paper's LQG against every friction law.

The paper designs its estimator on a random-walk friction state (eq. 1 with tau = inf) and
claims that it compensates the bearing friction "without the need to model stiction and
hysteresis". This study tests that claim: the one LQG, designed on that model (its design
does not depend on the friction law), runs against each law of the model library at the
levels of the scenario's ``[friction]`` sub-tables, next to no control and to the tuned
PI + notch baseline.

Every run of the study sees the same base motion and gyro noise (one seed, common random
numbers), so the rows differ by the friction law alone. Karnopp runs on the bearing rate
(on the brassboard the LOS rate cannot be stuck: the mode is non-collocated); the other
laws on the scenario's ``friction.relative_rate``.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gimbalstab import __version__
from gimbalstab.analysis.metrics import (
    LinearLoopCheck, friction_estimate_metrics, linear_loop_check, run_metrics, statistics_window,
)
from gimbalstab.controllers import Controller, FixedGainController, NoControl, PaperLQG
from gimbalstab.design import FixedGainForm, LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.design.pi_notch import PINotchSpec, check_design_period, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario
from gimbalstab.model.friction import registry
from gimbalstab.report import study_figures as sf
from gimbalstab.report.figures import save_figure
from gimbalstab.report.jsonio import json_safe, write_json
from gimbalstab.report.tables import format_table
from gimbalstab.sim import SimResult, sampled_plant, simulate

#: The controllers of every row, keyed as in ``study.json``, with their display names.
CONTROLLERS: dict[str, str] = {"no_control": "no control", "pi_notch": "PI + notch", "lqg": "LQG"}

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class LawResult:
    """The three runs of one friction law and their metrics.

    Attributes
    ----------
    law
        One of the registered laws (:func:`gimbalstab.model.friction.registry.law_names`).
    scenario
        The scenario the runs used: the base one with ``friction.law`` (and, for Karnopp,
        ``friction.relative_rate``) replaced.
    runs
        ``{"no_control" | "pi_notch" | "lqg": SimResult}``; the LQG run keeps its substep
        records (the law's relative rate and torque), for the figure of the law.
    row
        The metrics of :func:`law_row`, JSON-ready.
    """

    law: str
    scenario: Scenario
    runs: dict[str, SimResult]
    row: dict[str, Any]


@dataclass(frozen=True)
class FrictionStudy:
    """Every law's runs, in the order asked for, and the study's settings."""

    scenario: Scenario
    design: LQGDesign
    pi_spec: PINotchSpec
    laws: tuple[LawResult, ...]
    settings: dict[str, Any]

    @property
    def rows(self) -> list[dict[str, Any]]:
        """One metrics row per law."""
        return [r.row for r in self.laws]


def parse_laws(text: str | None) -> tuple[str, ...]:
    """Comma-separated law names (None: every law), checked against the model library.

    Raises
    ------
    ConfigError
        Keyed ``laws``, for an unknown or repeated name or an empty list.

    Examples
    --------
    >>> parse_laws("dahl, coulomb")
    ('dahl', 'coulomb')
    """
    if text is None:
        return registry.law_names()
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    return check_laws(names)


def check_laws(laws: Sequence[str]) -> tuple[str, ...]:
    """``laws`` as a tuple, if each is a registered friction law given once; else a ConfigError keyed ``laws``."""
    known = registry.law_names()
    if not laws:
        raise ConfigError(f"needs at least one friction law of {', '.join(known)}", key="laws")
    for name in laws:
        if name not in known:
            raise ConfigError(f"unknown friction law {name!r}; expected some of {', '.join(known)}", key="laws")
        if list(laws).count(name) > 1:
            raise ConfigError(f"friction law {name!r} is given more than once", key="laws")
    return tuple(laws)


def law_scenario(base: Scenario, law: str) -> Scenario:
    """``base`` with ``friction.law = law``: a law that sticks (Karnopp) on the bearing rate, the others on the base's.

    The law's parameters are those of the base scenario's ``[friction.<law>]`` sub-table
    (the preset's defaults unless the user's config overrides them).

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> law_scenario(load_scenario(), "karnopp").friction.relative_rate
    'bearing'
    """
    check_laws([law])
    rate = "bearing" if registry.entry(law).bearing_only else base.friction.relative_rate
    friction = dataclasses.replace(base.friction, law=law, relative_rate=rate)
    with warnings.catch_warnings():  # the base has warned already; only the friction changes here
        warnings.simplefilter("ignore", ConfigWarning)
        return dataclasses.replace(base, friction=friction)


def law_parameters(scenario: Scenario) -> dict[str, Any]:
    """The friction parameters the scenario's law uses, as in its TOML tables."""
    f = scenario.friction
    out: dict[str, Any] = {"coulomb_torque": f.coulomb_torque}
    if "smoothing_rate" in {field.name for field in dataclasses.fields(registry.entry(f.law).law)}:
        out["smoothing_rate"] = f.smoothing_rate
    table = f.table(f.law)
    if table is not None:
        out.update(dataclasses.asdict(table))  # type: ignore[call-overload]
    return out


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def law_row(
    scenario: Scenario, runs: dict[str, SimResult], *, loops: dict[str, LinearLoopCheck] | None = None
) -> dict[str, Any]:
    """The metrics of one law's three runs.

    Keys: ``law``, ``relative_rate``, ``parameters``; ``<controller>`` with the run metrics
    of :func:`gimbalstab.analysis.metrics.run_metrics` (and ``diverged_at``, s or None;
    for the controllers in ``loops``, their :class:`~gimbalstab.analysis.LinearLoopCheck`);
    ``none_over_lqg`` and ``lqg_over_pi`` (LOS-rate rms ratios: the first > 1 and the
    second < 1 favour the LQG); ``lqg_beats_none`` and ``lqg_beats_pi``;
    ``friction_rms`` (in-oz, the actual friction under the LQG); ``friction_estimate``
    with ``rms_error`` (in-oz) and ``correlation``. A diverged run's statistics cover
    the samples before it diverged; a diverged or ``saturated`` run, or one whose linear loop
    is unstable, never counts as a win.
    """
    sim, u_max = scenario.simulation, scenario.actuator.saturation
    row: dict[str, Any] = {
        "law": scenario.friction.law,
        "relative_rate": scenario.friction.relative_rate,
        "parameters": law_parameters(scenario),
    }
    for key in CONTROLLERS:
        m: dict[str, Any] = dict(run_metrics(runs[key], discard=sim.discard, saturation=u_max).to_dict())
        m["diverged_at"] = runs[key].diverged_at
        if loops is not None and key in loops:
            m.update(loops[key].to_dict())
        row[key] = m
    lqg, none, pi = row["lqg"], row["no_control"], row["pi_notch"]
    row["none_over_lqg"] = none["los_rate_rms"] / lqg["los_rate_rms"]
    row["lqg_over_pi"] = lqg["los_rate_rms"] / pi["los_rate_rms"]
    # A diverged run, one held at the saturation most of the time (a limit cycle), or one of an
    # unstable linear loop never wins.
    failed = {k: bool(row[k]["diverged"] or row[k]["saturated"] or not row[k].get("linear_loop_stable", True))
              for k in CONTROLLERS}
    row["lqg_beats_none"] = bool(not failed["lqg"] and (failed["no_control"] or row["none_over_lqg"] > 1.0))
    row["lqg_beats_pi"] = bool(not failed["lqg"] and (failed["pi_notch"] or row["lqg_over_pi"] < 1.0))
    r = runs["lqg"]
    keep = statistics_window(r, sim.discard) & np.isfinite(r.friction)
    row["friction_rms"] = _rms(r.friction[keep])
    row["friction_estimate"] = friction_estimate_metrics(r, discard=sim.discard).to_dict()
    return row


def _controllers(
    design: LQGDesign, pi_spec: PINotchSpec, *, period: float, lqg_form: FixedGainForm | None
) -> dict[str, Controller]:
    return {
        "no_control": NoControl(period=period),
        "pi_notch": FixedGainController(pi_notch_fixed_gain(pi_spec)),
        "lqg": PaperLQG(design) if lqg_form is None else FixedGainController(lqg_form, faults=None),
    }


def _loops(
    scenario: Scenario, design: LQGDesign, pi_spec: PINotchSpec, lqg_form: FixedGainForm | None
) -> dict[str, LinearLoopCheck]:
    """The linear-loop check of the two feedback controllers on ``scenario``'s plant."""
    forms = {"pi_notch": pi_notch_fixed_gain(pi_spec), "lqg": lqg_fixed_gain(design) if lqg_form is None else lqg_form}
    return {key: linear_loop_check(scenario, form) for key, form in forms.items()}


def friction_study(
    scenario: Scenario,
    pi_spec: PINotchSpec,
    *,
    laws: Sequence[str] | None = None,
    lqg_form: FixedGainForm | None = None,
    progress: Progress | None = None,
) -> FrictionStudy:
    """Run no control, the PI + notch and the paper's LQG under each friction law.

    Parameters
    ----------
    scenario
        Plant, disturbances, friction levels, duration and seed. Its ``friction.law`` is
        replaced by each of ``laws`` in turn.
    pi_spec
        The PI + notch baseline (e.g. :func:`gimbalstab.config.designs.load_pi_design`).
    laws
        Friction laws to run, in order (default: every registered law).
    lqg_form
        The LQG to run, in the fixed-gain form (e.g. a design file's); None runs the
        paper's LQG designed for the scenario (kept as the study's ``design`` either way).
    progress
        Called as ``progress(stage, fraction)``, with stage ``"<law>: <controller>"``.

    Raises
    ------
    ConfigError
        For an unknown law, or a PI design whose period differs from the scenario's.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.config.designs import load_pi_design
    >>> s = load_scenario(overrides={"simulation": {"duration": 0.6}})
    >>> study = friction_study(s, load_pi_design(), laws=["coulomb"])
    >>> study.rows[0]["lqg_beats_none"]
    True
    """
    laws = check_laws(registry.law_names() if laws is None else laws)
    check_design_period(pi_spec, scenario.sampling.period)
    sim = scenario.simulation
    design = design_scenario(scenario)  # eq. (1) with the estimator's tau: the same for every law
    # The linear loops do not depend on the friction law: an unstable one is said once, before the runs.
    loops = _loops(scenario, design, pi_spec, lqg_form)
    for key, check in loops.items():
        if not check.linear_loop_stable:
            warnings.warn(check.warning(CONTROLLERS[key], delay=scenario.loop_delay), ConfigWarning, stacklevel=2)
    results = []
    for law in laws:
        s = law_scenario(scenario, law)
        plant = sampled_plant(s)
        runs: dict[str, SimResult] = {}
        for key, ctrl in _controllers(design, pi_spec, period=plant.period, lqg_form=lqg_form).items():
            stage = f"{law}: {CONTROLLERS[key]}"
            report = (lambda f, st=stage: progress(st, f)) if progress is not None else None
            runs[key] = simulate(plant, ctrl, duration=sim.duration, rng=np.random.default_rng(sim.seed),
                                 record_substeps=key == "lqg", progress=report)  # the LQG's law trace, per substep
        results.append(LawResult(law=law, scenario=s, runs=runs, row=law_row(s, runs, loops=loops)))
    settings = {
        "duration": sim.duration,
        "seed": sim.seed,
        "discard": sim.discard,
        "period": scenario.sampling.period,
        "substeps": scenario.sampling.substeps,
        "relative_rate": scenario.friction.relative_rate,
        "bearing_only_laws": [e.name for e in registry.laws() if e.bearing_only],
        "estimator_friction_time_constant": scenario.estimator.friction_time_constant,
        "estimator_process_noise_psd": scenario.estimator.process_noise_psd,
        "pi_design": {
            "kp": pi_spec.kp,
            "integral_corner_hz": pi_spec.integral_corner_hz,
            "notches": [{"frequency_hz": n.frequency_hz, "radius": n.radius} for n in pi_spec.notches],
        },
        "version": __version__,
    }
    return FrictionStudy(scenario=scenario, design=design, pi_spec=pi_spec, laws=tuple(results), settings=settings)


def _mrad(m: dict[str, Any]) -> str:
    text = f"{m['los_rate_rms'] * 1e3:.3f}"
    if m["diverged"]:
        text = f"{text} (diverged at {m['diverged_at']:.3g} s)"
    elif m["saturated"]:
        text = f"{text} (saturated {m['saturation_fraction']:.0%})"
    return text if m.get("linear_loop_stable", True) else f"{text} (unstable loop)"


STUDY_HEADER = ("law", "rate", "none", "PI+notch", "LQG", "none/LQG", "LQG/PI",
                "T_f rms", "T_f^ err", "corr", "LQG beats none")
STUDY_NOTE = ("LOS-rate rms in mrad/s. rate: the relative rate that drives the law (los = x1 - base,\n"
              "bearing = x1 + x3/w_r^2 - base). T_f rms, T_f^ err: rms of the actual friction and of the\n"
              "LQG's estimate error, in-oz; corr: correlation of the estimate with the actual friction.")


def study_table(rows: Sequence[dict[str, Any]]) -> str:
    """One line per law: LOS-rate rms of each controller, the ratios and the friction estimate."""
    return format_table(STUDY_HEADER, study_rows(rows)) + "\n" + STUDY_NOTE


def study_rows(rows: Sequence[dict[str, Any]]) -> list[list[str]]:
    """The lines of :func:`study_table`: :data:`STUDY_HEADER`'s columns, one per law."""
    lines = []
    for r in rows:
        fe = r["friction_estimate"]
        lines.append([
            r["law"],
            r["relative_rate"],
            _mrad(r["no_control"]),
            _mrad(r["pi_notch"]),
            _mrad(r["lqg"]),
            f"{r['none_over_lqg']:.1f}",
            f"{r['lqg_over_pi']:.3f}",
            f"{r['friction_rms']:.2f}",
            f"{fe['rms_error']:.2f}",
            f"{fe['correlation']:.3f}",
            "yes" if r["lqg_beats_none"] else "NO",
        ])
    return lines


def study_summary(study: FrictionStudy) -> dict[str, Any]:
    """The contents of ``study.json``: settings, one row per law, and the verdict."""
    rows = study.rows
    return json_safe({
        "settings": study.settings,
        "laws": rows,
        "lqg_beats_none_everywhere": all(r["lqg_beats_none"] for r in rows),
        "lqg_loses_to_none": [r["law"] for r in rows if not r["lqg_beats_none"]],
        "lqg_loses_to_pi": [r["law"] for r in rows if not r["lqg_beats_pi"]],
    })


def study_figures(study: FrictionStudy) -> dict[str, Figure]:
    """One figure per law (``friction_<law>``) and the summary across laws, keyed by file stem."""
    discard = study.scenario.simulation.discard
    figs = {
        f"friction_{r.law}": sf.law_figure(r.runs, law=r.law, relative_rate=r.row["relative_rate"], discard=discard)
        for r in study.laws
    }
    figs["friction_summary"] = sf.summary_figure(study.rows)
    return figs


def write_study(study: FrictionStudy, out: Path) -> list[Path]:
    """Write the figures (PNG and SVG), ``study.json`` and ``study_table.txt`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, fig in study_figures(study).items():
        written += save_figure(fig, out / name)
    j = out / "study.json"
    write_json(j, study_summary(study))
    t = out / "study_table.txt"
    t.write_text(study_table(study.rows) + "\n", encoding="utf-8")
    return written + [j, t]
