"""Pure design functions: specs in, frozen results out."""

from gimbalstab.design.fixed_gain import FixedGainForm, lqg_fixed_gain
from gimbalstab.design.hinf import HinfDesign, HinfWeights, design_hinf
from gimbalstab.design.pi_notch import Notch, PINotchSpec, notch_coefficients, pi_notch_fixed_gain
from gimbalstab.design.lqg import LQGDesign, design_lqg, design_scenario, discretize_model
from gimbalstab.design.riccati import solve_dare

__all__ = [
    "FixedGainForm",
    "HinfDesign",
    "HinfWeights",
    "LQGDesign",
    "Notch",
    "PINotchSpec",
    "design_hinf",
    "design_lqg",
    "design_scenario",
    "discretize_model",
    "notch_coefficients",
    "pi_notch_fixed_gain",
    "lqg_fixed_gain",
    "solve_dare",
]
