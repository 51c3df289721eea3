"""Pure design functions: specs in, frozen results out."""

from gimbalstab.design.fixed_gain import FixedGainForm, lqg_fixed_gain
from gimbalstab.design.lqg import LQGDesign, design_lqg, design_scenario, discretize_model
from gimbalstab.design.riccati import solve_dare

__all__ = [
    "FixedGainForm",
    "LQGDesign",
    "design_lqg",
    "design_scenario",
    "discretize_model",
    "lqg_fixed_gain",
    "solve_dare",
]
