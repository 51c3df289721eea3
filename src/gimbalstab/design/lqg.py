"""The LQG: a steady-state current-form Kalman filter plus an LQR with friction cancellation.

Equations (8)-(16) of Li, Hullender and DiRenzo (1998), as docs/model.md resolves them, with
three options the paper leaves out, all off by default:

* a computation delay delta in [0, T]: u_k, computed at t_k, reaches the plant at
  t_k + delta, so over one sample the plant sees u_{k-1} for delta seconds, then u_k:

      x_{k+1} = A_d x_k + B_0 u_k + B_1 u_{k-1},  B_0 = Gamma(T - delta),  B_1 = Phi(T - delta) Gamma(delta)

  (:func:`gimbalstab.model.lti.delayed_zoh`). The Kalman filter predicts with both applied
  controls, and the regulator is the LQR of the regulated states augmented with u_{k-1};
* loop-transfer recovery at the plant input: ``input_noise_psd``, a fictitious white
  torque noise where the motor torque enters;
* a weight on the bending modes in the LQR cost: ``regulator.mode_weight`` w_m adds
  w_m (LOS rate - bearing rate)^2, the modes' share of the LOS rate, to the paper's x1^2;
* a low-pass on the control in the LQR cost: ``regulator.control_lowpass_hz`` f_u makes u the
  output of u_k = a u_{k-1} + (1 - a) v_k, a = exp(-2 pi f_u T) (the ZOH pole of
  u_f' = w_f (u - u_f)), and weighs its input v_k = (u_k - a u_{k-1}) / (1 - a) instead of u_k:
  R_u |1 - a z^-1|^2 / (1 - a)^2, R_u at DC and rising with frequency. Its state u_{k-1} joins
  the design model (known exactly to the filter), so the controller keeps the fixed-gain form.

With delta = 0 the regulator is the paper's LQR on the regulated states (u_{k-1} then acts
on nothing), so the default design is the paper's, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from gimbalstab.design.riccati import WEIGHT_RATIO_RANGE, response_horizon, solve_dare, weight_ratio
from gimbalstab.errors import ConfigError, WeightRangeError
from gimbalstab.model.lti import DiscreteSS, delay_lag, delayed_zoh, with_past_controls, zoh
from gimbalstab.model.plant import GimbalModel, StateMap, scenario_model
from gimbalstab.params import EstimatorParams, RegulatorParams, Scenario

if TYPE_CHECKING:
    from gimbalstab.design.fixed_gain import FixedGainForm

Array = np.ndarray


@dataclass(frozen=True)
class DiscretePlantModel:
    """The model of eqs. (8)-(9) with the control's delay: A_d, B_0, B_1, D_d, C and the noise covariances."""

    Ad: Array  # (n, n)
    B0: Array  # (n,), the control of this sample, per V
    B1: Array  # (n,), the control of the previous sample, per V (zero without delay)
    Dd: Array  # (n,), per in-oz/s of w
    C: Array  # (n,), V per state unit
    Qd: Array  # (n, n), D_d (Q/T) D_d^T, plus any LTR input noise
    Rd: float  # R / T, V^2
    period: float  # T, s
    delay: float  # delta, s
    states: StateMap  # which state is which

    @property
    def Bd(self) -> Array:
        """B_0 + B_1: the effect of a control held over a whole sample (B_0 itself without delay)."""
        return self.B0 + self.B1 if self.delayed else self.B0

    @property
    def delayed(self) -> bool:
        """Whether the previous sample's control still acts (delta > 0)."""
        return bool(np.any(self.B1))


