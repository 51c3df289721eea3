"""Plant pieces as physical blocks, friction laws, and base-motion and sensor-noise generators."""

from gimbalstab.model.lti import ContinuousSS, DiscreteSS, zoh
from gimbalstab.model.plant import GimbalModel, StateMap, build_model

__all__ = ["ContinuousSS", "DiscreteSS", "GimbalModel", "StateMap", "build_model", "zoh"]
