"""Frozen, typed parameter containers, validated on construction.

These are pure data. They carry the physical parameters of the brassboard
(Table I of Li, Hullender and DiRenzo, 1998), the design weights and the
simulation conventions (docs/model.md). Units are in the field comments.
Errors name the field; the config layer adds the TOML table in front of it.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from dataclasses import dataclass, field
from typing import Any

from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params_gimbal import GimbalParams, LtiBodyParams, ModeParams  # noqa: F401  (re-exported)
from gimbalstab.params_library import (
    BASE_MOTION_MODELS,
    BaseGyroParams,
    DahlParams,
    FRICTION_LAWS,
    GYRO_NOISE_MODELS,
    InertialGyroParams,
    KarnoppParams,
    LuGreParams,
    MonitorParams,
    PsdTableParams,
    RELATIVE_RATES,
    RecordedParams,
    SinusoidsParams,
    StribeckParams,
    ViscousFrictionParams,
    check_finite,
    nonnegative,
    one_of,
    positive,
)


#: Most plant substeps per controller sample: T/4096 resolves far more than any mode below Nyquist.
MAX_SUBSTEPS = 4096
#: Most memory one simulated run may keep, bytes: its per-sample signals and its base-rate record.
MAX_RUN_BYTES = 4 * 2**30
#: Longest loop delay (sampling.delay + gyro.transport_delay) modelled, in samples. Each whole sample of delay
#: adds a past control as a state of every design and of the loop, and 100 samples lie far below any stabilised
#: gimbal's bandwidth (a loop that waits a tenth of a second or more before it can react).
MAX_DELAY_SAMPLES = 100
#: Bytes a run keeps per sample at most: ten float64 signals, and the base rate at every substep.
BYTES_PER_SAMPLE = 80
BYTES_PER_SUBSTEP = 8

#: Rate gyro models of :class:`GyroParams`.
GYRO_MODELS = ("second_order", "ideal")


@dataclass(frozen=True, kw_only=True)
class GyroParams:
    """Rate gyro with scale factor K_G, read through the x10 error amplifier.

    ``model = "second_order"`` (the brassboard): w_g^2 / (s^2 + 2 zeta_g w_g s + w_g^2) from the
    LOS rate to the gyro's rate; ``"ideal"``: the gyro reads the LOS rate itself, and
    ``frequency_hz`` and ``damping`` are not used. ``transport_delay`` tau delays the
    measurement: z_k reads the gyro at t_k - tau (docs/model.md: the loop runs it as tau more
    computation delay).
    """

    frequency_hz: float  # w_g / (2 pi), Hz
    damping: float  # zeta_g, dimensionless
    scale_factor: float  # K_G, V/(rad/s)
    error_gain: float  # the 10 of eq. (3), V/V
    model: str = "second_order"  # one of GYRO_MODELS
    transport_delay: float = 0.0  # tau, s, >= 0: pure delay of the measurement

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "frequency_hz", "damping", "scale_factor", "error_gain")
        nonnegative(self, "transport_delay")
        one_of(self, "model", GYRO_MODELS)

    @property
    def frequency(self) -> float:
        """w_g, rad/s."""
        return 2.0 * math.pi * self.frequency_hz


@dataclass(frozen=True, kw_only=True)
class ActuatorParams:
    """Power amplifier and torque motor: torque = K_c K_T u, with |u| <= saturation.

    With an electrical pole w_e = 2 pi ``electrical_pole_hz`` the motor torque lags:
    T_m' = w_e (K_c K_T u - T_m); 0 (the default) is no lag, T_m = K_c K_T u.
    """

    amplifier_gain: float  # K_c, A/V
    torque_constant: float  # K_T, in-oz/A
    saturation: float  # u_max, V
    electrical_pole_hz: float = 0.0  # Hz, amplifier/motor electrical pole; 0 for none

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "amplifier_gain", "torque_constant", "saturation")
        nonnegative(self, "electrical_pole_hz")

    @property
    def electrical_pole(self) -> float:
        """w_e, rad/s (0 for no electrical pole)."""
        return 2.0 * math.pi * self.electrical_pole_hz

    @property
    def torque_gain(self) -> float:
        """K_c K_T, in-oz/V."""
        return self.amplifier_gain * self.torque_constant


@dataclass(frozen=True, kw_only=True)
class FrictionParams:
    """Bearing friction: the law named by ``law``, at Coulomb level T_o, on the chosen relative rate.

    The default law is the smoothed Coulomb T_f = T_o clip((x1 - base_rate)/eps, -1, 1)
    (docs/model.md). Every law shares T_o as its Coulomb level; the others' extra
    parameters are in their own sub-tables: a field each for the six laws of
    ``FRICTION_LAWS``, and ``tables`` for any law added to the registry of
    :mod:`gimbalstab.model.friction.registry`. :meth:`table` reads either. Every sub-table
    is range-checked; the checks against T_o (a sub-table's ``check_friction``, e.g.
    breakaway >= T_o) apply to the selected law only.
    """

    coulomb_torque: float  # T_o, in-oz
    smoothing_rate: float  # eps, rad/s
    law: str = "coulomb"  # one of FRICTION_LAWS or of the names in ``tables``
    relative_rate: str = "los"  # "los": LOS rate - base (Fig. 1); "bearing": rigid-body rate - base
    coulomb_viscous: ViscousFrictionParams = field(default_factory=ViscousFrictionParams)
    stribeck: StribeckParams = field(default_factory=StribeckParams)
    dahl: DahlParams = field(default_factory=DahlParams)
    lugre: LuGreParams = field(default_factory=LuGreParams)
    karnopp: KarnoppParams = field(default_factory=KarnoppParams)
    # (name, sub-table) of each law beyond FRICTION_LAWS; written as [friction.<name>]
    tables: tuple[tuple[str, object], ...] = field(default=(), metadata={"law_tables": True})

    def __post_init__(self) -> None:
        check_finite(self)
        nonnegative(self, "coulomb_torque")
        positive(self, "smoothing_rate")
        one_of(self, "law", FRICTION_LAWS + tuple(name for name, _ in self.tables))
        one_of(self, "relative_rate", RELATIVE_RATES)
        check = getattr(self.table(self.law), "check_friction", None)
        if check is not None:
            check(law=self.law, coulomb_torque=self.coulomb_torque)

    def table(self, law: str) -> object | None:
        """The ``[friction.<law>]`` sub-table of ``law``; None for a law without one (``coulomb``)."""
        for name, table in self.tables:
            if name == law:
                return table
        return getattr(self, law) if law in FRICTION_LAWS and law != "coulomb" else None


@dataclass(frozen=True, kw_only=True)
class BaseMotionParams:
    """The base rate: ``model`` names the generator; ``"shaped"`` (the default) is eq. (17).

    Eq. (17): K_f s^2 (tau_1 s + 1) / ((s^2/w1^2 + 2 z1 s/w1 + 1)(s^2/w2^2 + 2 z2 s/w2 + 1)).
    """

    gain: float  # K_f, rad/s per unit drive
    lead_time_constant: float  # tau_1, s
    frequency1_hz: float  # w_n1 / (2 pi), Hz
    damping1: float  # zeta_1
    frequency2_hz: float  # w_n2 / (2 pi), Hz
    damping2: float  # zeta_2
    drive_psd: float  # two-sided PSD of the white drive w_b, 1/Hz
    model: str = "shaped"  # one of BASE_MOTION_MODELS
    psd_table: PsdTableParams = field(default_factory=PsdTableParams)
    sinusoids: SinusoidsParams = field(default_factory=SinusoidsParams)
    recorded: RecordedParams = field(default_factory=RecordedParams)

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "frequency1_hz", "damping1", "frequency2_hz", "damping2")
        nonnegative(self, "gain", "lead_time_constant", "drive_psd")
        one_of(self, "model", BASE_MOTION_MODELS)
        if self.model == "psd_table" and not self.psd_table.frequency_hz:
            raise ConfigError("a PSD table file is required when base_motion.model = 'psd_table'", key="psd_table.file")
        if self.model == "recorded" and not self.recorded.time:
            raise ConfigError("a record file is required when base_motion.model = 'recorded'", key="recorded.file")


@dataclass(frozen=True, kw_only=True)
class GyroNoiseParams:
    """Gyro noise. ``"white"`` (default): v_k ~ N(0, psd / T) on z, held per sample (eq. 9).

    ``"inertial"`` adds the [gyro_noise.inertial] rate-domain terms to that white noise.
    """

    psd: float  # R, two-sided, V^2/Hz
    model: str = "white"  # one of GYRO_NOISE_MODELS
    inertial: InertialGyroParams = field(default_factory=InertialGyroParams)

    def __post_init__(self) -> None:
        check_finite(self)
        nonnegative(self, "psd")
        one_of(self, "model", GYRO_NOISE_MODELS)


@dataclass(frozen=True, kw_only=True)
class EstimatorParams:
    """Kalman filter model: friction dT_f/dt = -T_f/tau + w, w ~ (0, Q), v ~ (0, R)."""

    process_noise_psd: float  # Q, (in-oz)^2/s
    measurement_noise_psd: float  # R, V^2/Hz
    friction_time_constant: float  # tau, s; inf (the paper's choice) makes T_f a random walk

    def __post_init__(self) -> None:
        check_finite(self, allow_inf=frozenset({"friction_time_constant"}))
        positive(self, "process_noise_psd", "measurement_noise_psd", "friction_time_constant")


@dataclass(frozen=True, kw_only=True)
class RegulatorParams:
    """LQR weights of eq. (14): sum of x1^2 + R_u u^2, plus an optional weight on the modes' rate."""

    control_weight: float  # R_u, (rad/s)^2/V^2
    mode_weight: float = 0.0  # w_m, dimensionless: adds w_m (LOS rate - bearing rate)^2; 0 is the paper's
    control_lowpass_hz: float = 0.0  # f_u, Hz: the cost weighs the input of a low-pass whose output is u; 0: off

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "control_weight")
        nonnegative(self, "mode_weight")
        nonnegative(self, "control_lowpass_hz")