def discretize_model(
    model: GimbalModel, estimator: EstimatorParams, *, period: float, delay: float = 0.0, input_noise_psd: float = 0.0
) -> DiscretePlantModel:
    """ZOH of the design model, the control applied ``delay`` s into each sample, and the noise covariances.

    The noises are held over the whole sample (docs/model.md), so Q_d = D_d (Q/T) D_d^T, plus
    ``input_noise_psd`` ((in-oz)^2/Hz) of input torque noise for loop-transfer recovery. A
    delay beyond T adds its whole samples' past controls as states (:func:`_with_past_controls`).
    """
    if not (input_noise_psd >= 0.0 and np.isfinite(input_noise_psd)):
        raise ConfigError(f"must be >= 0 and finite, found {input_noise_psd!r}", key="input_noise_psd")
    lag, rest = delay_lag(delay, period=period)  # L whole samples and the rest, as the simulator splits it
    _, B_0, B_1 = delayed_zoh(model.design, period=period, delay=rest)
    d = zoh(model.design, period)
    Dd = d.B[:, 1].copy()
    Qd = np.outer(Dd, Dd) * (estimator.process_noise_psd / period)  # w_k ~ (0, Q/T)
    if input_noise_psd > 0.0:  # a white torque w_u where the motor torque enters, held like u
        Dt = _torque_noise_input(d, model)
        Qd = Qd + np.outer(Dt, Dt) * (input_noise_psd / period)
    Rd = estimator.measurement_noise_psd / period  # v_k ~ (0, R/T)
    p = DiscretePlantModel(
        Ad=d.A.copy(), B0=B_0[:, 0].copy(), B1=B_1[:, 0].copy(), Dd=Dd, C=model.C.copy(), Qd=Qd, Rd=Rd,
        period=period, delay=delay, states=model.states,
    )
    return p if lag == 0 else _with_past_controls(p, lag)


def _torque_noise_input(d: DiscreteSS, model: GimbalModel) -> Array:
    """The ZOH column of a torque (per in-oz) where the motor torque enters: the LTR noise's input."""
    return np.asarray(d.B[:, 0] / model.torque_gain)


def _range_text(low: float, high: float, unit: str) -> str:
    return f"[{low:.3g}, {high:.3g}] {unit}"


_WHY = (f"outside it the weights' ratio in the plant's own units leaves [{WEIGHT_RATIO_RANGE[0]:.2g}, "
        f"{WEIGHT_RATIO_RANGE[1]:.2g}], four digits short of double precision, where the design is decided by "
        "rounding (docs/model.md, valid weights)")


def _check_noise_weights(model: GimbalModel, estimator: EstimatorParams, *, period: float, input_noise_psd: float) -> None:
    """Refuse, before the Kalman filter's Riccati equation, a Q / R or an LTR weight outside its valid range.

    The filter depends on Q and R only through Q / R, and on the LTR weight q through q / R: each
    times what one sample of its noise shows at the gyro over the plant's response horizon
    (:func:`~gimbalstab.design.riccati.weight_ratio`) must lie in
    :data:`~gimbalstab.design.riccati.WEIGHT_RATIO_RANGE`, and q's must not bury Q's (their ratio at
    most 1 / (1e4 eps)).

    Raises
    ------
    WeightRangeError
        Naming ``estimator.process_noise_psd, estimator.measurement_noise_psd`` or ``input_noise_psd``.
    """
    lo, hi = WEIGHT_RATIO_RANGE
    d = zoh(model.design, period)
    H, CC = response_horizon(model.design.A, period), np.outer(model.C, model.C)
    Q, R = estimator.process_noise_psd, estimator.measurement_noise_psd
    per_ratio = weight_ratio(d.A, d.B[:, 1], CC, horizon=H)  # what Q / R = 1 would give
    if not lo <= per_ratio * Q / R <= hi:
        low, high = (lo / per_ratio, hi / per_ratio) if per_ratio > 0 else (math.inf, math.inf)
        raise WeightRangeError(
            f"Q / R must lie in {_range_text(low, high, '(in-oz)^2/s per V^2/Hz')} for this "
            f"plant, found {Q:g} / {R:g} = {Q / R:.3g}: {_WHY}",
            key="estimator.process_noise_psd, estimator.measurement_noise_psd",
        )
    if input_noise_psd == 0.0:
        return
    per_ltr = weight_ratio(d.A, _torque_noise_input(d, model), CC, horizon=H) / R  # what q = 1 (in-oz)^2/Hz gives
    if per_ltr == 0.0:  # the torque noise never reaches the gyro: it changes nothing, at any weight
        return
    top = min(hi, per_ratio * Q / R / lo) / per_ltr  # a weight below the range adds nothing: only its top is checked
    if input_noise_psd > top:
        raise WeightRangeError(
            f"must lie in {_range_text(0.0, top, '(in-oz)^2/Hz')} for this plant with estimator.process_noise_psd = "
            f"{Q:g} (in-oz)^2/s and measurement_noise_psd = {R:g} V^2/Hz, found {input_noise_psd:g}: {_WHY}",
            key="input_noise_psd",
        )


