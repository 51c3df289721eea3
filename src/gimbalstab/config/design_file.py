"""A designed controller as one TOML file: what ``design``, ``tune`` and ``tradeoff`` write and every command reads.

The file holds the controller in the fixed-gain form (docs/architecture.md), so that a
command runs exactly the controller that was designed, whatever its family::

    [design]
    family = "lqg"              # or "pi-notch", "hinf"
    plant_hash = "..."          # sha256 of the config's plant: [gimbal], [gyro], [actuator], sampling.period/delay
    config_hash = "..."         # sha256 of the whole config it was made with (informative)
    version = "..."

    [design.made]               # how it was made: delay_aware, input_noise_psd (LTR), weights, ...
                                # and sensors = "gyro+base" for a design made with the base gyro's
                                # feed-forward (docs/base-sensor.md; no key: "gyro")
    [design.margins]            # its loop margins at the config's delay (scalars only)

    [controller]                # u_lin = C_c x_c + D_c [z, cmd]; x_c' = A_c x_c + B_c [z, cmd] + E_c (u - u_lin)
    period = 0.001              # s
    saturation = 10.0           # V
    A_c = [[...], ...]          # rows; B_c likewise, (n, 2)
    C_c = [...]
    D_c = [...]
    E_c = [...]
    F_c = [...]                 # optional: T_f hat (in-oz) = F_c x_c + F_d [z, cmd]
    F_d = [...]

    [monitor]                   # LQG only: its innovation monitor (nu = H_c x_c + H_d [z, cmd], variance S, V^2)
    [pi_notch]                  # PI + notch only: its parameters (config/designs.py's layout)

A file with only ``[pi_notch]`` (written by earlier versions of ``gimbalstab tune``) reads
as a PI + notch design with no hashes; only its period is checked.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab import __version__
from gimbalstab.codegen import config_hash
from gimbalstab.config.designs import load_pi_design, pi_design_from_dict, required_number
from gimbalstab.config.loader import load_scenario
from gimbalstab.config.dump import dumps_toml
from gimbalstab.config.loader import read_toml, scenario_to_dict
from gimbalstab.controllers import InnovationMonitor, lqg_innovation_monitor
from gimbalstab.design import FixedGainForm, LQGDesign
from gimbalstab.design.hinf import HinfDesign
from gimbalstab.design.pi_notch import PINotchSpec, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario

FAMILIES = ("lqg", "pi-notch", "hinf")
_TOP = {"design", "controller", "monitor", "pi_notch", "tuning"}
_FORM = ("A_c", "B_c", "C_c", "D_c", "E_c")
_DESIGN_KEYS = {"family", "plant_hash", "config_hash", "version", "made", "margins"}
#: A plant or config hash as :func:`plant_hash` writes it.
SHA256 = re.compile(r"[0-9a-f]{64}")


@dataclass(frozen=True, kw_only=True)
class DesignFile:
    """A designed controller with how it was made.

    Attributes
    ----------
    family
        "lqg", "pi-notch" or "hinf".
    form
        The controller in the fixed-gain form (with the T_f hat row for an LQG).
    plant_hash
        :func:`plant_hash` of the config it was made for ("" for a file that has none).
    config_hash
        sha256 of that whole config ("" if unknown).
    made
        How it was made (delay_aware, input_noise_psd, weights, source), scalars.
    margins
        Its loop margins at the config's delay (scalar entries of ``LoopMargins.to_dict``).
    monitor
        The LQG's innovation monitor, as designed with the config's ``[monitor]`` keys;
        None for a PI + notch.
    pi_spec
        The PI + notch parameters; None for an LQG.
    from_spec
        True for a ``tune`` file (``[pi_notch]`` alone): its gains are computed from the spec, and
        it has no plant record to miss.
    """

    family: str
    form: FixedGainForm
    plant_hash: str = ""
    config_hash: str = ""
    made: dict[str, Any] = field(default_factory=dict)
    margins: dict[str, Any] = field(default_factory=dict)
    monitor: InnovationMonitor | None = None
    pi_spec: PINotchSpec | None = None
    from_spec: bool = False

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ConfigError(f"must be one of {', '.join(FAMILIES)}, found {self.family!r}", key="design.family")

    @property
    def sensors(self) -> str:
        """The sensors the design was made for, ``made.sensors``: "gyro+base" or "gyro" (a file without the key)."""
        return str(self.made.get("sensors", "gyro"))

    def check(self, scenario: Scenario, *, option: str = "--design", other_plant: bool = False) -> None:
        """Refuse a design made for another sample period, plant or sensor set than ``scenario``'s.

        With ``other_plant``, a design made for another plant (same period) is a test on
        purpose: it is warned about (:class:`~gimbalstab.errors.ConfigWarning`), not refused.
        A design made with the base gyro's feed-forward (``made.sensors = "gyro+base"``) is
        refused where ``base_gyro.enabled`` is false: it counts on the feed-forward for the
        friction. A gyro design where the base gyro is on runs with the feed-forward added, as
        the config's own controller does, with a warning.

        Raises
        ------
        ConfigError
            Keyed by ``option``, saying what differs and how to make a design for this config.
        """
        how = "make one for it with 'gimbalstab design --config ... --out design.toml' (or tune, tradeoff)"
        period = scenario.sampling.period
        if abs(self.form.period - period) > 1e-12 * period:
            raise ConfigError(
                f"the design's period {self.form.period:g} s differs from sampling.period = {period:g} s; {how}", key=option
            )
        self._check_sensors(scenario, option=option)
        u_max = scenario.actuator.saturation
        if self.form.saturation > u_max * (1.0 + 1e-12):
            raise ConfigError(
                f"the design's controller.saturation = {self.form.saturation:g} V exceeds this config's actuator.saturation "
                f"= {u_max:g} V: the amplifier would clip before the controller does, and its anti-windup would not see "
                f"it; set controller.saturation <= {u_max:g} or {how}", key=option)
        if other_plant and not self.plant_hash and not self.from_spec:
            warnings.warn(f"{option}: the design has no plant record (design.plant_hash); it is tested on this config's "
                          "plant as asked (--other-plant)", ConfigWarning, stacklevel=2)
        if self.plant_hash and self.plant_hash != plant_hash(scenario):
            if other_plant:
                warnings.warn(f"{option}: the design was made for another plant than this config's; it is tested on "
                              "this one as asked (--other-plant)", ConfigWarning, stacklevel=2)
                return
            raise ConfigError(
                "the design was made for another plant (its [gimbal], [gyro], [actuator] or sampling.delay "
                f"differ from this config's); {how}",
                key=option,
            )


    def _check_sensors(self, scenario: Scenario, *, option: str) -> None:
        """Refuse a base-gyro design without the base gyro; warn of a gyro design with it (see :meth:`check`)."""
        on = scenario.base_gyro.enabled
        if self.sensors == "gyro+base" and not on:
            raise ConfigError(
                'the design was made with the base gyro\'s friction feed-forward (design.made.sensors = "gyro+base") '
                "and is not run without it, but base_gyro.enabled = false here; set [base_gyro] enabled = true "
                "(a trade-off's config_base.toml) or take the gyro design (design --from-tradeoff ... --sensors gyro)",
                key=option,
            )
        if self.sensors == "gyro" and on:
            warnings.warn(f"{option}: the design was made without the base gyro (design.made.sensors = \"gyro\"); it "
                          "runs with base_gyro.enabled's feed-forward added", ConfigWarning, stacklevel=3)


def plant_hash(scenario: Scenario) -> str:
    """sha256 of the keys a designed controller depends on: [gimbal], [gyro], [actuator], sampling.period and delay.

    Disturbances (friction, base motion, noise) and run settings are left out: the same
    controller may be tested under any of them.
    """
    d = scenario_to_dict(scenario)
    sampling = {"period": d["sampling"]["period"], "delay": d["sampling"]["delay"]}
    return config_hash({"gimbal": d["gimbal"], "gyro": d["gyro"], "actuator": d["actuator"], "sampling": sampling})


def lqg_design_file(design: LQGDesign, scenario: Scenario, *, made: dict[str, Any], margins: dict[str, Any]) -> DesignFile:
    """The design file of an LQG designed for ``scenario``."""
    return DesignFile(
        family="lqg", form=design.controller(friction_estimate=True), plant_hash=plant_hash(scenario),
        config_hash=config_hash(scenario_to_dict(scenario)), made=made, margins=margins,
        monitor=lqg_innovation_monitor(design, scenario.monitor),
    )


def hinf_design_file(design: HinfDesign, scenario: Scenario, *, made: dict[str, Any], margins: dict[str, Any]) -> DesignFile:
    """The design file of an H-infinity design made for ``scenario``."""
    return DesignFile(family="hinf", form=design.form(), plant_hash=plant_hash(scenario),
                      config_hash=config_hash(scenario_to_dict(scenario)), made=made, margins=margins)


def pi_notch_design_file(spec: PINotchSpec, scenario: Scenario, *, made: dict[str, Any], margins: dict[str, Any]) -> DesignFile:
    """The design file of a PI + notch tuned for ``scenario``."""
    return DesignFile(
        family="pi-notch", form=pi_notch_fixed_gain(spec), plant_hash=plant_hash(scenario),
        config_hash=config_hash(scenario_to_dict(scenario)), made=made, margins=margins, pi_spec=spec,
    )


def _plain(value: Any) -> Any:
    """What TOML can hold: None dropped, numpy scalars as floats, dicts and lists recursed."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value if v is not None]
    if isinstance(value, np.generic):
        return value.item()
    return value


