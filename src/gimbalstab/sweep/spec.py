"""The sweep spec as frozen dataclasses, validated on construction.

The config layer (:mod:`gimbalstab.config.sweep_spec`) reads the TOML file, checks its
structure and builds these; the sweep layer runs them. Value errors raise
:class:`~gimbalstab.errors.ConfigError` with the field name as key, and the config layer
puts the TOML table in front of it, as for :mod:`gimbalstab.params`.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Literal, Union

from gimbalstab.design import FixedGainForm
from gimbalstab.design.pi_notch import PINotchSpec, check_design_period
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario

#: Controllers a sweep can test. "pi-notch" runs the design named by the spec's ``pi_notch_design``
#: (default: the shipped tuned one); "none" is the uncontrolled gimbal (u = 0), the reference a
#: controlled run's rms is judged against.
CONTROLLERS = ("lqg", "pi-notch", "none")
MODES = ("nominal", "redesign")
#: Metrics a run can record, all computed after the scenario's discard time.
METRICS = (
    "los_rate_rms",  # rad/s
    "los_rate_peak",  # rad/s
    "gyro_output_rms",  # V
    "control_rms",  # V
    "saturation_fraction",  # fraction of samples at |u| = u_max
    "friction_estimate_rms_error",  # in-oz (NaN for controllers without an estimate)
    "friction_estimate_correlation",
)
#: Most runs per controller in one sweep (its results table has a row per run and controller).
MAX_RUNS = 10_000_000
DEFAULT_METRICS = ("los_rate_rms", "los_rate_peak", "control_rms", "saturation_fraction")
#: A stable run that saturates on more than this fraction of its samples is flagged as failed.
DEFAULT_MAX_SATURATION = 0.05


def _finite(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"must be a finite number, found {value!r}", key=name)


def _range(low: float, high: float) -> None:
    _finite("low", low)
    _finite("high", high)
    if not high > low:
        raise ConfigError(f"empty range: need low < high, found low = {low!r}, high = {high!r}", key="high")


@dataclass(frozen=True, kw_only=True)
class Uniform:
    """Uniform on [low, high), in the parameter's own unit."""

    low: float
    high: float
    kind: Literal["uniform"] = "uniform"

    def __post_init__(self) -> None:
        _range(self.low, self.high)


@dataclass(frozen=True, kw_only=True)
class Normal:
    """Gaussian with the given mean and standard deviation (> 0), untruncated."""

    mean: float
    std: float
    kind: Literal["normal"] = "normal"

    def __post_init__(self) -> None:
        _finite("mean", self.mean)
        _finite("std", self.std)
        if not self.std > 0:
            raise ConfigError(f"standard deviation must be > 0, found {self.std!r}", key="std")


@dataclass(frozen=True, kw_only=True)
class LogUniform:
    """log(value) uniform on [log(low), log(high)), with 0 < low < high."""

    low: float
    high: float
    kind: Literal["log-uniform"] = "log-uniform"

    def __post_init__(self) -> None:
        _range(self.low, self.high)
        if not self.low > 0:
            raise ConfigError(f"must be > 0 for a log-uniform distribution, found {self.low!r}", key="low")


@dataclass(frozen=True, kw_only=True)
class Tolerance:
    """Uniform within ± ``percent`` % of the nominal value."""

    percent: float  # %
    kind: Literal["tolerance"] = "tolerance"

    def __post_init__(self) -> None:
        _finite("percent", self.percent)
        if not self.percent > 0:
            raise ConfigError(f"must be > 0 %, found {self.percent!r}", key="percent")


def _values(values: tuple[float, ...]) -> tuple[float, ...]:
    if len(values) == 0:
        raise ConfigError("empty list: need at least one value", key="values")
    for i, v in enumerate(values):
        _finite(f"values[{i}]", v)
    return tuple(float(v) for v in values)


