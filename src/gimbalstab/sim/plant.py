"""The truth plant as the simulator advances it: exact ZOH substeps plus the disturbances."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.model.basemotion import ShapedBaseMotion
from gimbalstab.model.friction import SmoothedCoulomb
from gimbalstab.model.lti import zoh
from gimbalstab.model.noise import WhiteGyroNoise
from gimbalstab.model.plant import build_model
from gimbalstab.errors import SimulationError
from gimbalstab.params import Scenario

Array = np.ndarray


@dataclass(frozen=True)
class SampledPlant:
    """Everything the loop needs to advance the gimbal between controller samples.

    Attributes
    ----------
    Phi, Gamma
        ZOH of the 5-state truth plant over one substep: x' = Phi x + Gamma (K_c K_T u - T_f).
    torque_gain
        K_c K_T, in-oz/V.
    error_gain, scale_factor
        z = error_gain (cmd - scale_factor x4) + v.
    period, substeps
        Controller sample period T (s) and plant substeps per sample.
    friction
        The friction law, or None for a frictionless plant.
    base_motion, gyro_noise
        Disturbance generators, or None to switch them off.
    """

    Phi: Array
    Gamma: Array
    torque_gain: float
    error_gain: float
    scale_factor: float
    period: float
    substeps: int
    friction: SmoothedCoulomb | None
    base_motion: ShapedBaseMotion | None
    gyro_noise: WhiteGyroNoise | None


def sampled_plant(
    scenario: Scenario, *, friction: bool = True, base_motion: bool = True, gyro_noise: bool = True
) -> SampledPlant:
    """The scenario's truth plant at its substep length, with the chosen disturbances on.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> sampled_plant(load_scenario()).Phi.shape
    (5, 5)
    """
    model = build_model(
        gimbal=scenario.gimbal, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator
    )
    T, n = scenario.sampling.period, scenario.sampling.substeps
    if scenario.sampling.delay != 0.0:  # until the loop applies u_k at t_k + delta (issue 6)
        raise SimulationError(
            f"sampling.delay = {scenario.sampling.delay} s: the simulator does not apply a computation delay yet"
        )
    h = T / n
    d = zoh(model.truth, h)
    return SampledPlant(
        Phi=d.A.copy(),
        Gamma=d.B[:, 0].copy(),
        torque_gain=model.torque_gain,
        error_gain=model.error_gain,
        scale_factor=model.scale_factor,
        period=T,
        substeps=n,
        friction=SmoothedCoulomb.from_params(scenario.friction) if friction else None,
        base_motion=ShapedBaseMotion.build(scenario.base_motion, substep=h) if base_motion else None,
        gyro_noise=WhiteGyroNoise.from_params(scenario.gyro_noise) if gyro_noise else None,
    )