def scalar_margins(margins: dict[str, Any]) -> dict[str, Any]:
    """The scalar entries of ``LoopMargins.to_dict()`` (the pole lists left out)."""
    return {k: v for k, v in margins.items() if isinstance(v, (bool, int, float, str))}


def dumps_design(d: DesignFile) -> str:
    """The TOML text of a design file."""
    f = d.form
    ctrl: dict[str, Any] = {
        "period": float(f.period), "saturation": float(f.saturation),
        "A_c": f.A_c.reshape(f.order, f.order).tolist(), "B_c": f.B_c.reshape(f.order, 2).tolist(),
        "C_c": f.C_c.tolist(), "D_c": f.D_c.tolist(), "E_c": f.E_c.tolist(),
    }
    if f.F_c is not None and f.F_d is not None:
        ctrl |= {"F_c": f.F_c.tolist(), "F_d": f.F_d.tolist()}
    doc: dict[str, Any] = {"design": {
        "family": d.family, "plant_hash": d.plant_hash, "config_hash": d.config_hash, "version": __version__,
        "made": _plain(d.made), "margins": _plain(d.margins),
    }, "controller": ctrl}
    if d.monitor is not None:
        doc["monitor"] = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(d.monitor).items()}
    if d.pi_spec is not None:
        s = d.pi_spec
        doc["pi_notch"] = _plain({
            "kp": s.kp, "integral_corner_hz": s.integral_corner_hz, "period": s.period, "saturation": s.saturation,
            "tracking_time": s.tracking_time,
            "notches": [{"frequency_hz": float(n.frequency_hz), "radius": float(n.radius)} for n in s.notches],
        })
    head = f"# The {d.family} controller in the fixed-gain form, written by gimbalstab {__version__}\n"
    return head + dumps_toml(doc)


