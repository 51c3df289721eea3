"""The sampled-data closed loop."""

from gimbalstab.sim.loop import Command, simulate
from gimbalstab.sim.plant import SampledPlant, sampled_plant
from gimbalstab.sim.results import SimResult

__all__ = ["Command", "SampledPlant", "SimResult", "sampled_plant", "simulate"]
