"""The truth plant as the simulator advances it: exact ZOH substeps plus the disturbances."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gimbalstab.errors import SimulationError
from gimbalstab.model.basegyro import BaseGyroFeedforward
from gimbalstab.model.basemotion import BaseMotionModel, base_motion_model
from gimbalstab.model.friction import FrictionLaw, friction_law
from gimbalstab.model.gyro import InertialGyro, gyro_noise_model
from gimbalstab.model.lti import delay_lag, zoh
from gimbalstab.model.noise import WhiteGyroNoise
from gimbalstab.model.plant import GimbalModel, scenario_model
from gimbalstab.params import Scenario

Array = np.ndarray

#: A delay within this fraction of a substep of a substep boundary switches on that boundary.
SWITCH_TOLERANCE = 1e-9


@dataclass(frozen=True)
class DelaySplit:
    """The substep that holds the control switch at t_k + delta, cut into two exact ZOH pieces.

    Over substep ``index`` (of length h) the plant sees u_{k-1} for the first r s and u_k
    for the remaining h - r s: x' = Phi_after (Phi_before x + Gamma_before (K_c K_T u_{k-1} - T_f))
    + Gamma_after (K_c K_T u_k - T_f), with T_f held over the whole substep. Behind an
    electrical pole each piece adds its ``Gamma_amp`` column times K_c K_T u (see :class:`SampledPlant`).

    Attributes
    ----------
    index
        The substep (0 <= index < substeps) that contains t_k + delta.
    before
        r, s: the length of the first piece (0 < r < h).
    Phi_before, Gamma_before
        ZOH of the truth plant over r s.
    Phi_after, Gamma_after
        ZOH of the truth plant over h - r s.
    """

    index: int
    before: float  # s
    Phi_before: Array
    Gamma_before: Array
    Phi_after: Array
    Gamma_after: Array
    Gamma_amp_before: Array
    Gamma_amp_after: Array


@dataclass(frozen=True)
class SubstepMap:
    """The truth plant's exact ZOH over one interval: x' = Phi x + Gamma (K_c K_T u - T_f) + Gamma_amp K_c K_T u."""

    Phi: Array
    Gamma: Array  # per in-oz of net torque at the bearing
    Gamma_amp: Array  # the commanded torque's column less Gamma: zero without an electrical pole


def substep_map(model: GimbalModel, h: float) -> SubstepMap:
    """:class:`SubstepMap` of ``model`` over ``h`` s, from :func:`gimbalstab.model.lti.zoh`.

    Without an electrical pole u and the friction enter through one column, and the map is
    the ZOH of the one-input truth plant, so ``Gamma_amp`` is exactly zero.
    """
    if not model.has_electrical_pole:
        d = zoh(model.truth, h)
        return SubstepMap(Phi=d.A.copy(), Gamma=d.B[:, 0].copy(), Gamma_amp=np.zeros(d.A.shape[0]))
    d = zoh(model.truth_inputs(), h)  # columns: per in-oz of K_c K_T u, per in-oz at the bearing
    return SubstepMap(Phi=d.A.copy(), Gamma=d.B[:, 1].copy(), Gamma_amp=d.B[:, 0] - d.B[:, 1])


def delay_switch(delay: float, *, period: float, substeps: int) -> tuple[int, float]:
    """Where the control switch t_k + delta falls in the substep grid: (substep j_s, offset r in s).

    Substeps j < j_s see u_{k-1} and substeps j > j_s see u_k; r = 0 means the switch is on
    the boundary at the start of substep j_s (which then sees u_k), so j_s = substeps at
    delta = T. A delay within :data:`SWITCH_TOLERANCE` substeps of a boundary is on it.

    Examples
    --------
    >>> delay_switch(0.0025, period=0.0025, substeps=64)
    (64, 0.0)
    >>> j, r = delay_switch(0.001, period=0.0025, substeps=64)
    >>> j, round(r / (0.0025 / 64), 6)
    (25, 0.6)
    """
    if not 0.0 <= delay <= period:
        raise SimulationError(f"sampling.delay must lie in [0, T] = [0, {period}] s, found {delay!r}")
    h = period / substeps
    q = delay / h
    nearest = round(q)
    if abs(q - nearest) <= SWITCH_TOLERANCE:
        return min(int(nearest), substeps), 0.0
    j = int(math.floor(q))
    return j, delay - j * h


def delay_split(model: GimbalModel, *, delay: float, period: float, substeps: int) -> DelaySplit | None:
    """The split substep for a computation delay, or None when the switch is on a substep boundary.

    Both pieces are exact ZOH maps from :func:`substep_map`.
    """
    j, r = delay_switch(delay, period=period, substeps=substeps)
    if r == 0.0:
        return None
    h = period / substeps
    a, b = substep_map(model, r), substep_map(model, h - r)
    return DelaySplit(index=j, before=r, Phi_before=a.Phi, Gamma_before=a.Gamma, Phi_after=b.Phi,
                      Gamma_after=b.Gamma, Gamma_amp_before=a.Gamma_amp, Gamma_amp_after=b.Gamma_amp)


def stick_drive_weight(plant: SampledPlant) -> float:
    """Weight w of u in the drive a stick torque sees over an unsplit substep: 1 + c . Gamma_amp / c . Gamma.

    The substep map x' = Phi x + Gamma (b u - T_f) + Gamma_amp b u makes the relative rate
    c . x' that of x' = Phi x + Gamma (b w u - T_f), so the stick torque of
    :func:`gimbalstab.model.friction.stick_torque` is exact for the drive torque b w u
    (w = 1 without an electrical pole).
    """
    c = plant.relative_rate
    cg = float(c @ plant.Gamma)
    return 1.0 if cg == 0.0 else 1.0 + float(c @ plant.Gamma_amp) / cg


def split_drive_weights(plant: SampledPlant) -> tuple[float, float]:
    """Weights (w_b, w_a) of u_{k-1} and u_k in the drive a stick torque sees over the split substep.

    Over the split substep x' = Phi x + G_b (b u_{k-1} - T_f) + G_a (b u_k - T_f), with
    G_b = Phi_after Gamma_before and G_a = Gamma_after (G_b + G_a = Gamma). The stick torque
    of :func:`gimbalstab.model.friction.stick_torque` is exact for the drive torque
    b (w_b u_{k-1} + w_a u_k), w = c . G / c . Gamma, with c the relative-rate row. Behind an
    electrical pole G_b and G_a also hold the pieces' Gamma_amp columns.
    """
    sp = plant.split
    if sp is None:
        raise SimulationError("split_drive_weights: the plant has no split substep")
    c = plant.relative_rate
    cg = float(c @ plant.Gamma)
    if cg == 0.0:
        return 0.0, 1.0
    before, after = sp.Gamma_before + sp.Gamma_amp_before, sp.Gamma_after + sp.Gamma_amp_after
    return float(c @ (sp.Phi_after @ before)) / cg, float(c @ after) / cg


@dataclass(frozen=True)
class SampledPlant:
    """Everything the loop needs to advance the gimbal between controller samples.

    Attributes
    ----------
    Phi, Gamma
        ZOH of the truth plant over one substep: x' = Phi x + Gamma (K_c K_T u - T_f) + Gamma_amp K_c K_T u.
    Gamma_amp
        Behind an electrical pole, the commanded torque's ZOH column less Gamma (the friction's
        column at the torque sum); all zeros without one (:func:`substep_map`).
    torque_gain
        K_c K_T, in-oz/V.
    error_gain, scale_factor
        z = error_gain (cmd - scale_factor gyro_rate) + v.
    period, substeps
        Controller sample period T (s) and plant substeps per sample.
    friction
        The friction law (:mod:`gimbalstab.model.friction`), or None for a frictionless plant.
        It is stepped once per substep with the relative rate held over it.
    base_motion
        The base-rate generator (:mod:`gimbalstab.model.basemotion`; ``generate(n, rng)``
        gives the base rate at the substep starts), or None for a still base.
    gyro_noise
        The gyro model (:mod:`gimbalstab.model.gyro`): z_k = error_gain (cmd_k - scale_factor
        measure(gyro_rate_k, rate_error_k)) + voltage_k; None for a noiseless gyro.
    delay
        The loop's delay, s (>= 0; the computation delay plus the measurement's transport
        delay, :attr:`gimbalstab.params.Scenario.loop_delay`): u_k, computed at t_k, reaches
        the plant at t_k + delay; before that the previous controls are still applied
        (u_{k<0} = 0). With delay = L T + r (:func:`delay_lag`) sample k sees u_{k-L-1}, then
        u_{k-L} from r s into it.
    lag
        L of :func:`delay_lag`: whole samples of delay (0 for a delay up to T).
    switch_substep
        j_s of :func:`delay_switch` for r: substeps j < j_s see u_{k-L-1}, substeps j >= j_s see u_{k-L}
        (except a split substep j_s, which sees both).
    split
        The split substep when t_k + delta is not on a substep boundary, else None.
    relative_rate
        Row c over the truth states: the friction sees c . x - base rate (rad/s), from
        :meth:`gimbalstab.model.plant.StateMap.relative_rate`.
    gyro_rate
        Index of the truth state the gyro reads (its rate output); the LOS rate is state 0.
    base_gyro
        The base-rate gyro and its friction feed-forward (docs/base-sensor.md), or None (off).
    """

    Phi: Array
    Gamma: Array
    torque_gain: float
    error_gain: float
    scale_factor: float
    period: float
    substeps: int
    friction: FrictionLaw | None
    base_motion: BaseMotionModel | None
    gyro_noise: WhiteGyroNoise | InertialGyro | None
    delay: float = 0.0  # s
    switch_substep: int = 0
    split: DelaySplit | None = None
    relative_rate: Array = field(default_factory=lambda: np.zeros(0))
    gyro_rate: int = 0
    Gamma_amp: Array = field(default_factory=lambda: np.zeros(0))
    lag: int = 0
    base_gyro: BaseGyroFeedforward | None = None

    @property
    def has_electrical_pole(self) -> bool:
        """Whether u reaches the plant through a column of its own (``Gamma_amp`` not all zero)."""
        return bool(np.any(self.Gamma_amp))

    @property
    def relative_rate_is_los(self) -> bool:
        """Whether c is the LOS rate x1 alone (the loop then reads x1 itself)."""
        c = self.relative_rate
        return bool(c[0] == 1.0 and not np.any(c[1:]))

    def __post_init__(self) -> None:
        if len(self.relative_rate) == 0:  # the LOS rate, state 0
            object.__setattr__(self, "relative_rate", np.eye(self.Phi.shape[0])[0])
        if len(self.Gamma_amp) == 0:  # no electrical pole
            object.__setattr__(self, "Gamma_amp", np.zeros(self.Phi.shape[0]))
        if np.shape(self.Gamma_amp) != (self.Phi.shape[0],):
            raise SimulationError(
                f"SampledPlant.Gamma_amp must have shape ({self.Phi.shape[0]},), found {np.shape(self.Gamma_amp)}"
            )
        if not 0 <= self.gyro_rate < self.Phi.shape[0]:
            raise SimulationError(f"SampledPlant.gyro_rate must index a state of Phi, found {self.gyro_rate}")
        if np.shape(self.relative_rate) != (self.Phi.shape[0],):
            raise SimulationError(
                f"SampledPlant.relative_rate must have shape ({self.Phi.shape[0]},), found {np.shape(self.relative_rate)}"
            )
        lag, rest = delay_lag(self.delay, period=self.period)
        j, r = delay_switch(rest, period=self.period, substeps=self.substeps)
        if lag != self.lag or j != self.switch_substep or (r == 0.0) != (self.split is None):
            raise SimulationError(
                f"SampledPlant: delay = {self.delay} s needs switch_substep = {j} and "
                f"{'no split' if r == 0.0 else 'a split substep'}, lag = {lag}; build the plant with sampled_plant()"
            )
        if self.split is not None and self.split.index != j:
            raise SimulationError(f"SampledPlant: the split substep must be {j}, found {self.split.index}")


def sampled_plant(
    scenario: Scenario,
    *,
    friction: bool = True,
    base_motion: bool = True,
    gyro_noise: bool = True,
    model: GimbalModel | None = None,
    base_gyro: bool = True,
) -> SampledPlant:
    """The scenario's truth plant at its substep length, with the chosen disturbances on.

    ``model`` replaces the plant that the scenario's gimbal, gyro and actuator tables
    describe (e.g. one from :meth:`gimbalstab.model.GimbalModel.from_lti`); the rest of the
    scenario (friction, base motion, gyro noise, sampling) still applies.

    It carries the configured friction law (``[friction] law``) on the configured relative
    rate (``relative_rate``), the configured base-motion model (``[base_motion] model``),
    the configured gyro model (``[gyro_noise] model``), the loop delay
    ``sampling.delay + gyro.transport_delay`` (see :class:`SampledPlant`) and, when
    ``base_gyro.enabled`` (and ``base_gyro``), the base gyro's feed-forward.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> p = sampled_plant(load_scenario())
    >>> p.Phi.shape, p.gyro_rate
    ((5, 5), 3)
    """
    if model is None:
        model = scenario_model(scenario)
    T, n, delay = scenario.sampling.period, scenario.sampling.substeps, scenario.loop_delay
    lag, rest = delay_lag(delay, period=T)
    h = T / n
    d = substep_map(model, h)
    return SampledPlant(
        Phi=d.Phi,
        Gamma=d.Gamma,
        Gamma_amp=d.Gamma_amp,
        torque_gain=model.torque_gain,
        error_gain=model.error_gain,
        scale_factor=model.scale_factor,
        period=T,
        substeps=n,
        friction=friction_law(scenario.friction) if friction else None,
        base_motion=base_motion_model(scenario.base_motion, substep=h) if base_motion else None,
        gyro_noise=gyro_noise_model(scenario.gyro_noise) if gyro_noise else None,
        delay=delay,
        lag=lag,
        switch_substep=delay_switch(rest, period=T, substeps=n)[0],
        split=delay_split(model, delay=rest, period=T, substeps=n),
        relative_rate=model.states.relative_rate(scenario.friction.relative_rate),
        gyro_rate=model.states.gyro_rate,
        base_gyro=(BaseGyroFeedforward.from_scenario(scenario, scale_factor=model.scale_factor,
                                                     torque_gain=model.torque_gain)
                   if base_gyro and scenario.base_gyro.enabled else None),
    )
