"""From a measured gimbal to a plant config: the excitation, the experiment, the FRF and the fit."""

from gimbalstab.ident.excitation import SIGNALS, Excitation, ExcitationSpec, design_excitation
from gimbalstab.ident.experiment import ExperimentLog, run_experiment
from gimbalstab.ident.fit import FitResult, fit_percent, fit_structure
from gimbalstab.ident.frf import FRFEstimate, estimate_frf
from gimbalstab.ident.identify import Identification, frf_of_log, identify, plant_toml
from gimbalstab.ident.logfile import load_frf, load_log
from gimbalstab.ident.model import PlantStructure
from gimbalstab.ident.validate import ModelComparison, Validation, closed_loop_bias, linear_truth, validate

__all__ = [
    "SIGNALS", "Excitation", "ExcitationSpec", "ExperimentLog", "FRFEstimate", "FitResult", "Identification",
    "ModelComparison", "PlantStructure", "Validation", "closed_loop_bias", "design_excitation", "estimate_frf",
    "fit_percent", "fit_structure", "frf_of_log", "identify", "linear_truth", "load_frf", "load_log", "plant_toml",
    "run_experiment", "validate",
]
