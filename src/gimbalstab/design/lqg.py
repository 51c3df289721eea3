"""The paper's LQG: steady-state current-form Kalman filter plus LQR with friction cancellation.

Equations (8)-(16) of Li, Hullender and DiRenzo (1998), as resolved in DESIGN.md 1.4-1.7.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gimbalstab.design.riccati import solve_dare
from gimbalstab.model.lti import DiscreteSS, zoh
from gimbalstab.model.plant import GimbalModel, StateMap, build_model
from gimbalstab.params import EstimatorParams, RegulatorParams, Scenario

if TYPE_CHECKING:
    from gimbalstab.design.fixed_gain import FixedGainForm

Array = np.ndarray


@dataclass(frozen=True)
class DiscretePlantModel:
    """The model of eqs. (8)-(9): A_d, B_d (u), D_d (w), C, and the noise covariances."""

    Ad: Array  # (n, n)
    Bd: Array  # (n,), per V
    Dd: Array  # (n,), per in-oz/s of w
    C: Array  # (n,), V per state unit
    Qd: Array  # (n, n), D_d (Q/T) D_d^T
    Rd: float  # R / T, V^2
    period: float  # T, s
    states: StateMap  # which state is which


def discretize_model(model: GimbalModel, estimator: EstimatorParams, *, period: float) -> DiscretePlantModel:
    """ZOH of the design model for u and w alike, and the discrete noise covariances (1.6)."""
    d: DiscreteSS = zoh(model.design, period)
    Bd, Dd = d.B[:, 0].copy(), d.B[:, 1].copy()
    Qd = np.outer(Dd, Dd) * (estimator.process_noise_psd / period)  # w_k ~ (0, Q/T)
    Rd = estimator.measurement_noise_psd / period  # v_k ~ (0, R/T)
    return DiscretePlantModel(
        Ad=d.A.copy(), Bd=Bd, Dd=Dd, C=model.C.copy(), Qd=Qd, Rd=Rd, period=period, states=model.states
    )


@dataclass(frozen=True)
class LQGDesign:
    """A designed LQG controller.

    Attributes
    ----------
    plant
        The discrete model it was designed on.
    K
        Current-form Kalman gain (n,): x_hat = x_bar + K (z - C x_bar - 10 cmd), eq. (10).
    P
        Prior (predicted) error covariance of the steady-state filter, (n, n).
    G
        Regulator row (n,) of eq. (13): zero on the gyro states and -1/(K_c K_T) on the
        friction, eq. (16).
    command_gain
        g1 / K_G, V/V: u = -G x_hat + command_gain * cmd.
    S
        LQR Riccati solution on the regulated states (the rigid body and the modes).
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

    def controller(self, *, friction_estimate: bool = False) -> FixedGainForm:
        """This design in the fixed-gain form that the simulator, the margins and codegen run."""
        from gimbalstab.design.fixed_gain import lqg_fixed_gain  # that module builds on this one

        return lqg_fixed_gain(self, friction_estimate=friction_estimate)

    @property
    def regulator_poles(self) -> Array:
        """Eigenvalues of A_d - B_d G on the regulated states (the rigid body and the modes)."""
        p = self.plant
        r = list(p.states.regulated)
        return np.linalg.eigvals(p.Ad[np.ix_(r, r)] - np.outer(p.Bd[r], self.G[r]))


def steady_state_kalman(
    Ad: Array, C: Array, Qd: Array, Rd: float, *, state_names: tuple[str, ...] | None = None
) -> tuple[Array, Array]:
    """Current-form gain K (eq. 10) and prior covariance P of the steady-state Kalman filter.

    P solves the filtering DARE (the dual of the LQR); K = P C^T (C P C^T + R_d)^-1.
    """
    P = solve_dare(Ad.T, C[:, None], Qd, np.array([[Rd]]), what="Kalman filter", state_names=state_names)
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
    Ad, sm = p.Ad, model.states
    K, P = steady_state_kalman(Ad, p.C, p.Qd, p.Rd, state_names=sm.names)  # eq. (10)

    # LQR on the regulated states with cost x1^2 + R_u u^2 (eq. 14, docs/model.md).
    r = list(sm.regulated)
    A_r, B_r = Ad[np.ix_(r, r)], p.Bd[r, None]
    Q_r = np.zeros((len(r), len(r)))
    Q_r[r.index(sm.los_rate), r.index(sm.los_rate)] = 1.0
    Ru = np.array([[regulator.control_weight]])
    what = "LQR on the rigid body and modes"
    S = solve_dare(A_r, B_r, Q_r, Ru, what=what, state_names=[sm.names[i] for i in r])
    G_r = np.linalg.solve(B_r.T @ S @ B_r + Ru, B_r.T @ S @ A_r)[0]  # eq. (13)

    G = np.zeros(len(sm.names))
    G[r] = G_r
    G[sm.friction] = -1.0 / model.torque_gain  # cancels T_f, eq. (16)
    command_gain = G[sm.los_rate] / model.scale_factor  # g1 / K_G, eq. (16)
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