def _check_control_weight(A_v: Array, B_r: Array, Q_r: Array, Ru: float, *, control_weight: float, horizon: int) -> None:
    """Refuse, before either Riccati equation, an R_u outside its valid range for the plant.

    ``Ru`` is the weight the LQR sees (R_u, scaled when the cost low-passes u); the ratio of the cost
    that one sample of u shows over the response horizon to Ru
    (:func:`~gimbalstab.design.riccati.weight_ratio`) must lie in
    :data:`~gimbalstab.design.riccati.WEIGHT_RATIO_RANGE`.

    Raises
    ------
    WeightRangeError
        Naming ``regulator.control_weight``.
    """
    lo, hi = WEIGHT_RATIO_RANGE
    per_weight = weight_ratio(A_v, B_r, Q_r, horizon=horizon) * control_weight / Ru  # the ratio at R_u = 1
    if not lo <= per_weight / control_weight <= hi:
        raise WeightRangeError(
            f"must lie in {_range_text(per_weight / hi, per_weight / lo, '(rad/s)^2/V^2')} for this plant, "
            f"found {control_weight:g}: {_WHY}",
            key="regulator.control_weight",
        )


def _with_past_controls(p: DiscretePlantModel, lag: int) -> DiscretePlantModel:
    """The model for a delay of ``lag`` whole samples more: u_{k-1} .. u_{k-M} appended as states.

    The plant sees u_{k-L} (B_0) and u_{k-L-1} (B_1), both past controls now, so the model
    is undelayed: u_k enters the first of the M = L (+1 when B_1 acts) past controls, and
    each moves one down per sample.
    """
    A, b = with_past_controls(p.Ad, p.B0, p.B1, lag=lag, delayed=p.delayed)
    return _with_control_states(p, A, b)


def _with_previous_control(p: DiscretePlantModel) -> DiscretePlantModel:
    """The undelayed model with u_{k-1} appended as a state that acts on nothing (for the cost's low-pass)."""
    n = p.Ad.shape[0]
    A = np.zeros((n + 1, n + 1))
    A[:n, :n] = p.Ad
    return _with_control_states(p, A, np.append(p.B0, 1.0))


def _with_control_states(p: DiscretePlantModel, A: Array, b: Array) -> DiscretePlantModel:
    """``p`` with past controls u_{k-1} .. u_{k-M} appended as states (A, b over them all), regulated.

    Their noise is zero and the measurement does not see them: the filter knows them exactly.
    """
    n = p.Ad.shape[0]
    M = A.shape[0] - n
    Qd = np.zeros((n + M, n + M))
    Qd[:n, :n] = p.Qd
    sm = p.states
    past = tuple(range(n, n + M))
    states = replace(
        sm, names=(*sm.names, *(f"u_k-{i + 1}" for i in range(M))), regulated=(*sm.regulated, *past),
        bearing=None if sm.bearing is None else np.append(sm.bearing, np.zeros(n + M - len(sm.bearing))),
        past_controls=past,
    )
    return DiscretePlantModel(Ad=A, B0=b, B1=np.zeros(n + M), Dd=np.append(p.Dd, np.zeros(M)),
                              C=np.append(p.C, np.zeros(M)), Qd=Qd, Rd=p.Rd, period=p.period, delay=p.delay,
                              states=states)


