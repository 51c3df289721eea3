"""A gimbal from any torque-to-rate LTI model: python-control, scipy.signal, or our own system.

The model is a continuous system from torque (in-oz) to one or more rates (rad/s), with a
rigid-body pole at s = 0 (a gimbal on bearings is free to turn). One output is the LOS
rate that the gyro reads and the regulator weighs; another may be the rigid-body
(bearing) rate that a friction law can see. The friction torque enters where the motor
torque does, so the torque input carries both. The realisation is changed to coordinates
in which state 0 is the LOS rate and the rigid-body motion moves state 0 alone, as in the
physical-block model (docs/model.md), so the paper's design (eq. 16, the command gain
g1 / K_G) means the same thing for both.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from gimbalstab.errors import ConfigError
from gimbalstab.model.lti import ContinuousSS
from gimbalstab.model.plant import GimbalModel, assemble
from gimbalstab.params import ActuatorParams, EstimatorParams, GyroParams
from gimbalstab.params_gimbal import rigid_body_poles

Array = np.ndarray


def _matrices(sys: Any) -> tuple[Array, Array, Array, Array, list[str]]:
    """(A, B, C, D, output names) of a continuous python-control, scipy.signal or gimbalstab system."""
    if isinstance(sys, ContinuousSS):
        return sys.A, sys.B, sys.C, sys.D, [f"y[{i}]" for i in range(sys.C.shape[0])]
    module = type(sys).__module__.split(".")[0]
    if module == "control":
        import control

        if sys.dt not in (0, None):
            raise ConfigError(f"must be a continuous-time system, found dt = {sys.dt}", key="from_lti")
        if sys.ninputs != 1:
            raise ConfigError(f"must have one input, the torque (in-oz); found {sys.ninputs} inputs", key="from_lti")
        try:
            ss = control.ss(sys)
        except NotImplementedError:
            raise ConfigError("give a transfer function with several outputs as a state-space model "
                              "(python-control converts it only with slycot)", key="from_lti") from None
        except ValueError as exc:
            raise ConfigError(f"must be a proper torque-to-rate model ({exc})", key="from_lti") from None
        return np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C), np.asarray(ss.D), list(ss.output_labels)
    if module == "scipy" and hasattr(sys, "to_ss"):
        if getattr(sys, "dt", None) is not None:
            raise ConfigError(f"must be a continuous-time system, found dt = {sys.dt}", key="from_lti")
        try:
            ss = sys.to_ss()
        except ValueError as exc:
            raise ConfigError(f"must be a proper torque-to-rate model ({exc})", key="from_lti") from None
        return ss.A, ss.B, ss.C, ss.D, [f"y[{i}]" for i in range(np.shape(ss.C)[0])]
    raise ConfigError(
        f"must be a python-control or scipy.signal LTI system or a ContinuousSS, found {type(sys).__name__}",
        key="from_lti",
    )


def _output(names: list[str], name: str | None, what: str) -> int:
    if name is None:
        if len(names) != 1:
            raise ConfigError(f"the model has {len(names)} outputs ({', '.join(names)}): name the {what}", key=what)
        return 0
    if name not in names:
        raise ConfigError(f"no output named {name!r}; the model's outputs are {', '.join(names)}", key=what)
    return names.index(name)


def _real_modal(A: Array, B: Array, C: Array) -> tuple[Array, Array, Array]:
    """The system in real modal form (a 1x1 or 2x2 block per pole) when its poles are distinct.

    A transfer function's state space (companion form) spans many decades and is badly
    conditioned; the modal form is not. With repeated poles the system is returned as given.
    """
    lam, V = np.linalg.eig(A)
    cols = []
    for i in np.argsort(np.abs(lam)):
        if abs(lam[i].imag) <= 1e-12 * max(1.0, abs(lam[i])):
            cols.append(V[:, i].real)
        elif lam[i].imag > 0:
            cols += [V[:, i].real, V[:, i].imag]
    if len(cols) != A.shape[0]:
        return A, B, C
    M = np.column_stack(cols)
    if not np.linalg.cond(M) < 1e10:
        return A, B, C
    return np.linalg.solve(M, A @ M), np.linalg.solve(M, B), C @ M


def _rigid_body_coordinates(A: Array, c: Array) -> tuple[Array, Array]:
    """T and T^-1 with (T x)_0 = c . x and T v = e_0 for the rigid-body direction v (A v = 0, c . v = 1)."""
    lam = np.linalg.eigvals(A)
    if np.count_nonzero(rigid_body_poles(lam)) != 1:
        raise ConfigError(
            "needs exactly one rigid-body pole at s = 0 (a gimbal on bearings integrates torque into rate); "
            f"found poles {', '.join(f'{p:.4g}' for p in np.sort_complex(lam))}",
            key="from_lti",
        )
    v = np.linalg.svd(A)[2][-1]  # A v = 0
    cv = float(c @ v)
    if not abs(cv) > 1e-12 * float(np.linalg.norm(c)):
        raise ConfigError("the rigid-body motion does not show in the LOS-rate output", key="los_output")
    v = v / cv
    N = scipy.linalg.null_space(v[None, :])  # the other coordinates vanish on the rigid-body motion
    T = np.vstack([c, N.T])
    return T, np.linalg.inv(T)


def gimbal_model_from_lti(
    sys: Any,
    *,
    gyro: GyroParams,
    actuator: ActuatorParams,
    estimator: EstimatorParams,
    los_output: str | None = None,
    bearing_output: str | None = None,
) -> GimbalModel:
    """The gimbal model around a torque (in-oz) to rate (rad/s) LTI system.

    Parameters
    ----------
    sys
        A continuous python-control ``StateSpace`` or ``TransferFunction``, a scipy.signal
        ``lti`` system, or a :class:`~gimbalstab.model.lti.ContinuousSS`: one input (the
        torque), strictly proper, with one pole at s = 0.
    gyro, actuator, estimator
        The blocks around it, as in :func:`gimbalstab.model.build_model`.
    los_output
        The name of the LOS-rate output (python-control's output label, or ``"y[i]"``);
        may be omitted when the system has one output.
    bearing_output
        The name of a rigid-body (bearing) rate output, for friction laws that see it.

    Raises
    ------
    ConfigError
        A system that is not single-input, not strictly proper or not continuous, has no
        pole at s = 0, or lacks a named output.

    Examples
    --------
    >>> import scipy.signal
    >>> from gimbalstab.config import load_scenario
    >>> s = load_scenario()
    >>> body = scipy.signal.TransferFunction([1.0], [7.34, 0.0])  # a rigid body, 1/(J s)
    >>> m = gimbal_model_from_lti(body, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    >>> m.states.names
    ('los_rate', 'gyro_rate', 'gyro_rate_dot', 'friction')
    """
    A, B, C, D, names = _matrices(sys)
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    if D.shape[1] != 1:
        raise ConfigError(f"must have one input, the torque (in-oz); found {D.shape[1]} inputs", key="from_lti")
    if np.any(D != 0.0):  # before the states: a realisation may cancel s / s down to a D alone
        raise ConfigError("must be strictly proper (D = 0): a rate cannot follow a torque step at once", key="from_lti")
    if A.shape[0] == 0:
        raise ConfigError("must have at least one state (the rigid body)", key="from_lti")
    if B.shape[1] != 1:
        raise ConfigError(f"must have one input, the torque (in-oz); found {B.shape[1]} inputs", key="from_lti")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
        raise ConfigError("must have finite matrices", key="from_lti")
    los = _output(names, los_output, "los_output")
    bearing = None if bearing_output is None else _output(names, bearing_output, "bearing_output")
    A, B, C = _real_modal(A, B, C)
    T, T_inv = _rigid_body_coordinates(A, C[los])
    A_r, B_r, C_r = T @ A @ T_inv, T @ B, C @ T_inv
    A_r[:, 0] = 0.0  # A v = 0 exactly: the rigid body integrates
    # Balance the other states among themselves (x <- S^-1 x, S diagonal with S_00 = 1, so state 0
    # stays the LOS rate): a realisation whose entries span many decades makes the Riccati solvers'
    # rank tests fail. The rigid body's row and column stay out of it: round-off in them (a column
    # of 1e-30s) would set the scales.
    S = np.ones(A.shape[0])
    if A.shape[0] > 1:
        S[1:] = scipy.linalg.matrix_balance(A_r[1:, 1:], permute=False, separate=True)[1][0]
    A_r, B_r, C_r = A_r * (S[None, :] / S[:, None]), B_r / S[:, None], C_r * S[None, :]
    c_los = np.zeros(A.shape[0])
    c_los[0] = 1.0
    body = ContinuousSS(A=A_r, B=B_r, C=c_los[None, :], D=np.zeros((1, 1)))
    body_names = ("los_rate", *(f"lti_{i}" for i in range(1, A.shape[0])))
    return assemble(
        body,
        body_names=body_names,
        bearing=None if bearing is None else C_r[bearing],
        gyro=gyro,
        actuator=actuator,
        estimator=estimator,
    )
