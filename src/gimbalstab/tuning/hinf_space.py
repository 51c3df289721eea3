"""The H-infinity family as a search space: a box of mixed-sensitivity weights, and its objective.

A point is a tuple of coordinates, log w for each weight of
:class:`~gimbalstab.design.hinf.HinfWeights`, log(1 + w) for the disturbance weight (which
may be 0). The synthesis runs on the sampled plant at the scenario's delay, the
plant the margins are checked on (:func:`gimbalstab.analysis.margins.fixed_gain_loop`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gimbalstab.analysis.margins import continuous_plant_model, delayed_plant_model
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.design.hinf import HinfDesign, HinfWeights, design_hinf, design_hinf_or_explain
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.model.lti import DiscreteSS
from gimbalstab.params import Scenario
from gimbalstab.tuning.multistart import Point
from gimbalstab.tuning.objective import DesignObjective, WeightBox


@dataclass(frozen=True, kw_only=True)
class HinfSearchBox(WeightBox):
    """The range of each H-infinity weight that the trade-off searches, (low, high); low == high holds it fixed.

    The fields are those of :class:`~gimbalstab.design.hinf.HinfWeights`, with its units. A
    point outside the box (where a local search steps) stands for its nearest point in it.
    """

    LOG1P: ClassVar[frozenset[str]] = frozenset({"disturbance_weight"})  # may be 0

    sensitivity_bandwidth_hz: tuple[float, float] = (3.0, 60.0)  # Hz
    sensitivity_low_gain: tuple[float, float] = (1e-3, 1e-3)  # dimensionless
    sensitivity_peak: tuple[float, float] = (1.2, 4.0)  # dimensionless
    control_weight: tuple[float, float] = (1e-3, 3.0)  # 1/V
    disturbance_weight: tuple[float, float] = (0.1, 300.0)  # V

    def __post_init__(self) -> None:
        self.check_ranges()
        for end in (0, 1):  # each end is a valid set of weights (M >= 1)
            HinfWeights(**{n: getattr(self, n)[end] for n in self.names})

    def weights(self, x: Point) -> dict[str, float]:
        """The weights at coordinates ``x``, each held to its range."""
        return {n: min(max(w, getattr(self, n)[0]), getattr(self, n)[1]) for n, w in super().weights(x).items()}


def sampled_design_plant(scenario: Scenario) -> DiscreteSS:
    """The sampled plant from u (V) to z (V) at the scenario's delay, as the margins see it."""
    s = scenario
    return delayed_plant_model(continuous_plant_model(s), period=s.sampling.period, delay=s.loop_delay)


def hinf_design(scenario: Scenario, weights: dict[str, float], *, explain: bool = False,
                plant: DiscreteSS | None = None) -> HinfDesign:
    """The H-infinity design for the scenario's plant and delay; with ``explain``, a failure names the weight to relax."""
    p = sampled_design_plant(scenario) if plant is None else plant
    make = design_hinf_or_explain if explain else design_hinf
    return make(p, HinfWeights(**weights), saturation=scenario.actuator.saturation)


class HinfObjective(DesignObjective):
    """Training LOS-rate rms of the H-infinity design at a point, inf where it misses the demand."""

    def __init__(self, scenario: Scenario, box: HinfSearchBox, *, training_seed: int, duration: float,
                 gain_span_db: float) -> None:
        plant = sampled_design_plant(scenario)

        def form(w: dict[str, float]) -> FixedGainForm:
            try:
                return hinf_design(scenario, w, plant=plant).form()
            except ConfigError as e:  # e.g. a bandwidth at or above Nyquist: no design there
                raise DesignError(str(e)) from None

        super().__init__(scenario, box, form, training_seed=training_seed, duration=duration, gain_span_db=gain_span_db)
