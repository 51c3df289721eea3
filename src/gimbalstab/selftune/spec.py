"""What the self-tuning LQG is designed for: its parameter range, estimator and supervisor settings.

Every field is checked on construction; an error names the key of the ``[selftune]`` table
(the config layer puts ``selftune.`` before it). Checks that need the plant (the range must
contain the nominal mode frequency, lie below Nyquist) are made when the schedule is
designed (:func:`gimbalstab.selftune.schedule.design_schedule`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gimbalstab.errors import ConfigError


#: The default schedule range, as multiples of the nominal mode frequency: the static offsets
#: 0.7 to 1.15 with a margin, below the Nyquist frequency of the brassboard (1.2 times at 2.5 ms).
DEFAULT_RANGE_SCALES: tuple[float, float] = (0.65, 1.175)


def _finite_positive(value: object, key: str, unit: str) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0):
        raise ConfigError(f"must be a finite number > 0{unit}, found {value!r}", key=key)


@dataclass(frozen=True, kw_only=True)
class SupervisorSpec:
    """The supervisor's limits (docs/selftune.md, "Supervisor").

    Attributes
    ----------
    rate_limit
        Largest change of the scheduled frequency, Hz/s.
    innovation_limit
        The scheduled LQG's innovation power over that of the estimator's most likely
        filter, both forgotten over ``return_time``; above this the fallback takes over.
    spread_limit
        Largest trusted spread (one standard deviation from the likelihood's curvature) of
        the frequency estimate, Hz.
    settle_tolerance
        The rate-limited estimate must be this close to the raw one before the scheduled
        LQG takes over, Hz.
    min_excitation
        Smallest trusted mean square of the control's sample-to-sample change, V^2.
    return_time
        Time every check must hold before the scheduled LQG takes over (again), s.
    """

    rate_limit: float = 200.0  # Hz/s
    innovation_limit: float = 2.0  # dimensionless
    spread_limit: float = 2.0  # Hz
    settle_tolerance: float = 2.0  # Hz
    min_excitation: float = 1e-8  # V^2
    return_time: float = 0.1  # s

    def __post_init__(self) -> None:
        _finite_positive(self.rate_limit, "rate_limit", " Hz/s")
        _finite_positive(self.spread_limit, "spread_limit", " Hz")
        _finite_positive(self.settle_tolerance, "settle_tolerance", " Hz")
        _finite_positive(self.return_time, "return_time", " s")
        if not (isinstance(self.innovation_limit, (int, float)) and self.innovation_limit > 1.0
                and math.isfinite(self.innovation_limit)):
            raise ConfigError(f"must be a finite number > 1 (1: as good as the best model), found "
                              f"{self.innovation_limit!r}", key="innovation_limit")
        if not (isinstance(self.min_excitation, (int, float)) and self.min_excitation >= 0.0
                and math.isfinite(self.min_excitation)):
            raise ConfigError(f"must be a finite number >= 0 V^2, found {self.min_excitation!r}", key="min_excitation")


@dataclass(frozen=True, kw_only=True)
class FallbackSpec:
    """The robust fixed LQG the supervisor falls back to: the weights of :func:`gimbalstab.design.design_lqg`.

    Attributes
    ----------
    control_weight
        R_u of the fallback's regulator, (rad/s)^2/V^2.
    input_noise_psd
        Its loop-transfer-recovery weight, (in-oz)^2/Hz.
    """

    control_weight: float = 1e-5  # (rad/s)^2/V^2
    input_noise_psd: float = 1e-2  # (in-oz)^2/Hz

    def __post_init__(self) -> None:
        _finite_positive(self.control_weight, "control_weight", " (rad/s)^2/V^2")
        if not (isinstance(self.input_noise_psd, (int, float)) and self.input_noise_psd >= 0.0
                and math.isfinite(self.input_noise_psd)):
            raise ConfigError(f"must be a finite number >= 0 (in-oz)^2/Hz, found {self.input_noise_psd!r}",
                              key="input_noise_psd")


@dataclass(frozen=True, kw_only=True)
class SelfTuneSpec:
    """The self-tuning LQG's design: schedule range and grid, estimator, supervisor, fallback.

    Attributes
    ----------
    frequency_range_hz
        (low, high): the range of the scheduled mode's frequency, Hz; it must contain the
        nominal. The schedule's grid spans it.
    grid_points
        Number of LQG designs on a uniform grid over the range (>= 3).
    mode
        Index of the scheduled mode in ``gimbal.modes``.
    forgetting_factor
        lambda in (0, 1] of the estimator's log-likelihoods: memory about 1/(1 - lambda) samples.
    change_forgetting_factor, change_threshold
        The change detector: a second set of likelihoods forgotten with this faster factor;
        when its best filter beats, by more than ``change_threshold`` nats on that short
        memory, the filter the slow likelihoods prefer, the slow ones restart from the fast
        ones (:class:`~gimbalstab.selftune.estimator.ModeFrequencyEstimator`). inf disables it.
    check_points
        Interior points per grid interval at which the interpolated loop's stability is checked.
    max_spectral_radius
        The largest closed-loop |pole| the check accepts (< 1).
    check_tolerance_hz
        The estimate's error the interpolated loop must survive in the check, Hz.
    max_rms_loss
        The largest relative loss of gyro-noise LOS-rate rms the check accepts against the
        design exactly at each checked frequency (:mod:`gimbalstab.selftune.check`).
    supervisor, fallback
        See :class:`SupervisorSpec` and :class:`FallbackSpec`.
    """

    frequency_range_hz: tuple[float, float]  # Hz
    grid_points: int = 16
    mode: int = 0
    forgetting_factor: float = 0.999  # dimensionless
    change_forgetting_factor: float = 0.98  # dimensionless
    change_threshold: float = 50.0  # nats
    check_points: int = 3
    max_spectral_radius: float = 0.995  # dimensionless
    check_tolerance_hz: float = 2.0  # Hz
    max_rms_loss: float = 0.01  # dimensionless
    supervisor: SupervisorSpec = SupervisorSpec()
    fallback: FallbackSpec = FallbackSpec()

    def __post_init__(self) -> None:
        r = self.frequency_range_hz
        if not (len(r) == 2 and all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in r)
                and r[0] < r[1]):
            raise ConfigError(f"must be [low, high] in Hz with 0 < low < high, found {list(r)!r}",
                              key="frequency_range_hz")
        for name, lowest in (("grid_points", 3), ("check_points", 1)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= lowest):
                raise ConfigError(f"must be an integer >= {lowest}, found {value!r}", key=name)
        if not (isinstance(self.mode, int) and not isinstance(self.mode, bool) and self.mode >= 0):
            raise ConfigError(f"must be an integer >= 0, found {self.mode!r}", key="mode")
        for name in ("forgetting_factor", "change_forgetting_factor"):
            lam = getattr(self, name)
            if not (isinstance(lam, (int, float)) and 0.0 < lam <= 1.0):
                raise ConfigError(f"must lie in (0, 1], found {lam!r}", key=name)
        c = self.change_threshold
        if not (isinstance(c, (int, float)) and not isinstance(c, bool) and c > 0):
            raise ConfigError(f"must be a number > 0 nats (inf disables the detector), found {c!r}",
                              key="change_threshold")
        _finite_positive(self.check_tolerance_hz, "check_tolerance_hz", " Hz")
        _finite_positive(self.max_rms_loss, "max_rms_loss", "")
        rho = self.max_spectral_radius
        if not (isinstance(rho, (int, float)) and 0.0 < rho < 1.0):
            raise ConfigError(f"must lie in (0, 1), found {rho!r}", key="max_spectral_radius")

    @property
    def grid_hz(self) -> tuple[float, ...]:
        """The schedule's design frequencies, Hz, uniform over the range, both ends included.

        Examples
        --------
        >>> SelfTuneSpec(frequency_range_hz=(150.0, 180.0), grid_points=4).grid_hz
        (150.0, 160.0, 170.0, 180.0)
        """
        lo, hi = self.frequency_range_hz
        n = self.grid_points
        return tuple(lo + (hi - lo) * i / (n - 1) for i in range(n))