@dataclass(frozen=True, kw_only=True)
class Choice:
    """One of an explicit list of values, drawn with equal probability."""

    values: tuple[float, ...]
    kind: Literal["list"] = "list"

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _values(self.values))


@dataclass(frozen=True, kw_only=True)
class Grid:
    """An axis of a 1-D or 2-D map: every value is run, ``samples`` times each."""

    values: tuple[float, ...]
    kind: Literal["grid"] = "grid"

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _values(self.values))


Distribution = Union[Uniform, Normal, LogUniform, Tolerance, Choice, Grid]


@dataclass(frozen=True, kw_only=True)
class Parameter:
    """One swept parameter, named by its scenario key path (``"gimbal.inertia"``)."""

    key: str
    nominal: float  # the base scenario's value, in the parameter's unit
    distribution: Distribution


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """Everything that defines a sweep's results.

    Attributes
    ----------
    base
        The nominal scenario: designs are made on it in mode "nominal", and every run
        starts from it with the swept parameters replaced.
    parameters
        The swept parameters, sorted by key path (draws are made in this order).
    samples
        Runs per grid point (the number of runs when nothing is gridded).
    controllers
        Names from :data:`CONTROLLERS`.
    mode
        "nominal": design on ``base``, test on the sampled plant. "redesign": design on
        each sampled plant.
    metrics
        Names from :data:`METRICS`.
    duration
        Simulated time of each run, s.
    seed
        Entropy of the root ``SeedSequence``; None draws fresh entropy, which the
        output manifest then records so the sweep can resume.
    pi_notch
        The tuned PI + notch design that "pi-notch" runs (required when it is listed).
        It is a fixed design, so it is tested as it is on every sampled plant.
    lqg_form
        A fixed LQG (a design file's fixed-gain form) that "lqg" runs instead of the paper's
        LQG designed on the nominal plant; mode "nominal" only.
    max_saturation_fraction
        A stable run that saturates on more than this fraction of its samples (0 to 1) is
        flagged as failed in the summary. It judges results and does not change them, so
        it is not part of the spec's hash.
    """

    base: Scenario
    parameters: tuple[Parameter, ...]
    samples: int
    controllers: tuple[str, ...] = ("lqg",)
    mode: Literal["nominal", "redesign"] = "nominal"
    metrics: tuple[str, ...] = DEFAULT_METRICS
    duration: float  # s
    seed: int | None = field(default=None)
    pi_notch: PINotchSpec | None = None
    lqg_form: FixedGainForm | None = None
    max_saturation_fraction: float = DEFAULT_MAX_SATURATION

    def __post_init__(self) -> None:
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise ConfigError(f"must be an integer >= 1, found {self.samples!r}", key="samples")
        if self.samples > MAX_RUNS:
            raise ConfigError(
                f"must be at most {MAX_RUNS:,} runs per controller (their parameters alone would take about "
                f"{self.samples * 8 * max(len(self.parameters), 1) / 2**30:.3g} GiB before the first run), "
                f"found {self.samples:,}; split the sweep",
                key="samples",
            )
        if self.n_runs > MAX_RUNS:
            raise ConfigError(
                f"times the grid's {math.prod(self.grid_shape):,} points gives {self.n_runs:,} runs per controller; at "
                f"most {MAX_RUNS:,}: split the sweep or use fewer grid points", key="samples")
        keys = [p.key for p in self.parameters]
        if len(set(keys)) != len(keys):
            raise ConfigError(f"a parameter is listed twice: {keys}", key="parameters")
        object.__setattr__(self, "parameters", tuple(sorted(self.parameters, key=lambda p: p.key)))
        if len(self.grid) > 2:
            raise ConfigError(
                f"at most two grid parameters (1-D and 2-D maps), found {len(self.grid)}", key="parameters"
            )
        _members("controllers", self.controllers, CONTROLLERS)
        _members("metrics", self.metrics, METRICS)
        if self.mode not in MODES:
            raise ConfigError(f"must be one of {', '.join(MODES)}, found {self.mode!r}", key="mode")
        if "pi-notch" in self.controllers:
            if self.pi_notch is None:
                raise ConfigError("controller 'pi-notch' needs a PI + notch design", key="pi_notch_design")
            if self.mode == "redesign":
                raise ConfigError(
                    "mode 'redesign' re-designs each controller on each sampled plant, but the PI + notch is a "
                    "fixed tuned design (gimbalstab tune); use mode = 'nominal'",
                    key="mode",
                )
            check_design_period(self.pi_notch, self.base.sampling.period, key="pi_notch_design")
        if self.lqg_form is not None:
            if "lqg" not in self.controllers:
                raise ConfigError("holds an LQG, but 'lqg' is not among the controllers", key="design")
            if self.mode == "redesign":
                raise ConfigError("a design file is a fixed design; mode 'redesign' re-designs the LQG on each plant: "
                                  "use mode = 'nominal'", key="mode")
            if abs(self.lqg_form.period - self.base.sampling.period) > 1e-12 * self.base.sampling.period:
                raise ConfigError(f"the design's period {self.lqg_form.period:g} s differs from sampling.period = "
                                  f"{self.base.sampling.period:g} s", key="design")
        _finite("duration", self.duration)
        discard = self.base.simulation.discard
        if not self.duration > discard:
            raise ConfigError(
                f"must be longer than simulation.discard = {discard} s, found {self.duration}", key="duration"
            )
        with warnings.catch_warnings():  # the base scenario has said its warnings already
            warnings.simplefilter("ignore", ConfigWarning)
            try:  # each run is the base scenario at this duration: the same limits
                dataclasses.replace(self.base, simulation=dataclasses.replace(self.base.simulation, duration=self.duration))
            except ConfigError as exc:
                raise ConfigError(exc.message, key="duration") from None
        _finite("max_saturation_fraction", self.max_saturation_fraction)
        if not 0.0 <= self.max_saturation_fraction <= 1.0:
            raise ConfigError(f"must be a fraction in [0, 1], found {self.max_saturation_fraction!r}",
                              key="max_saturation_fraction")
        if self.seed is not None and (isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0):
            raise ConfigError(f"must be an integer >= 0, found {self.seed!r}", key="seed")

    @property
    def grid(self) -> tuple[Parameter, ...]:
        """The gridded parameters, in key order."""
        return tuple(p for p in self.parameters if isinstance(p.distribution, Grid))

    @property
    def random(self) -> tuple[Parameter, ...]:
        """The randomly drawn parameters, in key order."""
        return tuple(p for p in self.parameters if not isinstance(p.distribution, Grid))

    @property
    def grid_shape(self) -> tuple[int, ...]:
        """Points along each grid axis; () without a grid."""
        return tuple(len(p.distribution.values) for p in self.grid if isinstance(p.distribution, Grid))

    @property
    def n_runs(self) -> int:
        """Runs per controller: samples times the number of grid points."""
        return self.samples * math.prod(self.grid_shape)


def _members(name: str, values: tuple[str, ...], allowed: tuple[str, ...]) -> None:
    if len(values) == 0:
        raise ConfigError(f"empty list: need at least one of {', '.join(allowed)}", key=name)
    for v in values:
        if v not in allowed:
            raise ConfigError(f"unknown name {v!r}; expected one of {', '.join(allowed)}", key=name)
    if len(set(values)) != len(values):
        raise ConfigError(f"a name is listed twice: {list(values)}", key=name)


def example_path(name: str = "tolerance") -> Path:
    """Path of a sweep spec shipped in the package (``"tolerance"``: ±10 % on J, w_r, zeta_r, alpha, T_o)."""
    path = Path(str(resources.files("gimbalstab.sweep") / "examples" / f"{name}.toml"))
    if not path.exists():
        raise ConfigError(f"no example sweep spec named {name!r}")
    return path
