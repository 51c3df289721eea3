"""Simulated LOS-rate rms of a fixed-gain controller on one or many seeds."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gimbalstab.analysis.margins import MarginDemand
from gimbalstab.analysis.metrics import run_metrics
from gimbalstab.controllers import FixedGainController
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.sim import SampledPlant, sampled_plant, simulate

@dataclass(frozen=True, kw_only=True)
class MarginLimits:
    """The margins a tuner's designs must hold, checked on construction.

    Attributes
    ----------
    min_gain_margin_db
        Both gain margins at least this, dB: upper >= it and lower <= -it.
    min_phase_margin_deg
        Smallest |phase margin| over all gain crossovers, deg.
    """

    min_gain_margin_db: float = 6.0  # dB
    min_phase_margin_deg: float = 40.0  # deg

    def __post_init__(self) -> None:
        _ = self.demand  # constructing it checks the margins demanded

    @property
    def demand(self) -> MarginDemand:
        """The margins demanded."""
        return MarginDemand(gain_margin_db=self.min_gain_margin_db, phase_margin_deg=self.min_phase_margin_deg)


#: Test seeds of the evaluation: distinct from the brassboard's training seed (1).
DEFAULT_TEST_SEEDS: tuple[int, ...] = (101, 102, 103, 104, 105, 106, 107, 108)


def los_rate_rms(
    form: FixedGainForm, *, scenario: Scenario, plant: SampledPlant, seed: int, duration: float
) -> float:
    """LOS-rate rms (rad/s) of one run; ``inf`` if the loop diverges.

    Statistics skip ``scenario.simulation.discard`` seconds, as everywhere else.
    """
    if not duration > scenario.simulation.discard:
        raise ConfigError(
            f"must be longer than simulation.discard = {scenario.simulation.discard} s, found {duration}",
            key="duration",
        )
    result = simulate(plant, FixedGainController(form), duration=duration, rng=np.random.default_rng(seed))
    if result.diverged_at is not None:
        return float("inf")
    m = run_metrics(result, discard=scenario.simulation.discard, saturation=scenario.actuator.saturation)
    return m.los_rate_rms


@dataclass(frozen=True)
class SeedEvaluation:
    """LOS-rate rms over seeds.

    Attributes
    ----------
    seeds
        The seeds run.
    rms
        LOS-rate rms per seed, rad/s, shape (len(seeds),).
    duration
        Simulated time per run, s.
    """

    seeds: tuple[int, ...]
    rms: np.ndarray
    duration: float

    @property
    def mean(self) -> float:
        """Mean rms over seeds, rad/s."""
        return float(np.mean(self.rms))

    @property
    def std(self) -> float:
        """Sample standard deviation of the rms over seeds, rad/s (0 for one seed)."""
        return float(np.std(self.rms, ddof=1)) if len(self.rms) > 1 else 0.0

    def to_dict(self) -> dict[str, object]:
        return {
            "seeds": list(self.seeds),
            "los_rate_rms": [float(x) for x in self.rms],
            "mean": self.mean,
            "std": self.std,
            "min": float(np.min(self.rms)),
            "max": float(np.max(self.rms)),
            "duration": self.duration,
        }


def evaluate_seeds(
    form: FixedGainForm,
    *,
    scenario: Scenario,
    seeds: Sequence[int] = DEFAULT_TEST_SEEDS,
    duration: float | None = None,
    training_seed: int | None = None,
) -> SeedEvaluation:
    """Run ``form`` on every seed and collect the LOS-rate rms.

    Parameters
    ----------
    form
        The controller.
    scenario
        Plant and conventions; its ``simulation.duration`` is the default run length.
    seeds
        Test seeds.
    duration
        Simulated time per run, s.
    training_seed
        If given, a :class:`ConfigError` is raised when it is among ``seeds``: test seeds must
        be distinct from the seed the design was tuned on.
    """
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ConfigError("need at least one test seed", key="seeds")
    if training_seed is not None and training_seed in seeds:
        raise ConfigError(f"test seeds must differ from the training seed {training_seed}", key="seeds")
    T = scenario.simulation.duration if duration is None else duration
    plant = sampled_plant(scenario)
    rms = np.array([los_rate_rms(form, scenario=scenario, plant=plant, seed=s, duration=T) for s in seeds])
    return SeedEvaluation(seeds=seeds, rms=rms, duration=float(T))
