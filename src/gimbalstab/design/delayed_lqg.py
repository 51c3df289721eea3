"""The delay-aware LQG: the paper's design with a computation delay delta in [0, T] built in.

The control computed at t_k is applied at t_k + delta, so over one sample the plant
sees u_{k-1} for delta seconds and then u_k:

    x_{k+1} = A_d x_k + B_0 u_k + B_1 u_{k-1},
    B_0 = Gamma(T - delta),  B_1 = Phi(T - delta) Gamma(delta),

with Phi, Gamma the ZOH of the plant over the given length. The Kalman filter
predicts with both applied controls; the regulator is the LQR of the gimbal states
augmented with the regulator part of u_{k-1}; friction cancellation and the command
feed-forward carry over from eq. (16). Loop-transfer recovery at the plant input is
one optional weight, ``input_noise_psd``: a fictitious white torque noise entering
where the motor torque does. With delta = 0 and no LTR this is the Core design.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.design.lqg import estimator_poles, steady_state_kalman
from gimbalstab.design.riccati import solve_dare
from gimbalstab.errors import ConfigError
from gimbalstab.model.lti import ContinuousSS, delayed_zoh, zoh
from gimbalstab.model.plant import GimbalModel, StateMap, build_model
from gimbalstab.params import EstimatorParams, RegulatorParams, Scenario

Array = np.ndarray


@dataclass(frozen=True)
class DelayedPlantModel:
    """The discrete model with a computation delay: A_d, B_0, B_1, D_d, C and the noise covariances."""

    Ad: Array  # (n, n)
    B0: Array  # (n,), the control of this sample, per V
    B1: Array  # (n,), the control of the previous sample, per V
    Dd: Array  # (n,), friction-noise input
    C: Array  # (n,)
    Qd: Array  # (n, n), friction noise plus any LTR input noise
    Rd: float  # R / T, V^2
    period: float  # T, s
    delay: float  # delta, s
    states: StateMap  # which state is which

    @property
    def Bd(self) -> Array:
        """B_0 + B_1: the total effect of a constant control over one sample."""
        return self.B0 + self.B1


def _input_torque_model(model: GimbalModel) -> ContinuousSS:
    """The design model with inputs [u, w, w_u]: w_u a white torque at the plant input (in-oz)."""
    d = model.design
    Bu, Dw = d.B[:, 0], d.B[:, 1]
    Bt = Bu / model.torque_gain  # torque enters like the motor's
    return ContinuousSS(A=d.A, B=np.column_stack([Bu, Dw, Bt]), C=d.C, D=np.zeros((1, 3)))


def discretize_delayed(
    model: GimbalModel,
    estimator: EstimatorParams,
    *,
    period: float,
    delay: float,
    input_noise_psd: float = 0.0,
) -> DelayedPlantModel:
    """Discretize with the control applied ``delay`` seconds into each sample (0 <= delay <= T).

    Noises are held over the whole sample (DESIGN.md 1.6), so Q_d is as in the Core design,
    plus ``input_noise_psd`` ((in-oz)^2/Hz) of input torque noise for loop-transfer recovery.
    """
    if not (input_noise_psd >= 0.0 and np.isfinite(input_noise_psd)):
        raise ConfigError(f"must be >= 0 and finite, found {input_noise_psd!r}", key="input_noise_psd")
    sys = _input_torque_model(model)
    full = zoh(sys, period)  # the one discretization; the noises are held over the whole sample
    _, B_0, B_1 = delayed_zoh(sys, period=period, delay=delay)
    B0, B1 = B_0[:, 0].copy(), B_1[:, 0].copy()
    Dd, Dt = full.B[:, 1], full.B[:, 2]
    Qd = np.outer(Dd, Dd) * (estimator.process_noise_psd / period) + np.outer(Dt, Dt) * (input_noise_psd / period)
    return DelayedPlantModel(
        Ad=full.A.copy(),
        B0=B0,
        B1=B1,
        Dd=Dd.copy(),
        C=model.C.copy(),
        Qd=Qd,
        Rd=estimator.measurement_noise_psd / period,
        period=period,
        delay=delay,
        states=model.states,
    )


@dataclass(frozen=True)
class DelayedLQGDesign:
    """A delay-aware LQG.

    Attributes
    ----------
    plant
        The delayed discrete model it was designed on.
    K
        Current-form Kalman gain (n,).
    G
        Gains on x_hat (n,): the regulator's on the rigid body and modes, zero on the gyro
        states and -(1 + g_u)/(K_c K_T) on the friction.
    previous_control_gain
        g_u, the gain on u_{k-1}: u_k = -G x_hat_k - g_u u_{k-1} + command_gain cmd_k.
    command_gain
        g1 / K_G.
    regulator_gain
        The LQR row on [the regulated states, u_reg,k-1].
    """

    plant: DelayedPlantModel
    K: Array
    P: Array
    G: Array
    previous_control_gain: float
    command_gain: float
    regulator_gain: Array
    error_gain: float
    saturation: float

    @property
    def estimator_poles(self) -> Array:
        """Eigenvalues of the estimation error dynamics (I - K C) A_d."""
        return estimator_poles(self.plant.Ad, self.plant.C, self.K)

    @property
    def regulator_poles(self) -> Array:
        """Eigenvalues of the regulated states and u_{k-1} under the regulator."""
        A_a, B_a = _augmented(self.plant)
        return np.linalg.eigvals(A_a - np.outer(B_a, self.regulator_gain))

    def controller(self) -> FixedGainForm:
        """This design in the fixed-gain form that the simulator, the margins and codegen run."""
        return delayed_lqg_fixed_gain(self)


def _augmented(p: DelayedPlantModel) -> tuple[Array, Array]:
    """The regulated states augmented with u_{k-1}: x' = A_a x + B_a u_k."""
    r = list(p.states.regulated)
    n = len(r)
    A_a = np.zeros((n + 1, n + 1))
    A_a[:n, :n] = p.Ad[np.ix_(r, r)]
    A_a[:n, n] = p.B1[r]
    B_a = np.append(p.B0[r], 1.0)
    return A_a, B_a


