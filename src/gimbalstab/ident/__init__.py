"""From a measured gimbal to a plant config: the excitation, the experiment, the FRF and the fit."""

from gimbalstab.ident.excitation import SIGNALS, Excitation, ExcitationSpec, design_excitation
from gimbalstab.ident.experiment import ExperimentLog, run_experiment

__all__ = ["SIGNALS", "Excitation", "ExcitationSpec", "ExperimentLog", "design_excitation", "run_experiment"]
