"""Metrics of one closed-loop run. Statistics skip the first ``discard`` seconds."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from gimbalstab.analysis.loop import fixed_gain_loop
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import GimbalstabError
from gimbalstab.params import Scenario
from gimbalstab.sim.results import SimResult

Array = np.ndarray

#: A run whose control sits at the saturation for more than this fraction of its samples
#: is flagged ``saturated``: its loop no longer acts as the linear design (a limit cycle
#: or a runaway held by the saturation), whatever its rms says.
SATURATED_FRACTION = 0.5


def statistics_window(result: SimResult, discard: float) -> Array:
    """The samples every statistic of a run is taken over, as a boolean mask of its time axis.

    From ``discard`` s on (a sample within 1e-12 s of it counts, whatever the rounding of k T),
    and before the run diverged, if it did. A metric, a figure's label and a page's PSD of the
    same run all use this one window, so they agree.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(6) * 0.1
    >>> z = np.zeros(6)
    >>> statistics_window(SimResult(t, z, z, z, z, z, z, z, z, diverged_at=0.45), 0.2).nonzero()[0].tolist()
    [2, 3, 4]
    """
    keep = result.time >= discard - 1e-12
    if result.diverged_at is not None:
        keep &= result.time < result.diverged_at
    return np.asarray(keep)


def window_rms(values: Array, result: SimResult, discard: float) -> float:
    """rms of ``values`` (one per sample of ``result``) over :func:`statistics_window`; NaN if it is empty."""
    keep = statistics_window(result, discard)
    return _rms(np.asarray(values)[keep]) if np.any(keep) else float("nan")


def _window(result: SimResult, discard: float) -> Array:
    keep = statistics_window(result, discard)
    if not np.any(keep):
        raise GimbalstabError(
            f"no samples left after discarding {discard} s of a {len(result.time)}-sample run"
        )
    return keep


def _rms(x: Array) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


@dataclass(frozen=True)
class RunMetrics:
    """Summary of one run.

    Attributes
    ----------
    los_rate_rms, los_rate_peak
        rms and max |x1| of the LOS rate, rad/s (runs at zero command).
    gyro_output_rms
        rms of the gyro output as read (noise included), V.
    control_rms
        rms of the applied u, V.
    saturation_fraction
        Fraction of samples with |u| at the saturation level.
    diverged
        True if the run left the finite range.
    saturated
        True if ``saturation_fraction`` exceeds :data:`SATURATED_FRACTION`: a friction
        limit cycle at +-u_max is bounded, so not ``diverged``, but it is not control.
    """

    los_rate_rms: float
    los_rate_peak: float
    gyro_output_rms: float
    control_rms: float
    saturation_fraction: float
    diverged: bool
    saturated: bool

    def to_dict(self) -> dict[str, float | bool]:
        return asdict(self)


def run_metrics(
    result: SimResult, *, scenario: Scenario | None = None, discard: float | None = None,
    saturation: float | None = None,
) -> RunMetrics:
    """LOS-rate, gyro-output and control statistics of a run.

    Parameters
    ----------
    result
        A closed-loop run.
    scenario
        Where ``discard`` and ``saturation`` default from: ``simulation.discard`` and
        ``actuator.saturation``.
    discard
        Start-up time left out, s.
    saturation
        u_max, V.

    Raises
    ------
    TypeError
        Neither a scenario nor both of ``discard`` and ``saturation``.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.sim.results import SimResult
    >>> t = np.arange(4) * 0.5
    >>> z = np.zeros(4)
    >>> r = SimResult(t, np.array([9.0, 1, -1, 1]), z, z, z, z, z, z, z)
    >>> run_metrics(r, discard=0.5, saturation=10.0).los_rate_rms
    1.0
    """
    if scenario is not None:
        discard = scenario.simulation.discard if discard is None else discard
        saturation = scenario.actuator.saturation if saturation is None else saturation
    if discard is None or saturation is None:
        raise TypeError("run_metrics needs scenario=, or both discard= (s) and saturation= (V)")
    keep = _window(result, discard)
    los = result.los_rate[keep]
    u = result.control[keep]
    saturated = float(np.mean(np.abs(u) >= saturation * (1.0 - 1e-12)))
    return RunMetrics(
        los_rate_rms=_rms(los),
        los_rate_peak=float(np.max(np.abs(los))),
        gyro_output_rms=_rms(result.gyro_output[keep]),
        control_rms=_rms(u),
        saturation_fraction=saturated,
        diverged=result.diverged_at is not None,
        saturated=saturated > SATURATED_FRACTION,
    )


@dataclass(frozen=True)
class LinearLoopCheck:
    """Whether a controller's linear region stabilises the plant (at the scenario's delay).

    Attributes
    ----------
    linear_loop_spectral_radius
        Largest closed-loop |pole| of the loop with u = u_lin (no saturation).
    linear_loop_stable
        Radius below 1. A run of an unstable loop shows it held by the saturation (a limit
        cycle) or running away, not the design: it is flagged wherever it is reported.
    """

    linear_loop_spectral_radius: float
    linear_loop_stable: bool

    def to_dict(self) -> dict[str, float | bool]:
        return asdict(self)

    def warning(self, controller: str, *, delay: float) -> str:
        """The one-line warning that an unstable loop gets, naming ``controller``."""
        return (
            f"the {controller} design's linear loop is unstable on this plant (closed-loop spectral radius "
            f"{self.linear_loop_spectral_radius:.4f} at a loop delay of {delay:g} s): its run shows the "
            "saturation or a runaway, not the design"
        )


def linear_loop_check(scenario: Scenario, form: FixedGainForm) -> LinearLoopCheck:
    """The :class:`LinearLoopCheck` of ``form`` on the scenario's plant, at ``sampling.delay``.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.design import design_scenario
    >>> import warnings; warnings.simplefilter("ignore")
    >>> s = load_scenario(overrides={"sampling": {"delay": 0.00125}})
    >>> linear_loop_check(s, design_scenario(s).controller()).linear_loop_stable
    False
    """
    radius = fixed_gain_loop(scenario, form, delay=scenario.loop_delay).spectral_radius()
    return LinearLoopCheck(linear_loop_spectral_radius=radius, linear_loop_stable=bool(radius < 1.0))


@dataclass(frozen=True)
class FrictionEstimateMetrics:
    """How well the estimate follows the actual friction (Fig. 6).

    Attributes
    ----------
    rms_error
        rms of T_f hat - T_f, in-oz.
    correlation
        Pearson correlation of T_f hat with T_f.
    """

    rms_error: float
    correlation: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def friction_estimate_metrics(result: SimResult, *, discard: float) -> FrictionEstimateMetrics:
    """Error and correlation of the controller's friction estimate against the truth."""
    keep = _window(result, discard)
    est, act = result.friction_estimate[keep], result.friction[keep]
    if not np.all(np.isfinite(est)):
        raise GimbalstabError("this run's controller does not estimate friction")
    with np.errstate(over="ignore", invalid="ignore"):  # an estimate near the float range: inf and NaN, said as such
        spread = np.std(est)
        if np.std(act) == 0.0 or spread == 0.0 or not np.isfinite(spread):
            corr = float("nan")
        else:
            corr = float(np.corrcoef(est, act)[0, 1])
        return FrictionEstimateMetrics(rms_error=_rms(est - act), correlation=corr)


