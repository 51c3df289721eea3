"""A truth plant that drifts during a run: a ramp or a step of one plant parameter.

The simulator's reference loop advances sample k with the substep matrices of
``truth_at(k)`` (:func:`gimbalstab.sim.simulate`). :class:`TruthSchedule` precomputes the
truth plants with :func:`gimbalstab.sim.sampled_plant` on a grid of the parameter (a ramp's
``levels`` values from its start to its end value, or a step's two values) and maps each
sample to the grid value nearest to the profile at t_k. Its memory is ``levels`` plants and
one index per sample. The oracle LQG swaps, at the same samples, to the LQG designed at
that grid value (docs/selftune.md).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gimbalstab.controllers.lqg import PaperLQG
from gimbalstab.design.lqg import LQGDesign, design_scenario
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario, mode_key, with_values
from gimbalstab.sim import SampledPlant, sampled_plant

Array = np.ndarray

INERTIA = "gimbal.inertia"
#: The most plants one profile may precompute.
MAX_LEVELS = 1000


def mode_of(parameter: str) -> int | None:
    """The mode index of ``gimbal.modes[i].frequency_hz``, or None for another parameter."""
    hit = mode_key(parameter)
    return hit[0] if hit is not None and hit[1] == "frequency_hz" else None


def parameter_value(scenario: Scenario, parameter: str) -> float:
    """The scenario's value of a drift parameter (``gimbal.inertia`` or ``gimbal.modes[i].frequency_hz``).

    Raises
    ------
    ConfigError
        Naming ``parameter`` for an unknown parameter or a mode the gimbal does not have.
    """
    if parameter == INERTIA:
        return float(scenario.gimbal.inertia)
    mode = mode_of(parameter)
    if mode is None:
        raise ConfigError(f"must be {INERTIA!r} or 'gimbal.modes[i].frequency_hz', found {parameter!r}",
                          key="parameter")
    if mode >= len(scenario.gimbal.modes):
        raise ConfigError(f"the gimbal has {len(scenario.gimbal.modes)} modes, found {parameter!r}", key="parameter")
    return float(scenario.gimbal.modes[mode].frequency_hz)


def with_parameter(scenario: Scenario, parameter: str, value: float) -> Scenario:
    """The scenario with the drift parameter at ``value``, everything else as it was."""
    parameter_value(scenario, parameter)  # refuses an unknown parameter
    with warnings.catch_warnings():  # a mode near Nyquist over the drift's range is expected
        warnings.simplefilter("ignore", ConfigWarning)
        return with_values(scenario, {parameter: float(value)})


@dataclass(frozen=True, kw_only=True)
class DriftProfile:
    """One drift scenario: the parameter goes from ``start_value`` to ``end_value``.

    Attributes
    ----------
    name
        Its label in the table.
    kind
        ``"ramp"``: linear from ``start`` to ``end`` (s); ``"step"``: at ``start``.
    parameter
        ``gimbal.inertia`` or ``gimbal.modes[i].frequency_hz``.
    start, end
        s; ``end`` only for a ramp (> ``start``).
    start_value, end_value
        The parameter before and after (config keys ``from`` and ``to``); ``start_value``
        None means the scenario's value.
    run_time
        Simulated time per run, s.
    levels
        A ramp's precomputed plants, evenly spaced from ``from`` to ``to`` (>= 2).
    """

    name: str
    kind: Literal["ramp", "step"]
    parameter: str
    start: float  # s
    end_value: float
    run_time: float  # s
    end: float | None = None  # s
    start_value: float | None = None
    levels: int = 101

    def __post_init__(self) -> None:
        def finite(x: object) -> bool:
            return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

        if self.kind not in ("ramp", "step"):
            raise ConfigError(f"must be 'ramp' or 'step', found {self.kind!r}", key="kind")
        if not (finite(self.start) and self.start >= 0):
            raise ConfigError(f"must be a finite number >= 0 s, found {self.start!r}", key="start")
        if self.kind == "ramp" and (self.end is None or not (finite(self.end) and self.end > self.start)):
            raise ConfigError(f"a ramp needs an end after start = {self.start} s, found {self.end!r}", key="end")
        if self.kind == "step" and self.end is not None:
            raise ConfigError(f"a step has no end, found {self.end!r}", key="end")
        for key, v in (("to", self.end_value), ("from", self.start_value)):
            if v is not None and not (finite(v) and v > 0):
                raise ConfigError(f"must be a finite number > 0, found {v!r}", key=key)
        if not (finite(self.run_time) and self.run_time > self.start):
            raise ConfigError(f"must be a finite number > start = {self.start} s, found {self.run_time!r}",
                              key="run_time")
        if not (isinstance(self.levels, int) and 2 <= self.levels <= MAX_LEVELS):
            raise ConfigError(f"must be an integer in [2, {MAX_LEVELS}], found {self.levels!r}", key="levels")

    def values(self, scenario: Scenario) -> tuple[float, float]:
        """(from, to) with the scenario's value for an unset ``from``."""
        v0 = parameter_value(scenario, self.parameter) if self.start_value is None else self.start_value
        return v0, self.end_value

    def at(self, time: Array, scenario: Scenario) -> Array:
        """The exact profile at ``time`` (s)."""
        v0, v1 = self.values(scenario)
        if self.kind == "step":
            return np.where(time >= self.start, v1, v0)
        if self.end is None:  # a ramp is built with its end (DriftProfile checks it)
            raise ConfigError("a ramp needs its end time", key="end")
        frac = np.clip((time - self.start) / (self.end - self.start), 0.0, 1.0)
        return v0 + (v1 - v0) * frac