@dataclass(frozen=True, kw_only=True)
class SamplingParams:
    """Controller sample period, plant substeps per sample, and the computation delay.

    The control computed from the measurement at t_k reaches the plant at t_k + delay.
    """

    period: float  # T, s
    substeps: int  # exact ZOH substeps of the continuous plant per sample
    delay: float = 0.0  # delta, s, in [0, T]; the paper's simulation has none
    near_nyquist_warning: bool = True  # warn of a mode or gyro within 20 % of the Nyquist frequency

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "period", "substeps")
        if self.substeps > MAX_SUBSTEPS:
            raise ConfigError(
                f"must be at most {MAX_SUBSTEPS} (each substep is an exact ZOH step, so more resolve nothing "
                f"more), found {self.substeps}",
                key="substeps",
            )
        if not 0.0 <= self.delay <= self.period:
            raise ConfigError(f"must lie in [0, T] = [0, {self.period}] s, found {self.delay!r}", key="delay")

    @property
    def nyquist_hz(self) -> float:
        """1 / (2 T), Hz."""
        return 0.5 / self.period


@dataclass(frozen=True, kw_only=True)
class SimulationParams:
    """Run length, seed and the conventions of statistics and the step test."""

    duration: float  # s
    seed: int  # root of every random stream
    discard: float  # s of start-up excluded from statistics
    step_rate: float  # commanded LOS rate of the step test (Fig. 8), rad/s
    step_duration: float  # s

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "duration", "step_duration")
        nonnegative(self, "discard", "seed")
        if self.discard >= self.duration:
            raise ConfigError(
                f"must be shorter than simulation.duration = {self.duration} s, found {self.discard}",
                key="discard",
            )


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """Everything one study needs: plant, design weights and simulation conventions.

    Construction checks the sample period against the modelled modes: a mode at or
    above Nyquist is an error, a mode within 20 % of Nyquist a :class:`ConfigWarning`.
    """

    gimbal: GimbalParams
    gyro: GyroParams
    actuator: ActuatorParams
    friction: FrictionParams
    base_motion: BaseMotionParams
    gyro_noise: GyroNoiseParams
    estimator: EstimatorParams
    regulator: RegulatorParams
    sampling: SamplingParams
    simulation: SimulationParams = field()
    monitor: MonitorParams = field(default_factory=MonitorParams)  # the LQG's innovation monitor
    base_gyro: BaseGyroParams = field(default_factory=BaseGyroParams)  # off by default (docs/base-sensor.md)

    def __post_init__(self) -> None:
        if self.loop_delay > MAX_DELAY_SAMPLES * self.sampling.period:
            raise ConfigError(
                f"gives a loop delay of {self.loop_delay:g} s with sampling.delay, {self.loop_delay / self.sampling.period:.6g}"
                f" samples of sampling.period = {self.sampling.period:g} s; at most {MAX_DELAY_SAMPLES} samples are "
                "modelled (each adds a state to every design)", key="gyro.transport_delay")
        self.check_run_size()
        self._check_model_library()
        nyquist = self.sampling.nyquist_hz
        lti = self.gimbal.lti is not None
        modes = {f"gimbal.lti (its mode {i})" if lti else f"gimbal.modes[{i}].frequency_hz":
                 m.frequency_hz for i, m in enumerate(self.gimbal.modes)}
        if self.gyro.model == "second_order":
            modes["gyro.frequency_hz"] = self.gyro.frequency_hz
        for key, freq in modes.items():
            if freq > nyquist * (1.0 + 1e-12):
                raise ConfigError(
                    f"Nyquist frequency {nyquist:.4g} Hz is below the mode {key} = {freq:.4g} Hz; "
                    f"need period <= {0.5 / freq:.4g} s, found {self.sampling.period}",
                    key="sampling.period",
                )
            if freq >= nyquist * (1.0 - 1e-12):  # the ZOH model is exact, but the mode is all but invisible
                warnings.warn(
                    f"{key} = {freq:.4g} Hz is at the Nyquist frequency (sampling.period = {self.sampling.period} s): "
                    "its sampled poles meet near -1, so the sampled plant barely sees or moves it (docs/model.md)",
                    ConfigWarning,
                    stacklevel=3,
                )
            elif freq >= 0.8 * nyquist and self.sampling.near_nyquist_warning:
                warnings.warn(
                    f"{key} = {freq:.4g} Hz lies within 20 % of the Nyquist frequency "
                    f"{nyquist:.4g} Hz (sampling.period = {self.sampling.period} s; "
                    "sampling.near_nyquist_warning = false silences this)",
                    ConfigWarning,
                    stacklevel=3,
                )

    @property
    def loop_delay(self) -> float:
        """delta + tau, s: the computation delay and the measurement's transport delay, as one delay of u."""
        return self.sampling.delay + self.gyro.transport_delay

    def run_bytes(self, duration: float | None = None) -> float:
        """What one simulated run keeps at most, bytes (signals and base-rate record).

        The run is ``duration`` s long, ``simulation.duration`` by default.
        """
        samples = (self.simulation.duration if duration is None else duration) / self.sampling.period
        return samples * (BYTES_PER_SAMPLE + BYTES_PER_SUBSTEP * self.sampling.substeps)

    def check_run_size(self, duration: float | None = None) -> None:
        """Refuse a run of ``duration`` s (``simulation.duration`` by default) that would keep more than
        :data:`MAX_RUN_BYTES`, before it starts.

        Raises
        ------
        ConfigError
            Keyed ``sampling.period, simulation.duration``, with the estimate and the longest run that fits.
        """
        duration = self.simulation.duration if duration is None else duration
        need = self.run_bytes(duration)
        if need > MAX_RUN_BYTES:
            longest = MAX_RUN_BYTES / need * duration
            raise ConfigError(
                f"a run of {duration:g} s at sampling.period = {self.sampling.period:g} s with "
                f"{self.sampling.substeps} substeps holds up to about {need / 2**30:.3g} GiB of signals, more than the "
                f"{MAX_RUN_BYTES / 2**30:g} GiB a run may use; at most {longest:.3g} s at this period, found "
                f"{duration:g}",
                key="sampling.period, simulation.duration",
            )

    def _check_model_library(self) -> None:
        """Checks that need two tables: the friction, base-motion and gyro blocks against the plant and run."""
        f, b = self.friction, self.base_motion
        if f.relative_rate == "bearing" and self.gimbal.lti is not None and not self.gimbal.lti.bearing_output:
            raise ConfigError("needs a bearing-rate output of the LTI model: name it with gimbal.lti.bearing_output, "
                              "or use relative_rate = 'los'", key="friction.relative_rate")
        if f.law == "karnopp" and f.relative_rate == "los" and self.gimbal.instant_gain <= 0:
            raise ConfigError(
                "law = 'karnopp' needs relative_rate = 'bearing': the LOS rate responds to bearing torque "
                f"as 1/J + sum of alpha = {self.gimbal.instant_gain:.3g} < 0 over a short "
                "substep (the mode is non-collocated), so no friction torque can stick it",
                key="friction.relative_rate",
            )
        if b.model == "recorded" and b.recorded.span < self.simulation.duration:
            raise ConfigError(
                f"the record is {b.recorded.span:.4g} s long, shorter than simulation.duration = "
                f"{self.simulation.duration} s",
                key="base_motion.recorded.file",
            )
        substep_nyquist = 0.5 * self.sampling.substeps / self.sampling.period
        if b.model == "sinusoids" and max(b.sinusoids.frequencies_hz) >= substep_nyquist:
            raise ConfigError(
                f"must be below the substep Nyquist frequency {substep_nyquist:.4g} Hz, "
                f"found {max(b.sinusoids.frequencies_hz)!r}",
                key="base_motion.sinusoids.frequencies_hz",
            )


