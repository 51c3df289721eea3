"""The paper's LQG: steady-state current-form Kalman filter plus LQR with friction cancellation.

Equations (8)-(16) of Li, Hullender and DiRenzo (1998), as resolved in DESIGN.md 1.4-1.7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.design.riccati import solve_dare
from gimbalstab.model.lti import DiscreteSS, zoh
from gimbalstab.model.plant import STATE_NAMES, GimbalModel, build_model
from gimbalstab.params import EstimatorParams, RegulatorParams, Scenario

Array = np.ndarray


@dataclass(frozen=True)
class DiscretePlantModel:
    """The model of eqs. (8)-(9): A_d, B_d (u), D_d (w), C, and the noise covariances."""

    Ad: Array  # 6x6
    Bd: Array  # (6,), per V
    Dd: Array  # (6,), per in-oz/s of w
    C: Array  # (6,), V per state unit
    Qd: Array  # 6x6, D_d (Q/T) D_d^T
    Rd: float  # R / T, V^2
    period: float  # T, s


def discretize_model(model: GimbalModel, estimator: EstimatorParams, *, period: float) -> DiscretePlantModel:
    """ZOH of the design model for u and w alike, and the discrete noise covariances (1.6)."""
    d: DiscreteSS = zoh(model.design, period)
    Bd, Dd = d.B[:, 0].copy(), d.B[:, 1].copy()
    Qd = np.outer(Dd, Dd) * (estimator.process_noise_psd / period)  # w_k ~ (0, Q/T)
    Rd = estimator.measurement_noise_psd / period  # v_k ~ (0, R/T)
    return DiscretePlantModel(Ad=d.A.copy(), Bd=Bd, Dd=Dd, C=model.C.copy(), Qd=Qd, Rd=Rd, period=period)


@dataclass(frozen=True)
class LQGDesign:
    """A designed LQG controller.

    Attributes
    ----------
    plant
        The discrete model it was designed on.
    K
        Current-form Kalman gain (6,): x_hat = x_bar + K (z - C x_bar - 10 cmd), eq. (10).
    P
        Prior (predicted) error covariance of the steady-state filter, 6x6.
    G
        Regulator row (6,) of eq. (13): g4 = g5 = 0 and g6 = -1/(K_c K_T), eq. (16).
    command_gain
        g1 / K_G, V/V: u = -G x_hat + command_gain * cmd.
    S
        LQR Riccati solution on x1..x3, 3x3.
    error_gain
        The 10 of eq. (3).
    saturation
        u_max, V.
    """

    plant: DiscretePlantModel
    K: Array
    P: Array
    G: Array
    command_gain: float
    S: Array
    error_gain: float
    saturation: float

    @property
    def estimator_poles(self) -> Array:
        """Eigenvalues of the estimation error dynamics (I - K C) A_d."""
        return estimator_poles(self.plant.Ad, self.plant.C, self.K)

    @property
    def regulator_poles(self) -> Array:
        """Eigenvalues of A_d - B_d G on the gimbal states x1..x3."""
        p = self.plant
        return np.linalg.eigvals(p.Ad[:3, :3] - np.outer(p.Bd[:3], self.G[:3]))


def steady_state_kalman(Ad: Array, C: Array, Qd: Array, Rd: float) -> tuple[Array, Array]:
    """Current-form gain K (eq. 10) and prior covariance P of the steady-state Kalman filter.

    P solves the filtering DARE (the dual of the LQR); K = P C^T (C P C^T + R_d)^-1.
    """
    P = solve_dare(Ad.T, C[:, None], Qd, np.array([[Rd]]), what="Kalman filter", state_names=STATE_NAMES)
    K = P @ C / (C @ P @ C + Rd)
    return K, 0.5 * (P + P.T)


def estimator_poles(Ad: Array, C: Array, K: Array) -> Array:
    """Eigenvalues of the current-form estimation error dynamics (I - K C) A_d."""
    return np.linalg.eigvals((np.eye(len(K)) - np.outer(K, C)) @ Ad)


def design_lqg(
    model: GimbalModel,
    *,
    estimator: EstimatorParams,
    regulator: RegulatorParams,
    period: float,
    saturation: float,
) -> LQGDesign:
    """Design the paper's friction-estimating LQG.

    Parameters
    ----------
    model
        The continuous model from :func:`gimbalstab.model.build_model`.
    estimator
        Q, R and tau of the Kalman filter's model.
    regulator
        R_u of eq. (14).
    period
        Sample period T, s.
    saturation
        u_max, V.

    Raises
    ------
    DesignError
        When either Riccati equation has no stabilising solution.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.model import build_model
    >>> s = load_scenario()
    >>> m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    >>> d = design_lqg(m, estimator=s.estimator, regulator=s.regulator, period=0.0025, saturation=10.0)
    >>> round(float(d.G[0]), 3)
    418.935
    """
    p = discretize_model(model, estimator, period=period)
    Ad = p.Ad
    K, P = steady_state_kalman(Ad, p.C, p.Qd, p.Rd)  # eq. (10)

    # LQR on x1..x3 with cost x1^2 + R_u u^2 (eq. 14, DESIGN.md 1.7).
    A3, B3 = Ad[:3, :3], p.Bd[:3, None]
    Q3 = np.diag([1.0, 0.0, 0.0])
    Ru = np.array([[regulator.control_weight]])
    S = solve_dare(A3, B3, Q3, Ru, what="LQR on x1..x3", state_names=STATE_NAMES[:3])
    G3 = np.linalg.solve(B3.T @ S @ B3 + Ru, B3.T @ S @ A3)[0]  # eq. (13)

    G = np.zeros(6)
    G[:3] = G3
    G[5] = -1.0 / model.torque_gain  # cancels T_f, eq. (16)
    command_gain = G3[0] / model.scale_factor  # g1 / K_G, eq. (16)
    return LQGDesign(
        plant=p,
        K=K,
        P=P,
        G=G,
        command_gain=float(command_gain),
        S=S,
        error_gain=model.error_gain,
        saturation=saturation,
    )


def design_scenario(scenario: Scenario) -> LQGDesign:
    """Build the model of a scenario and design its LQG (a convenience for the common case).

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> round(design_scenario(load_scenario()).command_gain, 3)
    47.988
    """
    model = build_model(
        gimbal=scenario.gimbal, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator
    )
    return design_lqg(
        model,
        estimator=scenario.estimator,
        regulator=scenario.regulator,
        period=scenario.sampling.period,
        saturation=scenario.actuator.saturation,
    )
