"""The LQG family as a search space: a box of weights, and its objective with one cache for every demand.

A point is a tuple of coordinates: log R_u, log Q, log(1 + q) and log(1 + w_m), so that the
LTR weight q and the mode weight w_m may be 0 (off). The measurement noise R stays the
scenario's: the Kalman gain depends on Q and q only through Q/R and q/R, so with both free
a free R would add no design (``tests/tuning/test_lqg_space.py`` checks it).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import ClassVar

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.params import Scenario
from gimbalstab.tuning.lqg import LQGTuningSpec, design_with_weights
from gimbalstab.tuning.multistart import Point
from gimbalstab.tuning.objective import DesignObjective, Screened, WeightBox

__all__ = ["LQGObjective", "LQGSearchBox", "Screened"]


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
    """

    LOG1P: ClassVar[frozenset[str]] = frozenset({"input_noise_psd", "mode_weight"})  # may be 0

    control_weight: tuple[float, float] = (1e-8, 3e-4)  # (rad/s)^2/V^2
    process_noise_psd: tuple[float, float] = (10.0, 1000.0)  # (in-oz)^2/s
    input_noise_psd: tuple[float, float] = (0.0, 1000.0)  # (in-oz)^2/Hz
    mode_weight: tuple[float, float] = (0.0, 100.0)  # dimensionless

    def __post_init__(self) -> None:
        self.check_ranges()

    def grid_starts(self, tuning: LQGTuningSpec) -> list[Point]:
        """The points of the LQG tuner's weight grid that lie in the box, at the box's least mode weight.

        The grid's corners (q = 0, the least Q) are where a Sobol set puts few points and where
        strict margin demands put their best designs.
        """
        out = []
        for ru, q, ltr in itertools.product(tuning.control_weight_grid, tuning.process_noise_grid, tuning.input_noise_grid):
            w = {"control_weight": ru, "process_noise_psd": q, "input_noise_psd": ltr, "mode_weight": self.mode_weight[0]}
            if all(getattr(self, n)[0] <= w[n] <= getattr(self, n)[1] for n in self.names):
                out.append(self.coordinates(w))
        return out


def lqg_form(scenario: Scenario, w: dict[str, float]) -> FixedGainForm:
    """The delay-aware LQG with the box's weights ``w``, in fixed-gain form."""
    return design_with_weights(scenario, control_weight=w["control_weight"], process_noise=w["process_noise_psd"],
                               input_noise=w["input_noise_psd"], mode_weight=w["mode_weight"]).controller()


class LQGObjective(DesignObjective):
    """Training LOS-rate rms of the LQG at a point, inf where it misses the demand (:class:`DesignObjective`)."""

    def __init__(self, scenario: Scenario, box: LQGSearchBox, *, training_seed: int, duration: float,
                 gain_span_db: float) -> None:
        super().__init__(scenario, box, lambda w: lqg_form(scenario, w), training_seed=training_seed,
                         duration=duration, gain_span_db=gain_span_db)