def design_delayed_lqg(
    model: GimbalModel,
    *,
    estimator: EstimatorParams,
    regulator: RegulatorParams,
    period: float,
    delay: float,
    saturation: float,
    input_noise_psd: float = 0.0,
) -> DelayedLQGDesign:
    """Design the LQG for a computation delay ``delay`` (s), optionally with LTR.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.model import build_model
    >>> s = load_scenario()
    >>> m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    >>> d = design_delayed_lqg(m, estimator=s.estimator, regulator=s.regulator, period=0.0025,
    ...                        delay=0.0, saturation=10.0)
    >>> round(float(d.G[0]), 3), d.previous_control_gain
    (418.935, 0.0)
    """
    p = discretize_delayed(model, estimator, period=period, delay=delay, input_noise_psd=input_noise_psd)
    sm = model.states
    K, P = steady_state_kalman(p.Ad, p.C, p.Qd, p.Rd, state_names=sm.names)  # eq. (10); the delay leaves it unchanged

    A_a, B_a = _augmented(p)
    r = list(sm.regulated)
    Q_a = np.zeros((len(r) + 1, len(r) + 1))
    Q_a[r.index(sm.los_rate), r.index(sm.los_rate)] = 1.0  # x1^2 + R_u u^2, eq. (14)
    Ru = np.array([[regulator.control_weight]])
    names = [*(sm.names[i] for i in r), "previous_control"]
    what = "delayed LQR on the rigid body, modes and u_k-1"
    S = solve_dare(A_a, B_a[:, None], Q_a, Ru, what=what, state_names=names)
    L = np.linalg.solve(B_a[None, :] @ S @ B_a[:, None] + Ru, B_a[None, :] @ S @ A_a)[0]  # eq. (13)

    g_u = float(L[-1])
    G = np.zeros(len(sm.names))
    G[r] = L[:-1]
    G[sm.friction] = -(1.0 + g_u) / model.torque_gain  # cancel T_f in u_k and in the regulator's u_{k-1}
    return DelayedLQGDesign(
        plant=p,
        K=K,
        P=P,
        G=G,
        previous_control_gain=g_u,
        command_gain=float(L[r.index(sm.los_rate)] / model.scale_factor),
        regulator_gain=L,
        error_gain=model.error_gain,
        saturation=saturation,
    )


def delayed_lqg_fixed_gain(design: DelayedLQGDesign) -> FixedGainForm:
    """The delay-aware LQG in fixed-gain form, with x_c = [x_bar_k (n), u_{k-1}].

    x_hat = (I - K C) x_bar + K z - 10 K cmd;
    u_lin = -G x_hat - g_u u_{k-1} + g_c cmd;
    x_bar' = A_d x_hat + B_0 u_k + B_1 u_{k-1}, u_{k-1}' = u_k (applied, saturated).
    """
    p = design.plant
    K, G, C = design.K, design.G, p.C
    n = len(K)
    I_KC = np.eye(n) - np.outer(K, C)
    Hz, Hc = K, -design.error_gain * K
    g_u = design.previous_control_gain
    C_c = np.append(-G @ I_KC, -g_u)
    D_c = np.array([-G @ Hz, -G @ Hc + design.command_gain])
    A_c = np.zeros((n + 1, n + 1))
    A_c[:n, :n] = p.Ad @ I_KC
    A_c[:n, n] = p.B1
    B_c = np.zeros((n + 1, 2))
    B_c[:n] = np.column_stack([p.Ad @ Hz, p.Ad @ Hc])
    E_c = np.append(p.B0, 1.0)
    A_c += np.outer(E_c, C_c)  # x_c' gets E_c u = E_c (u_lin + (u - u_lin))
    B_c += np.outer(E_c, D_c)
    return FixedGainForm(A_c=A_c, B_c=B_c, C_c=C_c, D_c=D_c, E_c=E_c, saturation=design.saturation, period=p.period)


def design_delay_aware(scenario: Scenario, *, input_noise_psd: float = 0.0) -> DelayedLQGDesign:
    """The delay-aware LQG of a scenario, at its ``sampling.delay`` and weights.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> d = design_delay_aware(load_scenario(overrides={"sampling": {"delay": 0.0025}}))
    >>> d.plant.delay, bool(d.previous_control_gain != 0.0)
    (0.0025, True)
    """
    model = build_model(
        gimbal=scenario.gimbal, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator
    )
    return design_delayed_lqg(
        model,
        estimator=scenario.estimator,
        regulator=scenario.regulator,
        period=scenario.sampling.period,
        delay=scenario.sampling.delay,
        saturation=scenario.actuator.saturation,
        input_noise_psd=input_noise_psd,
    )
