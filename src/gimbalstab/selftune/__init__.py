"""The self-tuning LQG: a gain schedule over a mode's frequency, an online estimate, a supervisor (docs/selftune.md)."""

from gimbalstab.selftune.build import SelfTuneDesign, design_selftune, fallback_design
from gimbalstab.selftune.controller import SelfTuneTrace, SelfTuningLQG
from gimbalstab.selftune.drift import DriftProfile, OracleLQG, TruthSchedule, truth_schedule
from gimbalstab.selftune.estimator import ModeFrequencyEstimator
from gimbalstab.selftune.schedule import GainSchedule, design_schedule, with_mode_frequency
from gimbalstab.selftune.spec import FallbackSpec, SelfTuneSpec, SupervisorSpec
from gimbalstab.selftune.supervisor import Supervisor, Switch

__all__ = [
    "DriftProfile", "FallbackSpec", "GainSchedule", "ModeFrequencyEstimator", "OracleLQG", "SelfTuneDesign",
    "SelfTuneSpec", "SelfTuneTrace", "SelfTuningLQG", "Supervisor", "SupervisorSpec", "Switch", "TruthSchedule",
    "design_schedule", "design_selftune", "fallback_design", "truth_schedule", "with_mode_frequency",
]
