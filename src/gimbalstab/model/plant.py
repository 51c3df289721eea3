"""The gimbal rate loop assembled from physical blocks (Fig. 1, DESIGN.md 1.1-1.2).

States, in the paper's coordinates:

=====  ==========================================  =========
x1     LOS (inertial) rate theta_dot                rad/s
x2,x3  bending-mode states                          -
x4,x5  gyro states (x4 is the gyro's rate output)   rad/s
x6     friction torque T_f                          in-oz
=====  ==========================================  =========

The net torque on the gimbal is ``K_c K_T u - T_f``. The measurement is
``z = 10 (cmd - K_G x4) + v`` (eq. 3 with DESIGN.md 1.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.model.lti import ContinuousSS
from gimbalstab.params import ActuatorParams, EstimatorParams, GimbalParams, GyroParams

Array = np.ndarray

STATE_NAMES = ("los_rate", "mode_1", "mode_2", "gyro_rate", "gyro_rate_dot", "friction")


def rigid_body_with_mode(gimbal: GimbalParams) -> ContinuousSS:
    """Torque (in-oz) to LOS rate (rad/s): 1/(J s) + alpha s/(s^2 + 2 zeta w s + w^2).

    An observer-canonical realisation with states (x1, x2, x3); DESIGN.md 1.2 gives
    the signs (the paper's A(3,6) and B(3) are misprinted).
    """
    J, alpha = gimbal.inertia, gimbal.mode_gain
    w, zeta = gimbal.mode_frequency, gimbal.mode_damping
    a1, a2 = 2.0 * zeta * w, w * w
    A = np.array([[0.0, 1.0, 0.0], [0.0, -a1, 1.0], [0.0, -a2, 0.0]])
    B = np.array([[alpha + 1.0 / J], [-a1 * alpha], [-a2 * alpha]])
    return ContinuousSS(A=A, B=B, C=np.array([[1.0, 0.0, 0.0]]), D=np.zeros((1, 1)))


def rate_gyro(gyro: GyroParams) -> ContinuousSS:
    """LOS rate to gyro rate x4: w_g^2 / (s^2 + 2 zeta_g w_g s + w_g^2)."""
    w, zeta = gyro.frequency, gyro.damping
    A = np.array([[-2.0 * zeta * w, 1.0], [-w * w, 0.0]])
    return ContinuousSS(A=A, B=np.array([[0.0], [w * w]]), C=np.array([[1.0, 0.0]]), D=np.zeros((1, 1)))


@dataclass(frozen=True)
class GimbalModel:
    """The 6-state model of eqs. (2)-(7), plus the 5-state truth plant used in simulation.

    Attributes
    ----------
    design
        Inputs ``[u (V), w (in-oz/s)]``, output ``z`` without the command and noise terms:
        the model of eqs. (2)-(7) with the friction state.
    truth
        States x1..x5, input net torque ``K_c K_T u - T_f`` (in-oz), outputs
        ``[x1, x4]`` (rad/s). Friction is a nonlinear law outside it.
    torque_gain
        K_c K_T, in-oz/V.
    error_gain, scale_factor
        The 10 and K_G of ``z = 10 (cmd - K_G x4) + v``.
    mode_frequency
        w_r, rad/s, needed for the bearing rate x1 + x3 / w_r^2.
    """

    design: ContinuousSS
    truth: ContinuousSS
    torque_gain: float
    error_gain: float
    scale_factor: float
    mode_frequency: float

    @property
    def C(self) -> Array:
        """The measurement row of eq. (7), V per state unit."""
        return self.design.C[0]


def build_model(
    *, gimbal: GimbalParams, gyro: GyroParams, actuator: ActuatorParams, estimator: EstimatorParams
) -> GimbalModel:
    """Assemble the continuous model from its blocks.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> s = load_scenario()
    >>> m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    >>> m.design.A.shape
    (6, 6)
    """
    body = rigid_body_with_mode(gimbal)
    sensor = rate_gyro(gyro)
    kckt = actuator.torque_gain

    # Truth plant: body in series with the gyro (gyro input is x1 = body output).
    A5 = np.zeros((5, 5))
    A5[:3, :3] = body.A
    A5[3:, 3:] = sensor.A
    A5[3:, :3] = sensor.B @ body.C
    B5 = np.vstack([body.B, np.zeros((2, 1))])
    C5 = np.zeros((2, 5))
    C5[0, 0] = 1.0
    C5[1, 3:] = sensor.C[0]
    truth = ContinuousSS(A=A5, B=B5, C=C5, D=np.zeros((2, 1)))

    # Design model: add the friction state, entering as torque -T_f (DESIGN.md 1.1).
    tau = estimator.friction_time_constant
    A6 = np.zeros((6, 6))
    A6[:5, :5] = A5
    A6[:5, 5] = -B5[:, 0]
    A6[5, 5] = 0.0 if np.isinf(tau) else -1.0 / tau
    Bu = np.append(kckt * B5[:, 0], 0.0)
    Dw = np.zeros(6)
    Dw[5] = 1.0
    C6 = np.zeros((1, 6))
    C6[0, 3] = -gyro.error_gain * gyro.scale_factor
    design = ContinuousSS(A=A6, B=np.column_stack([Bu, Dw]), C=C6, D=np.zeros((1, 2)))
    return GimbalModel(
        design=design,
        truth=truth,
        torque_gain=kckt,
        error_gain=gyro.error_gain,
        scale_factor=gyro.scale_factor,
        mode_frequency=gimbal.mode_frequency,
    )