@dataclass(frozen=True)
class TruthSchedule:
    """The truth plant at every sample: precomputed plants and one index per sample.

    Attributes
    ----------
    values
        The parameter at each precomputed plant.
    plants
        ``sampled_plant`` of the scenario with the parameter at each value.
    index
        Shape (N,): sample k advances with ``plants[index[k]]``.
    """

    values: Array
    plants: tuple[SampledPlant, ...]
    index: Array

    def __call__(self, k: int) -> SampledPlant:
        """The truth plant of sample k; past the schedule's end, its last plant."""
        return self.plants[self.index[min(k, len(self.index) - 1)]]

    @property
    def truth(self) -> Array:
        """The parameter the truth has at each sample."""
        return self.values[self.index]

    def switch_samples(self) -> Array:
        """The samples k at which the truth differs from sample k - 1."""
        return np.flatnonzero(np.diff(self.index)) + 1


def truth_schedule(scenario: Scenario, profile: DriftProfile, *, duration: float) -> TruthSchedule:
    """Precompute the profile's truth plants for a run of ``duration`` s (see the module)."""
    T = scenario.sampling.period
    N = int(round(duration / T))
    v0, v1 = profile.values(scenario)
    values = np.array([v0, v1]) if profile.kind == "step" else np.linspace(v0, v1, profile.levels)
    exact = profile.at(np.arange(N) * T, scenario)
    index = np.abs(exact[:, None] - values[None, :]).argmin(axis=1) if v1 != v0 else np.zeros(N, dtype=int)
    plants = tuple(sampled_plant(with_parameter(scenario, profile.parameter, v)) for v in values)
    return TruthSchedule(values=values, plants=plants, index=index)


class OracleLQG(PaperLQG):
    """The paper's LQG designed at the truth of every sample: it swaps designs where the truth switches.

    Its state estimate carries over a swap (every design has the same states).
    """

    def __init__(self, designs: tuple[LQGDesign, ...], schedule: TruthSchedule) -> None:
        self.designs, self.schedule = designs, schedule
        super().__init__(designs[schedule.index[0]])

    @classmethod
    def at_truth(cls, scenario: Scenario, profile: DriftProfile, schedule: TruthSchedule) -> OracleLQG:
        return cls(tuple(design_scenario(with_parameter(scenario, profile.parameter, v)) for v in schedule.values),
                   schedule)

    def reset(self) -> None:
        super().reset()
        self.k = 0

    def step(self, z: float, cmd: float) -> float:
        self.design = self.designs[self.schedule.index[min(self.k, len(self.schedule.index) - 1)]]
        self.k += 1
        return super().step(z, cmd)
