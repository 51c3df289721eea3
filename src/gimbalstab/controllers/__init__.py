"""Runtime controllers: small objects with ``reset()`` and ``step(z, cmd) -> u``."""

from gimbalstab.controllers.base import Controller, NoControl
from gimbalstab.controllers.fixed_gain import (
    FAULT_INPUT,
    FAULT_OUTAGE,
    FAULT_STATE,
    FaultPolicy,
    FixedGainController,
    fixed_gain_form_of,
)
from gimbalstab.controllers.injection import InjectionController
from gimbalstab.controllers.lqg import PaperLQG
from gimbalstab.controllers.monitor import FAULT_INNOVATION, InnovationMonitor, MonitorState, lqg_innovation_monitor

__all__ = [
    "FAULT_INNOVATION",
    "FAULT_INPUT",
    "FAULT_OUTAGE",
    "FAULT_STATE",
    "Controller",
    "FaultPolicy",
    "FixedGainController",
    "InjectionController",
    "InnovationMonitor",
    "MonitorState",
    "NoControl",
    "PaperLQG",
    "fixed_gain_form_of",
    "lqg_innovation_monitor",
]