@dataclass(frozen=True)
class StepMetrics:
    """Step response to a commanded rate (Fig. 8).

    Attributes
    ----------
    target
        The commanded LOS rate, rad/s.
    rise_time
        10 % to 90 % of the target, s (NaN if never reached).
    overshoot
        (peak - target) / target, a fraction (0 if never exceeded).
    settling_time
        From the step until the response stays within ``band`` of the target, s
        (NaN if it does not settle within the first half of the record: a response
        that enters the band just before the record ends has not been seen to stay).
    """

    target: float
    rise_time: float
    overshoot: float
    settling_time: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def step_metrics(time: Array, response: Array, *, target: float, start: float = 0.0, band: float = 0.02) -> StepMetrics:
    """Rise time (10-90 %), overshoot and settling time of a step response.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 10001)
    >>> m = step_metrics(t, 1 - np.exp(-t / 0.01), target=1.0)
    >>> round(m.rise_time / 0.01, 2), round(m.settling_time / 0.01, 2)
    (2.2, 3.92)
    """
    if target == 0:
        raise GimbalstabError("a step metric needs a non-zero target")
    after = time >= start
    t, y = time[after] - start, response[after] / target

    def first_cross(level: float) -> float:
        idx = np.nonzero(y >= level)[0]
        if len(idx) == 0:
            return float("nan")
        i = int(idx[0])
        if i == 0:
            return float(t[0])
        # linear interpolation between the straddling samples
        return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))

    if len(t) < 2:
        raise GimbalstabError(f"a step metric needs at least 2 samples after the step, found {len(t)}")
    rise = first_cross(0.9) - first_cross(0.1)
    outside = np.nonzero(np.abs(y - 1.0) > band)[0]
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(y) - 1:
        settle = float("nan")
    else:
        settle = float(t[outside[-1] + 1])
    if settle > 0.5 * float(t[-1]):  # not seen to stay in the band for as long as it took to get there
        settle = float("nan")
    return StepMetrics(
        target=float(target),
        rise_time=float(rise),
        overshoot=float(max(0.0, np.max(y) - 1.0)),
        settling_time=settle,
    )