def save_design(path: Path, d: DesignFile) -> Path:
    """Write ``d`` to ``path`` (its folder created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps_design(d), encoding="utf-8")
    return path


def _array(table: dict[str, Any], key: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    if key not in table:
        raise ConfigError("required key is missing", key=f"{where}.{key}")
    try:
        a = np.array(table[key], dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("must be an array of numbers", key=f"{where}.{key}") from None
    if a.size == 0:
        a = a.reshape(shape)
    if a.shape != shape:
        raise ConfigError(f"must have shape {shape}, found {a.shape}", key=f"{where}.{key}")
    if not np.all(np.isfinite(a)):
        raise ConfigError("must hold finite numbers only", key=f"{where}.{key}")
    return a


def _form(t: dict[str, Any]) -> FixedGainForm:
    unknown = set(t) - {*_FORM, "F_c", "F_d", "period", "saturation"}
    if unknown:
        raise ConfigError("unknown key", key=f"controller.{sorted(unknown)[0]}")
    rows = t.get("A_c", [])
    n = len(rows) if isinstance(rows, list) else -1  # the order is A_c's: a short C_c is C_c's fault
    arrays = dict(zip(_FORM, (_array(t, k, s, "controller") for k, s in
                              zip(_FORM, ((n, n), (n, 2), (n,), (2,), (n,))))))
    extra = {k: _array(t, k, s, "controller") for k, s in (("F_c", (n,)), ("F_d", (2,))) if k in t}
    form = FixedGainForm(**arrays, **extra, saturation=required_number(t, "saturation", "controller"),
                         period=required_number(t, "period", "controller"))
    form.check(where="controller")
    return form


def _monitor(t: dict[str, Any], *, order: int) -> InnovationMonitor:
    names = {f.name for f in fields(InnovationMonitor)}
    unknown = set(t) - names
    if unknown:
        raise ConfigError("unknown key", key=f"monitor.{sorted(unknown)[0]}")
    values: dict[str, Any] = {"H_c": _array(t, "H_c", (order,), "monitor"), "H_d": _array(t, "H_d", (2,), "monitor")}
    for k in ("variance", "weight", "false_alarm", "threshold"):
        values[k] = required_number(t, k, "monitor")
    for k in ("window", "reset_after", "estimator_order"):
        v = t.get(k)
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(f"must be an integer, found {v!r}", key=f"monitor.{k}")
        values[k] = v
    try:
        return InnovationMonitor(**values)
    except ConfigError as exc:
        raise exc.with_prefix("monitor") from None


def design_from_dict(data: dict[str, Any], *, require_plant: bool = True) -> DesignFile:
    """Validate a parsed design file; errors name the TOML key path.

    A file with a ``[controller]`` holds gains made for one plant, and its ``design.plant_hash``
    must say which (64 hex digits, :func:`plant_hash`): an empty or malformed one is refused
    unless ``require_plant`` is false (``--other-plant``), since nothing could then tell an
    edited or foreign design from the config's own. A ``tune`` file, ``[pi_notch]`` alone, has
    no such record: its gains are computed from the spec for the period it states.
    """
    unknown = set(data) - _TOP
    if unknown:
        raise ConfigError("unknown key", key=sorted(unknown)[0])
    for table in ("design", "controller", "monitor", "pi_notch"):
        if table in data and not isinstance(data[table], dict):
            raise ConfigError("must be a table", key=table)
    pi = pi_design_from_dict({"pi_notch": data["pi_notch"]}) if "pi_notch" in data else None
    if "controller" not in data:
        if pi is None:
            raise ConfigError("required table is missing", key="controller")
        return DesignFile(family="pi-notch", form=pi_notch_fixed_gain(pi), pi_spec=pi, made=data.get("tuning", {}),
                          from_spec=True)
    meta = data.get("design", {})
    unknown = set(meta) - _DESIGN_KEYS
    if unknown:
        raise ConfigError("unknown key", key=f"design.{sorted(unknown)[0]}")
    if meta.get("family") == "pi-notch" and pi is None:
        raise ConfigError("a pi-notch design file needs its [pi_notch] table", key="pi_notch")
    made = meta.get("made", {})
    if not isinstance(made, dict):
        raise ConfigError("must be a table", key="design.made")
    if made.get("sensors", "gyro") not in ("gyro", "gyro+base"):
        raise ConfigError(f"must be gyro or gyro+base, found {made['sensors']!r}", key="design.made.sensors")
    record = meta.get("plant_hash", "")
    if require_plant and not (isinstance(record, str) and SHA256.fullmatch(record)):
        raise ConfigError(
            f"must be the sha256 of the plant the design was made for (64 hex digits), found {record!r}: without it "
            "the design cannot be checked against this config's plant; remake it with 'gimbalstab design --out' (a "
            "command with --other-plant runs it as a test on purpose)", key="design.plant_hash")
    form = _form(data["controller"])
    monitor = _monitor(data["monitor"], order=form.order) if "monitor" in data else None
    return DesignFile(
        family=str(meta.get("family", "")), form=form, plant_hash=str(record),
        config_hash=str(meta.get("config_hash", "")), made=dict(made),
        margins=dict(meta.get("margins", {})), monitor=monitor, pi_spec=pi,
    )


def load_design(path: Path, *, option: str = "--design", require_plant: bool = True) -> DesignFile:
    """Read a design file; any fault in it is one ConfigError naming ``option`` and the key.

    Examples
    --------
    >>> from gimbalstab.config.designs import default_pi_design_path
    >>> d = load_design(default_pi_design_path())
    >>> d.family, d.form.period
    ('pi-notch', 0.0025)
    """
    try:
        return design_from_dict(read_toml(Path(path), what="design file"), require_plant=require_plant)
    except ConfigError as exc:
        raise ConfigError(str(exc), key=option) from None



def default_pi_design(scenario: Scenario) -> PINotchSpec:
    """The PI + notch a command runs when no design file names one: designed for ``scenario``.

    The shipped design (:func:`gimbalstab.config.designs.load_pi_design`) was tuned for the
    brassboard preset's plant, so it serves a config whose plant hash is the preset's (friction,
    noise and run settings may differ). For any other plant a PI + notch is tuned now, with the
    defaults of ``gimbalstab tune`` (a few seconds), and a warning says so.
    """
    from gimbalstab.tuning.search import tune_pi_notch  # numerics, on first use


    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the preset's own near-Nyquist warning is not this config's
        preset = load_scenario()
    if plant_hash(scenario) == plant_hash(preset):
        return load_pi_design(None)
    warnings.warn(
        "no PI + notch design given, and the shipped one is the brassboard's: tuning one for this config "
        "(`gimbalstab tune --out FILE` saves it for --design)",
        ConfigWarning,
        stacklevel=2,
    )
    return tune_pi_notch(scenario).spec
