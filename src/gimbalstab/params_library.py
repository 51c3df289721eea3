"""Frozen parameters of the model library: the sub-tables of [friction], [base_motion], [gyro_noise].

A leaf like :mod:`gimbalstab.params`, which holds the tables that select among these.
Errors name the field; the config layer prefixes the table path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from gimbalstab.errors import ConfigError

#: The laws whose sub-tables FrictionParams names; the registry (model.friction.registry) lists all laws.
FRICTION_LAWS = ("coulomb", "coulomb_viscous", "stribeck", "dahl", "lugre", "karnopp")
RELATIVE_RATES = ("los", "bearing")
BASE_MOTION_MODELS = ("shaped", "psd_table", "sinusoids", "recorded")
GYRO_NOISE_MODELS = ("white", "inertial")


def check_finite(obj: object, *, allow_inf: frozenset[str] = frozenset()) -> None:
    """Refuse a NaN, or an infinity outside ``allow_inf``, in any numeric field of a parameter dataclass."""
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        if math.isnan(value) or (math.isinf(value) and f.name not in allow_inf):
            raise ConfigError(f"must be a finite number, found {'NaN' if math.isnan(value) else value}", key=f.name)


def positive(obj: object, *names: str) -> None:
    for name in names:
        if not getattr(obj, name) > 0:
            raise ConfigError(f"must be > 0, found {getattr(obj, name)!r}", key=name)


def nonnegative(obj: object, *names: str) -> None:
    for name in names:
        if not getattr(obj, name) >= 0:
            raise ConfigError(f"must be >= 0, found {getattr(obj, name)!r}", key=name)


def one_of(obj: object, name: str, choices: tuple[str, ...]) -> None:
    value = getattr(obj, name)
    if value not in choices:
        raise ConfigError(f"must be one of {', '.join(choices)}, found {value!r}", key=name)


def _floats(obj: object, *names: str) -> None:
    """Store sequence fields as tuples of finite floats."""
    for name in names:
        values = tuple(float(v) for v in getattr(obj, name))
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"must hold finite numbers, found {values!r}", key=name)
        object.__setattr__(obj, name, values)


def _increasing(obj: object, name: str) -> None:
    values = getattr(obj, name)
    for i in range(1, len(values)):
        if not values[i] > values[i - 1]:
            raise ConfigError(
                f"must be strictly increasing; entry {i} is {values[i]!r} after {values[i - 1]!r}", key=name
            )


def _same_length(obj: object, first: str, *others: str) -> None:
    n = len(getattr(obj, first))
    for name in others:
        if len(getattr(obj, name)) != n:
            raise ConfigError(f"must have as many entries as {first} ({n}), found {len(getattr(obj, name))}", key=name)


def breakaway_at_least(table: object, *, law: str, coulomb_torque: float) -> None:
    """Refuse a breakaway torque T_s below the Coulomb level T_o, keyed ``<law>.breakaway_torque``."""
    ts = getattr(table, "breakaway_torque")
    if ts < coulomb_torque:
        raise ConfigError(f"must be >= friction.coulomb_torque = {coulomb_torque}, found {ts!r}",
                          key=f"{law}.breakaway_torque")


def coulomb_positive(*, law: str, coulomb_torque: float) -> None:
    """Refuse T_o <= 0 for a law that divides by it, keyed ``coulomb_torque``."""
    if not coulomb_torque > 0:
        raise ConfigError(f"must be > 0 for law = {law!r}, found {coulomb_torque!r}", key="coulomb_torque")


@dataclass(frozen=True, kw_only=True)
class ViscousFrictionParams:
    """[friction.coulomb_viscous]: T_f = T_o clip(v/eps, -1, 1) + b v."""

    viscous_coefficient: float = 5.0  # b, in-oz s/rad

    def __post_init__(self) -> None:
        check_finite(self)
        nonnegative(self, "viscous_coefficient")


@dataclass(frozen=True, kw_only=True)
class StribeckParams:
    """[friction.stribeck]: T_f = clip(v/eps) (T_o + (T_s - T_o) exp(-|v/v_s|^delta)) + b v."""

    breakaway_torque: float = 6.705  # T_s >= T_o, in-oz
    stribeck_rate: float = 0.01  # v_s, rad/s
    exponent: float = 2.0  # delta
    viscous_coefficient: float = 5.0  # b, in-oz s/rad

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "breakaway_torque", "stribeck_rate", "exponent")
        nonnegative(self, "viscous_coefficient")

    def check_friction(self, *, law: str, coulomb_torque: float) -> None:
        """The checks against ``[friction]`` when this law is selected: T_s >= T_o."""
        breakaway_at_least(self, law=law, coulomb_torque=coulomb_torque)


@dataclass(frozen=True, kw_only=True)
class DahlParams:
    """[friction.dahl]: dT/dx = sigma |1 - T sgn(v)/T_o|^alpha sgn(1 - T sgn(v)/T_o)."""

    stiffness: float = 4.47e4  # sigma, in-oz/rad (presliding angle T_o/sigma = 0.1 mrad)
    exponent: float = 1.0  # alpha

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "stiffness", "exponent")

    def check_friction(self, *, law: str, coulomb_torque: float) -> None:
        """The checks against ``[friction]`` when this law is selected: T_o > 0."""
        coulomb_positive(law=law, coulomb_torque=coulomb_torque)


@dataclass(frozen=True, kw_only=True)
class LuGreParams:
    """[friction.lugre]: bristle model of Canudas de Wit et al. (1995) with T_c = T_o."""

    breakaway_torque: float = 6.705  # T_s >= T_o, in-oz
    stribeck_rate: float = 0.01  # v_s, rad/s
    exponent: float = 2.0  # delta
    stiffness: float = 4.47e4  # sigma0, in-oz/rad
    damping: float = 50.0  # sigma1, in-oz s/rad
    viscous_coefficient: float = 5.0  # sigma2, in-oz s/rad

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "breakaway_torque", "stribeck_rate", "exponent", "stiffness")
        nonnegative(self, "damping", "viscous_coefficient")

    def check_friction(self, *, law: str, coulomb_torque: float) -> None:
        """The checks against ``[friction]`` when this law is selected: T_s >= T_o and T_o > 0."""
        breakaway_at_least(self, law=law, coulomb_torque=coulomb_torque)
        coulomb_positive(law=law, coulomb_torque=coulomb_torque)


@dataclass(frozen=True, kw_only=True)
class KarnoppParams:
    """[friction.karnopp]: stick inside |v| < dv below T_s, else T_o sgn(v) + b v."""

    breakaway_torque: float = 6.705  # T_s >= T_o, in-oz
    zero_rate_band: float = 1e-3  # dv, rad/s
    viscous_coefficient: float = 5.0  # b, in-oz s/rad

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "breakaway_torque", "zero_rate_band")
        nonnegative(self, "viscous_coefficient")

    def check_friction(self, *, law: str, coulomb_torque: float) -> None:
        """The checks against ``[friction]`` when this law is selected: T_s >= T_o."""
        breakaway_at_least(self, law=law, coulomb_torque=coulomb_torque)


@dataclass(frozen=True, kw_only=True)
class PsdTableParams:
    """[base_motion.psd_table]: a one-sided base-rate PSD, read from ``file``.

    ``file`` is a CSV of frequency (Hz) and one-sided PSD ((rad/s)^2/Hz), so the variance
    is the integral of PSD over frequency from 0 to infinity. The config layer reads it
    into ``frequency_hz`` and ``psd``; the table is log-log interpolated and zero outside.
    """

    file: str = ""  # CSV path; relative paths resolve against the config file's directory
    frequency_hz: tuple[float, ...] = field(default=(), metadata={"from_file": True})  # Hz, increasing
    psd: tuple[float, ...] = field(default=(), metadata={"from_file": True})  # one-sided, (rad/s)^2/Hz

    def __post_init__(self) -> None:
        _floats(self, "frequency_hz", "psd")
        _same_length(self, "frequency_hz", "psd")
        if self.frequency_hz:
            if len(self.frequency_hz) < 2:
                raise ConfigError(f"needs at least 2 rows, found {len(self.frequency_hz)}", key="frequency_hz")
            if not self.frequency_hz[0] > 0:
                raise ConfigError(f"must be > 0, found {self.frequency_hz[0]!r}", key="frequency_hz")
            _increasing(self, "frequency_hz")
            if min(self.psd) < 0 or max(self.psd) <= 0:
                raise ConfigError("must be >= 0 and not all zero", key="psd")


@dataclass(frozen=True, kw_only=True)
class SinusoidsParams:
    """[base_motion.sinusoids]: base rate = sum of a_i sin(2 pi f_i t + phi_i)."""

    amplitudes: tuple[float, ...] = (0.1,)  # a_i, rad/s
    frequencies_hz: tuple[float, ...] = (1.0,)  # f_i, Hz
    phases_deg: tuple[float, ...] = (0.0,)  # phi_i, deg
    random_phases: bool = False  # draw phi_i uniformly from the run's generator instead

    def __post_init__(self) -> None:
        _floats(self, "amplitudes", "frequencies_hz", "phases_deg")
        if not self.amplitudes:
            raise ConfigError("needs at least one sinusoid", key="amplitudes")
        _same_length(self, "amplitudes", "frequencies_hz", "phases_deg")
        if min(self.amplitudes) < 0:
            raise ConfigError(f"must be >= 0, found {self.amplitudes!r}", key="amplitudes")
        if min(self.frequencies_hz) <= 0:
            raise ConfigError(f"must be > 0, found {self.frequencies_hz!r}", key="frequencies_hz")


@dataclass(frozen=True, kw_only=True)
class RecordedParams:
    """[base_motion.recorded]: a base-rate record, read from ``file`` and linearly resampled.

    ``file`` is a CSV of time (s) and base rate (rad/s); the config layer reads it into
    ``time`` and ``rate``. The run starts at the record's first time.
    """

    file: str = ""  # CSV path; relative paths resolve against the config file's directory
    time: tuple[float, ...] = field(default=(), metadata={"from_file": True})  # s, increasing
    rate: tuple[float, ...] = field(default=(), metadata={"from_file": True})  # rad/s

    def __post_init__(self) -> None:
        _floats(self, "time", "rate")
        _same_length(self, "time", "rate")
        if self.time:
            if len(self.time) < 2:
                raise ConfigError(f"needs at least 2 rows, found {len(self.time)}", key="time")
            _increasing(self, "time")

    @property
    def span(self) -> float:
        """Length of the record, s (0 when empty)."""
        return self.time[-1] - self.time[0] if self.time else 0.0


@dataclass(frozen=True, kw_only=True)
class InertialGyroParams:
    """[gyro_noise.inertial]: the rate-domain error terms of an inertial-grade gyro (IEEE 952).

    measured rate = Q((1 + scale_factor_error) rate + ARW noise + bias), with Q the rate
    quantiser of step ``rate_quantum`` (off at 0). Each term is off at zero.
    """

    angle_random_walk: float = 2.9e-5  # N, rad/s/sqrt(Hz) = rad/sqrt(s) (0.1 deg/sqrt(h))
    bias_sigmas: tuple[float, ...] = (3.4e-6, 3.4e-6)  # stationary std of each Gauss-Markov term, rad/s
    bias_time_constants: tuple[float, ...] = (10.0, 100.0)  # correlation time of each term, s
    rate_quantum: float = 5e-5  # rad/s
    scale_factor_error: float = 5e-4  # dimensionless (500 ppm)

    def __post_init__(self) -> None:
        check_finite(self)
        _floats(self, "bias_sigmas", "bias_time_constants")
        nonnegative(self, "angle_random_walk", "rate_quantum")
        _same_length(self, "bias_sigmas", "bias_time_constants")
        if self.bias_sigmas and min(self.bias_sigmas) < 0:
            raise ConfigError(f"must be >= 0, found {self.bias_sigmas!r}", key="bias_sigmas")
        if self.bias_time_constants and min(self.bias_time_constants) <= 0:
            raise ConfigError(f"must be > 0, found {self.bias_time_constants!r}", key="bias_time_constants")
        if not self.scale_factor_error > -1.0:
            raise ConfigError(f"must be > -1, found {self.scale_factor_error!r}", key="scale_factor_error")


#: Most samples the innovation monitor's window may hold (the generated C keeps them in a static array).
MAX_MONITOR_WINDOW = 1000


@dataclass(frozen=True, kw_only=True)
class MonitorParams:
    """The LQG's innovation monitor: a chi-square gate on the normalized Kalman innovation.

    See :mod:`gimbalstab.controllers.monitor`; docs/testing.md gives the false-alarm rate
    of the defaults on the nominal brassboard run.
    """

    window: int = 20  # W, samples in the sliding sum of normalized squared innovations
    false_alarm: float = 1e-6  # the gate is chi2.isf(false_alarm, W): its rate on white innovations of variance m S
    variance_margin: float = 50.0  # m: innovations up to m (C P C' + R_d) in variance pass the gate
    reset_after: int = 40  # consecutive violations after which the estimator is re-initialised

    def __post_init__(self) -> None:
        for name, top in (("window", MAX_MONITOR_WINDOW), ("reset_after", 10**9)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= top:
                raise ConfigError(f"must be a whole number of samples in [1, {top}], found {value!r}", key=name)
        if not (isinstance(self.false_alarm, (int, float)) and 0.0 < self.false_alarm < 0.5):
            raise ConfigError(f"must be a probability in (0, 0.5), found {self.false_alarm!r}", key="false_alarm")
        margin = self.variance_margin
        if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin >= 1.0):
            raise ConfigError(f"must be a finite number >= 1, found {margin!r}", key="variance_margin")


@dataclass(frozen=True, kw_only=True)
class BaseGyroParams:
    """A rate gyro on the base and the friction feed-forward it drives (docs/base-sensor.md).

    The reading is z_b,k = theta_dot_B(t_k) + n_k, rad/s, with n_k ~ N(0, psd / T) / K_G: white
    noise of the LOS gyro's form, in volts through the LOS gyro's scale factor K_G. The
    feed-forward is the smoothed Coulomb (+ viscous) law at the predicted relative rate
    cmd / K_G - z_b, divided by K_c K_T. None in ``coulomb_torque`` or ``smoothing_rate`` (NaN
    in TOML, which has no null) stands for ``friction.coulomb_torque`` or ``friction.smoothing_rate``.
    """

    enabled: bool = False  # off: the loop is the LOS gyro's alone, bit for bit
    psd: float = 5e-7  # V^2/Hz at K_G: n_k ~ N(0, psd / T) / K_G rad/s (the preset LOS gyro's R)
    coulomb_torque: float | None = None  # T_o of the feed-forward, in-oz; None (TOML nan): friction.coulomb_torque
    smoothing_rate: float | None = None  # eps of the feed-forward, rad/s; None (TOML nan): friction.smoothing_rate
    viscous_coefficient: float = 0.0  # b of the feed-forward, in-oz s/rad
    lead_time: float = 0.0  # s: the base rate extrapolated this far ahead (for a delayed loop)

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ConfigError(f"must be true or false, found {self.enabled!r}", key="enabled")
        for name in ("psd", "viscous_coefficient", "lead_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"must be a finite number >= 0, found {value!r}", key=name)
        for name in ("coulomb_torque", "smoothing_rate"):
            value = getattr(self, name)
            if value is None or math.isnan(value):  # TOML's nan: the [friction] value
                object.__setattr__(self, name, None)
                continue
            if not (math.isfinite(value) and (value > 0 if name == "smoothing_rate" else value >= 0)):
                bound = "> 0" if name == "smoothing_rate" else ">= 0"
                raise ConfigError(f"must be a finite number {bound} (or nan for the [friction] value), found {value!r}",
                                  key=name)

    def levels(self, *, coulomb_torque: float, smoothing_rate: float) -> tuple[float, float]:
        """(T_o in-oz, eps rad/s) of the feed-forward, a None replaced by the given [friction] value."""
        return (coulomb_torque if self.coulomb_torque is None else self.coulomb_torque,
                smoothing_rate if self.smoothing_rate is None else self.smoothing_rate)