_MODE_KEY = re.compile(r"^gimbal\.modes\[(\d+)\]\.(\w+)$")


def mode_key(key: str) -> tuple[int, str] | None:
    """``(i, field)`` of a mode's key path ``gimbal.modes[i].field``; None for any other key.

    Examples
    --------
    >>> mode_key("gimbal.modes[1].frequency_hz"), mode_key("gimbal.inertia")
    ((1, 'frequency_hz'), None)
    """
    hit = _MODE_KEY.match(key)
    return (int(hit.group(1)), hit.group(2)) if hit else None


def with_values(base: Scenario, values: dict[str, Any]) -> Scenario:
    """``base`` with the parameters at the given key paths replaced, validated again.

    The one way a parameter is set by its path (``gyro.damping``, ``gimbal.modes[0].frequency_hz``):
    the sweeps' draws, the self-tuner's drifts and its schedule's grid all use it.

    Raises
    ------
    ConfigError
        Naming the key path, when a value is outside its physical range (a negative
        damping, a mode above Nyquist, ...), or a mode the gimbal does not have.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> import warnings; warnings.simplefilter("ignore")
    >>> s = with_values(load_scenario(), {"gimbal.modes[0].frequency_hz": 120.0, "gyro.damping": 0.6})
    >>> s.gimbal.modes[0].frequency_hz, s.gyro.damping
    (120.0, 0.6)
    """
    tables: dict[str, dict[str, Any]] = {}
    modes: dict[int, dict[str, Any]] = {}
    for key, value in values.items():
        hit = mode_key(key)
        if hit is not None:
            modes.setdefault(hit[0], {})[hit[1]] = value
            continue
        table, _, name = key.partition(".")
        tables.setdefault(table, {})[name] = value
    if modes:
        old = base.gimbal.modes
        new = list(old)
        for i, changes in modes.items():
            if i >= len(old):
                raise ConfigError(f"the gimbal has {len(old)} modes", key=f"gimbal.modes[{i}]")
            try:
                new[i] = dataclasses.replace(old[i], **changes)
            except ConfigError as exc:
                raise exc.with_prefix(f"gimbal.modes[{i}]") from None
        tables.setdefault("gimbal", {})["modes"] = tuple(new)
    replaced = {}
    for table, changes in tables.items():
        try:
            replaced[table] = dataclasses.replace(getattr(base, table), **changes)
        except ConfigError as exc:
            raise exc.with_prefix(table) from None
    return dataclasses.replace(base, **replaced)