def _previous_control_index(p: DiscretePlantModel) -> int:
    """Where u_{k-1} sits in the regulator's states (:func:`_regulated`)."""
    r = list(p.states.regulated)
    return len(r) if p.delayed else r.index(p.states.past_controls[0])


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
        Regulator row (n,) of eq. (13): the LQR's on the rigid body, modes and motor torque,
        zero on the gyro states, and :func:`friction_gain` on the friction, eq. (16).
    previous_control_gain
        g_u: u_k = -G x_hat_k - g_u u_{k-1} + command_gain cmd_k; 0 without delay.
    command_gain
        g1 / K_G, V/V.
    S
        The LQR's Riccati solution: on the regulated states, with u_{k-1} appended when delayed.
    regulator_gain
        The LQR row on the same states as ``S``.
    error_gain
        The 10 of eq. (3).
    saturation
        u_max, V.
    """

    plant: DiscretePlantModel
    K: Array
    P: Array
    G: Array
    previous_control_gain: float
    command_gain: float
    S: Array
    regulator_gain: Array
    error_gain: float
    saturation: float

    @property
    def estimator_poles(self) -> Array:
        """Eigenvalues of the estimation error dynamics (I - K C) A_d."""
        return estimator_poles(self.plant.Ad, self.plant.C, self.K)

    @property
    def regulator_poles(self) -> Array:
        """Eigenvalues of the regulated states (and u_{k-1} when delayed) under the regulator."""
        A_r, B_r = _regulated(self.plant)
        return np.linalg.eigvals(A_r - np.outer(B_r, self.regulator_gain))

    def controller(self, *, friction_estimate: bool = False) -> FixedGainForm:
        """This design in the fixed-gain form that the simulator, the margins and codegen run."""
        from gimbalstab.design.fixed_gain import lqg_fixed_gain  # that module builds on this one

        return lqg_fixed_gain(self, friction_estimate=friction_estimate)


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


def _regulated(p: DiscretePlantModel) -> tuple[Array, Array]:
    """The regulated states' x' = A_r x + B_r u_k, with u_{k-1} appended as a state when delayed."""
    r = list(p.states.regulated)
    if not p.delayed:
        return p.Ad[np.ix_(r, r)], p.B0[r]
    n = len(r)
    A_r = np.zeros((n + 1, n + 1))
    A_r[:n, :n] = p.Ad[np.ix_(r, r)]
    A_r[:n, n] = p.B1[r]
    return A_r, np.append(p.B0[r], 1.0)


def _state_weight(sm: StateMap, *, mode_weight: float) -> Array:
    """The LQR's state weight on the regulated states: e_1 e_1' + w_m c_m c_m', c_m the modes' rate row.

    c_m = e_1 - (bearing row): the LOS rate less the rigid-body rate, so the modes' rate.
    """
    r = list(sm.regulated)
    e = np.zeros(len(r))
    e[r.index(sm.los_rate)] = 1.0
    Q_r = np.outer(e, e)
    if mode_weight > 0.0:
        if sm.bearing is None:
            raise ConfigError(
                "needs the plant's bearing-rate output, to tell the modes' rate from the LOS rate: name one "
                "(bearing_output) when building the plant from an LTI model, or set it to 0",
                key="regulator.mode_weight",
            )
        c_m = e - sm.bearing[r]
        Q_r = Q_r + mode_weight * np.outer(c_m, c_m)
    return Q_r


def friction_gain(L: Array, sm: StateMap, *, torque_gain: float, previous_control_gain: float) -> float:
    """The regulator's gain on the friction state, eq. (16) generalised: -(1 + g_u)/(K_c K_T) - L_m.

    For a constant T_f the regulated states see the torque T_m - T_f, so in the shifted
    variables v = u - T_f/(K_c K_T) (and v_{k-1}) and T_m - T_f they have the dynamics they have
    without friction: the LQR's v_k = -L x~ - g_u v_{k-1} cancels T_f exactly. Without an
    electrical pole (no motor-torque state, L_m = 0) this is the paper's -1/(K_c K_T).
    """
    past = sum(float(L[list(sm.regulated).index(i)]) for i in sm.past_controls)  # the past controls' share
    g = -(1.0 + previous_control_gain + past) / torque_gain  # cancels T_f, in u_k and every past u the LQR sees
    if sm.motor_torque is not None:  # the motor torque is regulated as T_m - T_f
        g -= float(L[list(sm.regulated).index(sm.motor_torque)])
    return g


def design_lqg(
    model: GimbalModel,
    *,
    estimator: EstimatorParams,
    regulator: RegulatorParams,
    period: float,
    saturation: float,
    delay: float = 0.0,
    input_noise_psd: float = 0.0,
) -> LQGDesign:
    """Design the friction-estimating LQG: the paper's by default.

    Parameters
    ----------
    model
        The continuous model from :func:`gimbalstab.model.build_model` or
        :meth:`~gimbalstab.model.GimbalModel.from_lti`.
    estimator
        Q, R and tau of the Kalman filter's model.
    regulator
        R_u of eq. (14), the weight w_m on the modes' rate (the LOS rate less the bearing
        rate) that a frequency-shaped cost adds to x1^2 (0: the paper's cost), and the corner
        f_u of the cost's low-pass on u (0: none).
    period
        Sample period T, s.
    saturation
        u_max, V.
    delay
        The loop delay to design for, s (>= 0: the computation delay, plus any transport delay of
        the measurement; beyond T the past controls become states of the model).
    input_noise_psd
        Loop-transfer recovery weight, (in-oz)^2/Hz.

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
    >>> round(float(d.G[0]), 3), d.previous_control_gain
    (418.935, 0.0)
    """
    p = discretize_model(model, estimator, period=period, delay=delay, input_noise_psd=input_noise_psd)
    f_u = regulator.control_lowpass_hz
    if f_u > 0.0 and not (p.delayed or p.states.past_controls):
        p = _with_previous_control(p)
    sm = p.states  # the model's, with any past controls appended

    # LQR with cost x1^2 + w_m x_m^2 + R_u u^2 (eq. 14, docs/model.md; x_m the modes' rate, w_m = 0 in
    # the paper), on the regulated states (and u_{k-1}).
    r = list(sm.regulated)
    A_r, B_r = _regulated(p)
    Q_r = np.zeros(A_r.shape)
    Q_r[: len(r), : len(r)] = _state_weight(sm, mode_weight=regulator.mode_weight)
    Ru = np.array([[regulator.control_weight]])
    e = np.zeros(len(B_r))  # v_k = u_k - a u_{k-1} (scaled): u_k = v_k + a e'z, so the LQR of v has A_r + a B_r e'
    a = 0.0
    if f_u > 0.0:
        a = float(np.exp(-2.0 * np.pi * f_u * period))
        e[_previous_control_index(p)] = 1.0
        Ru = Ru / (1.0 - a) ** 2
    A_v = A_r + a * np.outer(B_r, e)
    names = [sm.names[i] for i in r] + (["previous_control"] if p.delayed else [])
    what = "LQR on the rigid body and modes" + (" and u_k-1" if p.delayed else "")
    _check_control_weight(A_v, B_r, Q_r, float(Ru[0, 0]), control_weight=regulator.control_weight,
                          horizon=response_horizon(model.design.A, period))  # before either solver
    _check_noise_weights(model, estimator, period=period, input_noise_psd=input_noise_psd)
    K, P = steady_state_kalman(p.Ad, p.C, p.Qd, p.Rd, state_names=sm.names)  # eq. (10); delta leaves it as is
    S = solve_dare(A_v, B_r[:, None], Q_r, Ru, what=what, state_names=names)
    L = np.linalg.solve(B_r[None, :] @ S @ B_r[:, None] + Ru, B_r[None, :] @ S @ A_v)[0] - a * e  # eq. (13)

    g_u = float(L[-1]) if p.delayed else 0.0
    G = np.zeros(len(sm.names))
    G[r] = L[: len(r)]
    G[sm.friction] = friction_gain(L, sm, torque_gain=model.torque_gain, previous_control_gain=g_u)
    return LQGDesign(
        plant=p,
        K=K,
        P=P,
        G=G,
        previous_control_gain=g_u,
        command_gain=float(G[sm.los_rate] / model.scale_factor),  # g1 / K_G, eq. (16)
        S=S,
        regulator_gain=L,
        error_gain=model.error_gain,
        saturation=saturation,
    )


def design_scenario(scenario: Scenario, *, delay_aware: bool = False, input_noise_psd: float = 0.0) -> LQGDesign:
    """The LQG of a scenario: the paper's, or with ``delay_aware`` one for its loop delay.

    The loop delay is ``sampling.delay + gyro.transport_delay`` (docs/model.md).

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> round(design_scenario(load_scenario()).command_gain, 3)
    47.988
    >>> d = design_scenario(load_scenario(overrides={"sampling": {"delay": 0.0025}}), delay_aware=True)
    >>> d.plant.delay, bool(d.previous_control_gain != 0.0)
    (0.0025, True)
    """
    return design_lqg(
        scenario_model(scenario),
        estimator=scenario.estimator,
        regulator=scenario.regulator,
        period=scenario.sampling.period,
        saturation=scenario.actuator.saturation,
        delay=scenario.loop_delay if delay_aware else 0.0,
        input_noise_psd=input_noise_psd,
    )
