"""The LQG family as a search space: a box of weights, and its objective with one cache for every demand.

A point is a tuple of coordinates: log R_u, log Q, log(1 + q), log(1 + w_m) and log(1 + r_f),
so that the LTR weight q, the mode weight w_m and the friction model's decay rate r_f may be
0 (off; r_f = 0 is the paper's random walk). The measurement noise R stays the
scenario's: the Kalman gain depends on Q and q only through Q/R and q/R, so with both free
a free R would add no design (``tests/tuning/test_lqg_space.py`` checks it).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.design.lqg import LQGDesign
from gimbalstab.params import Scenario
from gimbalstab.tuning.lqg import LQGTuningSpec, design_with_weights
from gimbalstab.tuning.multistart import Point
from gimbalstab.tuning.objective import DesignObjective, Screened, WeightBox

__all__ = ["LQGObjective", "LQGSearchBox", "Screened", "lqg_design"]


@dataclass(frozen=True, kw_only=True)
class LQGSearchBox(WeightBox):
    """The range of each LQG weight that the trade-off searches, (low, high); low == high holds it fixed.

    Attributes
    ----------
    control_weight
        R_u, (rad/s)^2/V^2.
    process_noise_psd
        Q of the friction random walk, (in-oz)^2/s.
    input_noise_psd
        LTR input-torque noise PSD q, (in-oz)^2/Hz (0: no LTR).
    mode_weight
        w_m, the LQR weight on the modes' rate (0: the paper's cost).
    friction_rate
        r_f = 1 / tau, 1/s: the Kalman filter models the friction as dT_f/dt = -r_f T_f + w
        (0: the paper's random walk; the scenario's estimator.friction_time_constant is replaced).
    """

    LOG1P: ClassVar[frozenset[str]] = frozenset({"input_noise_psd", "mode_weight", "friction_rate"})  # may be 0

    control_weight: tuple[float, float] = (1e-8, 3e-4)  # (rad/s)^2/V^2
    process_noise_psd: tuple[float, float] = (10.0, 1000.0)  # (in-oz)^2/s
    input_noise_psd: tuple[float, float] = (0.0, 1000.0)  # (in-oz)^2/Hz
    mode_weight: tuple[float, float] = (0.0, 100.0)  # dimensionless
    friction_rate: tuple[float, float] = (0.0, 100.0)  # 1/s

    def __post_init__(self) -> None:
        self.check_ranges()

    def grid_starts(self, tuning: LQGTuningSpec) -> list[Point]:
        """The points of the LQG tuner's weight grid that lie in the box, at the box's least mode weight and friction rate.

        The grid's corners (q = 0, the least Q) are where a Sobol set puts few points and where
        strict margin demands put their best designs.
        """
        out = []
        for ru, q, ltr in itertools.product(tuning.control_weight_grid, tuning.process_noise_grid, tuning.input_noise_grid):
            w = {"control_weight": ru, "process_noise_psd": q, "input_noise_psd": ltr, "mode_weight": self.mode_weight[0],
                 "friction_rate": self.friction_rate[0]}
            if all(getattr(self, n)[0] <= w[n] <= getattr(self, n)[1] for n in self.names):
                out.append(self.coordinates(w))
        return out


def lqg_design(scenario: Scenario, w: Mapping[str, float]) -> LQGDesign:
    """The delay-aware LQG with the box's weights ``w`` (other keys are ignored; no ``friction_rate``: the scenario's)."""
    return design_with_weights(scenario, control_weight=w["control_weight"], process_noise=w["process_noise_psd"],
                               input_noise=w["input_noise_psd"], mode_weight=w["mode_weight"],
                               friction_rate=w.get("friction_rate"))


def lqg_form(scenario: Scenario, w: dict[str, float]) -> FixedGainForm:
    """The delay-aware LQG with the box's weights ``w``, in fixed-gain form."""
    return lqg_design(scenario, w).controller()


class LQGObjective(DesignObjective):
    """Training LOS-rate rms of the LQG at a point, inf where it misses the demand (:class:`DesignObjective`)."""

    def __init__(self, scenario: Scenario, box: LQGSearchBox, *, training_seed: int, duration: float,
                 gain_span_db: float) -> None:
        super().__init__(scenario, box, lambda w: lqg_form(scenario, w), training_seed=training_seed,
                         duration=duration, gain_span_db=gain_span_db)
