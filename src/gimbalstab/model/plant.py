"""The gimbal rate loop assembled from physical blocks (Fig. 1; docs/model.md).

The torque-to-LOS-rate path is a rigid body plus N >= 0 flexible modes, read by a rate
gyro (second order, or ideal). States of the design model, in this order:

===========  ===============================================  =========
los_rate     LOS (inertial) rate theta_dot, the path's output  rad/s
mode_i_p,    the two states of flexible mode i (i = 1..N),     -
mode_i_q     observer-canonical; -mode_i_q / w_i^2 is its rate
gyro_rate,   the second-order gyro's rate output and its        rad/s
gyro_rate_dot  derivative (absent for an ideal gyro)
motor_torque the motor torque T_m behind an electrical pole     in-oz
             (absent without one: T_m = K_c K_T u)
friction     friction torque T_f                                in-oz
===========  ===============================================  =========

With one mode these are the paper's x1..x6. The net torque on the gimbal is
``T_m - T_f``, with ``T_m' = w_e (K_c K_T u - T_m)`` behind an electrical pole w_e; the measurement is ``z = 10 (cmd - K_G gyro_rate) + v`` (eq. 3,
docs/model.md). Only this module knows the order: everything downstream asks the
:class:`StateMap`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gimbalstab.errors import ConfigError
from gimbalstab.model.friction.rate import RELATIVE_RATES
from gimbalstab.model.lti import ContinuousSS
from gimbalstab.params import ActuatorParams, EstimatorParams, GimbalParams, GyroParams, Scenario

Array = np.ndarray


@dataclass(frozen=True)
class StateMap:
    """Which state of the model is which, so that no caller indexes states by number.

    Attributes
    ----------
    names
        Names of the design model's states, the friction last.
    los_rate
        Index of the LOS rate (the torque-to-rate path's output).
    gyro_rate
        Index of the gyro's rate output (``los_rate`` for an ideal gyro).
    friction
        Index of the friction state (the design model only; the truth plant has one state fewer).
    regulated
        The states the regulator weighs and feeds back: the rigid body, the modes and the
        motor torque, if any (the gyro states are downstream of the torque and have no
        bearing on the control gains).
    bearing
        Row over the truth states giving the rigid-body (bearing) rate: the LOS rate less
        every mode's contribution; None for a model that does not say (from an LTI system
        without a bearing-rate output).
    motor_torque
        Index of the motor torque T_m behind the amplifier's electrical pole (a regulated
        state); None without an electrical pole.
    past_controls
        Indices of past controls u_{k-1}, u_{k-2}, ... held as states of a sampled design model
        for a loop delay of whole samples (:func:`gimbalstab.design.lqg.discretize_model`);
        empty in the continuous model.
    """

    names: tuple[str, ...]
    los_rate: int
    gyro_rate: int
    friction: int
    regulated: tuple[int, ...]
    bearing: Array | None
    motor_torque: int | None = None
    past_controls: tuple[int, ...] = ()

    @property
    def truth_size(self) -> int:
        """Number of truth-plant states (the design model's less the friction)."""
        return len(self.names) - 1

    def relative_rate(self, kind: str) -> Array:
        """Row c over the truth states with the friction's relative rate = c . x - base rate (rad/s).

        ``"los"``: the LOS rate, as in the paper's Fig. 1. ``"bearing"``: the rigid-body rate,
        which excludes the flexible modes; it responds to torque as 1/J, where the LOS rate
        responds, over a short substep, as 1/J + sum of alpha (< 0 on the brassboard: the
        mode is non-collocated).
        """
        if kind == "los":
            c = np.zeros(self.truth_size)
            c[self.los_rate] = 1.0
            return c
        if kind == "bearing":
            if self.bearing is None:
                raise ConfigError(
                    "this plant has no bearing-rate output: name one (bearing_output) when building it from an "
                    "LTI model, or use relative_rate = 'los'",
                    key="friction.relative_rate",
                )
            return self.bearing.copy()
        raise ConfigError(f"must be one of {', '.join(RELATIVE_RATES)}, found {kind!r}", key="relative_rate")


def rigid_body_with_modes(gimbal: GimbalParams) -> ContinuousSS:
    """Torque (in-oz) to LOS rate (rad/s): 1/(J s) + sum_i alpha_i s/(s^2 + 2 zeta_i w_i s + w_i^2).

    States (x1, p_1, q_1, ..., p_N, q_N): x1' = sum_i p_i + (1/J + sum_i alpha_i) torque,
    p_i' = -a1_i p_i + q_i - a1_i alpha_i torque, q_i' = -a2_i (p_i + alpha_i torque), with
    a1 = 2 zeta w and a2 = w^2. With one mode this is the paper's realisation with the
    signs of docs/model.md (the paper's A(3,6) and B(3) are misprinted).

    Examples
    --------
    >>> from gimbalstab.params import GimbalParams, ModeParams
    >>> g = GimbalParams(inertia=2.0, modes=(ModeParams(frequency_hz=10.0, damping=0.1, modal_gain=0.5),))
    >>> rigid_body_with_modes(g).A.shape
    (3, 3)
    """
    J, n = gimbal.inertia, 1 + 2 * len(gimbal.modes)
    A, B = np.zeros((n, n)), np.zeros((n, 1))
    B[0, 0] = 1.0 / J
    for i, mode in enumerate(gimbal.modes):
        p, q = 1 + 2 * i, 2 + 2 * i
        alpha, w, zeta = mode.modal_gain, mode.frequency, mode.damping
        a1, a2 = 2.0 * zeta * w, w * w
        A[0, p] = 1.0
        A[p, p], A[p, q], A[q, p] = -a1, 1.0, -a2
        B[0, 0] += alpha
        B[p, 0], B[q, 0] = -a1 * alpha, -a2 * alpha
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return ContinuousSS(A=A, B=B, C=C, D=np.zeros((1, 1)))


def rate_gyro(gyro: GyroParams) -> ContinuousSS:
    """LOS rate to gyro rate: w_g^2 / (s^2 + 2 zeta_g w_g s + w_g^2), states (rate, its derivative)."""
    w, zeta = gyro.frequency, gyro.damping
    A = np.array([[-2.0 * zeta * w, 1.0], [-w * w, 0.0]])
    return ContinuousSS(A=A, B=np.array([[0.0], [w * w]]), C=np.array([[1.0, 0.0]]), D=np.zeros((1, 1)))


@dataclass(frozen=True)
class GimbalModel:
    """The design model of eqs. (2)-(7), and the truth plant used in simulation.

    Attributes
    ----------
    design
        Inputs ``[u (V), w (in-oz/s)]``, output ``z`` without the command and noise terms:
        the model of eqs. (2)-(7) with the friction state.
    truth
        The design model's states less the friction; input the commanded torque ``K_c K_T u``
        (in-oz), outputs ``[LOS rate, gyro rate]`` (rad/s). Friction is a nonlinear law outside it.
    bearing_torque
        The column (n_truth,) through which a torque at the bearing enters the truth plant, per
        in-oz: the friction acts through it as ``-T_f``. Without an electrical pole it is
        ``truth.B[:, 0]`` (the torque sum is then ``K_c K_T u - T_f``).
    states
        Which state is which.
    torque_gain
        K_c K_T, in-oz/V.
    error_gain, scale_factor
        The 10 and K_G of ``z = 10 (cmd - K_G gyro_rate) + v``.
    """

    design: ContinuousSS
    truth: ContinuousSS
    states: StateMap
    torque_gain: float
    error_gain: float
    scale_factor: float
    bearing_torque: Array

    @property
    def has_electrical_pole(self) -> bool:
        """Whether the motor torque lags u through an electrical pole (a motor-torque state)."""
        return self.states.motor_torque is not None

    def truth_inputs(self) -> ContinuousSS:
        """The truth plant with inputs ``[K_c K_T u, bearing torque]`` (in-oz): the friction enters the second as -T_f."""
        t = self.truth
        return ContinuousSS(A=t.A, B=np.column_stack([t.B[:, 0], self.bearing_torque]), C=t.C,
                            D=np.zeros((t.C.shape[0], 2)))

    @property
    def C(self) -> Array:
        """The measurement row of eq. (7), V per state unit."""
        return self.design.C[0]

    @classmethod
    def from_lti(
        cls,
        sys: Any,
        *,
        gyro: GyroParams,
        actuator: ActuatorParams,
        estimator: EstimatorParams,
        los_output: str | None = None,
        bearing_output: str | None = None,
    ) -> GimbalModel:
        """The model around any torque-to-rate LTI system: see :func:`gimbalstab.model.lti_plant.gimbal_model_from_lti`."""
        from gimbalstab.model.lti_plant import gimbal_model_from_lti  # that module builds on this one

        return gimbal_model_from_lti(
            sys, gyro=gyro, actuator=actuator, estimator=estimator, los_output=los_output, bearing_output=bearing_output
        )

    def plant(self) -> ContinuousSS:
        """The frictionless truth plant from u (V) to ``[LOS rate, gyro rate]`` (rad/s)."""
        t = self.truth
        return ContinuousSS(A=t.A, B=t.B * self.torque_gain, C=t.C, D=t.D)

    def to_control(self) -> Any:
        """:meth:`plant` as a python-control ``StateSpace`` (continuous), its signals and states named.

        Examples
        --------
        >>> from gimbalstab.config import load_scenario
        >>> s = load_scenario()
        >>> g = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator).to_control()
        >>> g.output_labels, g.nstates
        (['los_rate', 'gyro_rate'], 5)
        """
        return self.plant().to_control(
            inputs=["u"], outputs=["los_rate", "gyro_rate"], states=self.states.names[: self.states.truth_size]
        )


def build_model(
    *, gimbal: GimbalParams, gyro: GyroParams, actuator: ActuatorParams, estimator: EstimatorParams
) -> GimbalModel:
    """Assemble the continuous model from its blocks, or around ``gimbal.lti`` when the gimbal has one.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> s = load_scenario()
    >>> m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    >>> m.design.A.shape, m.states.names[m.states.gyro_rate]
    ((6, 6), 'gyro_rate')
    """
    if gimbal.lti is not None:  # the path as one LTI model ([gimbal.lti]), not the blocks
        A, B, C, D = gimbal.lti.matrices()
        row = gimbal.lti.bearing_index
        return GimbalModel.from_lti(
            ContinuousSS(A=A, B=B, C=C, D=D), gyro=gyro, actuator=actuator, estimator=estimator,
            los_output=f"y[{gimbal.lti.los_index}]", bearing_output=None if row is None else f"y[{row}]",
        )
    body = rigid_body_with_modes(gimbal)
    names = ["los_rate"] + [f"mode_{i + 1}_{s}" for i in range(len(gimbal.modes)) for s in ("p", "q")]
    bearing = np.zeros(body.A.shape[0])
    bearing[0] = 1.0
    for i, mode in enumerate(gimbal.modes):  # mode i's rate is -q_i / w_i^2
        bearing[2 + 2 * i] = 1.0 / mode.frequency**2
    return assemble(body, body_names=tuple(names), bearing=bearing, gyro=gyro, actuator=actuator, estimator=estimator)


def scenario_model(scenario: Scenario) -> GimbalModel:
    """:func:`build_model` of a scenario's gimbal, gyro, actuator and estimator tables."""
    return build_model(gimbal=scenario.gimbal, gyro=scenario.gyro, actuator=scenario.actuator,
                       estimator=scenario.estimator)


def assemble(
    body: ContinuousSS,
    *,
    body_names: tuple[str, ...],
    bearing: Array | None,
    gyro: GyroParams,
    actuator: ActuatorParams,
    estimator: EstimatorParams,
) -> GimbalModel:
    """The gimbal model around a torque-to-LOS-rate ``body`` whose state 0 is the LOS rate.

    ``bearing`` is the rigid-body rate's row over the body's states (None when unknown);
    the gyro, the amplifier (with its electrical pole, if any) and the friction state are
    added here, the same for every body.
    """
    nb = body.A.shape[0]
    names = list(body_names)
    kckt, w_e = actuator.torque_gain, actuator.electrical_pole

    # Truth plant: the body in series with the gyro (whose input is the LOS rate, the body's output).
    if gyro.model == "second_order":
        sensor = rate_gyro(gyro)
        n = nb + 2
        A_t = np.zeros((n, n))
        A_t[:nb, :nb] = body.A
        A_t[nb:, nb:] = sensor.A
        A_t[nb:, :nb] = sensor.B @ body.C
        gyro_index = nb
        names += ["gyro_rate", "gyro_rate_dot"]
    else:
        n, A_t, gyro_index = nb, body.A.copy(), 0
    bearing_torque = np.zeros(n)
    bearing_torque[:nb] = body.B[:, 0]
    motor = None
    if w_e > 0.0:  # the motor torque T_m' = w_e (K_c K_T u - T_m) drives the body: net torque T_m - T_f
        motor, n = n, n + 1
        A_m = np.zeros((n, n))
        A_m[:motor, :motor] = A_t
        A_m[:motor, motor] = bearing_torque
        A_m[motor, motor] = -w_e
        A_t, bearing_torque = A_m, np.append(bearing_torque, 0.0)
        names.append("motor_torque")
    B_t = np.zeros((n, 1))
    if motor is None:
        B_t[:, 0] = bearing_torque
    else:
        B_t[motor, 0] = w_e
    C_t = np.zeros((2, n))
    C_t[0, 0] = 1.0
    C_t[1, gyro_index] = 1.0
    truth = ContinuousSS(A=A_t, B=B_t, C=C_t, D=np.zeros((2, 1)))

    # Design model: add the friction state, entering as torque -T_f (docs/model.md).
    tau = estimator.friction_time_constant
    A_d = np.zeros((n + 1, n + 1))
    A_d[:n, :n] = A_t
    A_d[:n, n] = -bearing_torque
    A_d[n, n] = 0.0 if np.isinf(tau) else -1.0 / tau
    Bu = np.append(kckt * B_t[:, 0], 0.0)
    Dw = np.zeros(n + 1)
    Dw[n] = 1.0
    C_d = np.zeros((1, n + 1))
    C_d[0, gyro_index] = -gyro.error_gain * gyro.scale_factor
    design = ContinuousSS(A=A_d, B=np.column_stack([Bu, Dw]), C=C_d, D=np.zeros((1, 2)))

    states = StateMap(
        names=(*names, "friction"),
        los_rate=0,
        gyro_rate=gyro_index,
        friction=n,
        regulated=tuple(range(nb)) + (() if motor is None else (motor,)),
        bearing=None if bearing is None else np.append(bearing, np.zeros(n - nb)),
        motor_torque=motor,
    )
    return GimbalModel(
        design=design,
        truth=truth,
        states=states,
        torque_gain=kckt,
        error_gain=gyro.error_gain,
        scale_factor=gyro.scale_factor,
        bearing_torque=bearing_torque,
    )
