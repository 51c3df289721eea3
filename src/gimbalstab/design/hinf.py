"""H-infinity mixed-sensitivity synthesis on the sampled plant, in the fixed-gain form.

The plant is the sampled model from u (V) to z (V), with the computation delay as the
design model has it (a state u_{k-1} when delayed). The problem is posed on it directly:

    y   = P (u + w_d d) + n          (d: friction and other torque at the plant input, as V of u)
    z_1 = W_S y,   W_S(s) = (s / M + w_b) / (s + w_b A)
    z_2 = rho u

and the controller u = K y minimises the H-infinity norm from [n, d] to [z_1, z_2].
With w_d = 0 this is the classical S / KS problem; w_d > 0 adds the input disturbance
(S P and K S P), which the friction is. The input-disturbance channel K S P = -T_i bounds
the complementary sensitivity at the plant input, so no separate T weight is posed: with
a constant weight on T at the output, sb10ad's admissibility test refused gammas far
above the optimum (at the brassboard, 50 refused where a controller reaching 2.7 exists).

SLICOT's synthesis (``sb10ad``, through slycot) is continuous-time. The discrete problem
is mapped to it exactly by the bilinear (Tustin) map z = (1 + s T/2) / (1 - s T/2), which
takes the unit circle onto the imaginary axis, so stability and H-infinity norms are the
same on both sides; the controller is mapped back. W_S is given in the discrete frequency
(its corner w_b is pre-warped), so the bounds hold at the frequencies named. The plant's
feedthrough that the map creates (D_22) is removed before synthesis and put back into the
controller, K = K_0 (1 + D_22 K_0)^-1, which gives the same closed loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.model.lti import ContinuousSS, DiscreteSS
from gimbalstab.threads import one_blas_thread

Array = np.ndarray

GAMMA_START = 1e4  # the scan on gamma starts here: a weight set that needs more is a failure
GAMMA_LEAST = 1e-2  # and ends here
GAMMA_TOLERANCE = 0.01  # relative accuracy of the optimal gamma


@dataclass(frozen=True, kw_only=True)
class HinfWeights:
    """The weights of the mixed-sensitivity problem (module docstring).

    Attributes
    ----------
    sensitivity_bandwidth_hz
        w_b / (2 pi), Hz: where the bound 1/|W_S| on |S| crosses 1; below Nyquist.
    sensitivity_low_gain
        A: the bound on |S| at low frequency (dimensionless, > 0).
    sensitivity_peak
        M: the bound on |S| at high frequency (dimensionless, >= 1).
    control_weight
        rho, per V of u: the weight on K S (> 0).
    disturbance_weight
        w_d, V of u per unit of d: the size of the input disturbance (>= 0).
    """

    sensitivity_bandwidth_hz: float = 15.0  # Hz
    sensitivity_low_gain: float = 1e-3  # dimensionless
    sensitivity_peak: float = 2.0  # dimensionless
    control_weight: float = 0.3  # 1/V
    disturbance_weight: float = 3.0  # V

    def __post_init__(self) -> None:
        least = {"sensitivity_peak": 1.0, "disturbance_weight": 0.0}
        for f in fields(self):
            v = getattr(self, f.name)
            lo = least.get(f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"must be a finite number, found {v!r}", key=f.name)
            if (lo is None and not v > 0) or (lo is not None and not v >= lo):
                raise ConfigError(f"must be {'> 0' if lo is None else f'>= {lo:g}'}, found {v!r}", key=f.name)

    def check_period(self, period: float) -> None:
        """Refuse a sensitivity bandwidth at or above Nyquist for the period ``period`` (s)."""
        if not self.sensitivity_bandwidth_hz < 0.5 / period:
            raise ConfigError(f"must lie below the Nyquist frequency {0.5 / period:g} Hz, found "
                              f"{self.sensitivity_bandwidth_hz!r}", key="sensitivity_bandwidth_hz")


@dataclass(frozen=True)
class HinfDesign:
    """An H-infinity design: its weights, the optimal gamma and the controller.

    Attributes
    ----------
    weights
        The weights it was made with.
    gamma
        The H-infinity norm of the closed loop from [n, d] to [z_1, z_2] that the
        controller reaches (within :data:`GAMMA_TOLERANCE` of the least that sb10ad admits).
    controller
        K, from y = z (V) to u (V), discrete, same period as the plant.
    saturation
        u_max, V.
    riccati_rcond
        The smaller of sb10ad's estimates of the reciprocal condition numbers of its X and Y
        Riccati equations at ``gamma``. The controller's matrices, and so the closed loop's norm,
        are accurate to about eps / riccati_rcond relative: near the optimal gamma the Riccati
        solutions are ill-conditioned (about 1e-12 on the brassboard's weights, so 1e-4).
    """

    weights: HinfWeights
    gamma: float
    controller: DiscreteSS
    saturation: float
    riccati_rcond: float

    def form(self) -> FixedGainForm:
        """The controller in the fixed-gain form: input z (the rate error; cmd does not enter), no anti-windup."""
        K = self.controller
        n = K.A.shape[0]
        return FixedGainForm(A_c=K.A.copy(), B_c=np.column_stack([K.B[:, 0], np.zeros(n)]), C_c=K.C[0].copy(),
                             D_c=np.array([K.D[0, 0], 0.0]), E_c=np.zeros(n), saturation=self.saturation, period=K.dt)


def tustin(sys: ContinuousSS, period: float) -> DiscreteSS:
    """The bilinear map s = (2/T) (z - 1)/(z + 1) of ``sys``: the same transfer function on the warped axis.

    Examples
    --------
    >>> d = tustin(ContinuousSS(A=[[-1.0]], B=[[1.0]], C=[[1.0]], D=[[0.0]]), 0.1)
    >>> round(float(d.A[0, 0]), 6)  # the pole (1 - T/2) / (1 + T/2)
    0.904762
    """
    n = sys.A.shape[0]
    N = np.linalg.inv(np.eye(n) - sys.A * (period / 2))
    r = math.sqrt(period)
    return DiscreteSS(A=N @ (np.eye(n) + sys.A * (period / 2)), B=r * N @ sys.B, C=r * sys.C @ N,
                      D=sys.D + (period / 2) * sys.C @ N @ sys.B, dt=period)


def inverse_tustin(sys: DiscreteSS) -> ContinuousSS:
    """The continuous system whose :func:`tustin` map is ``sys`` (no pole at z = -1)."""
    T, n = sys.dt, sys.A.shape[0]
    M = np.linalg.inv(sys.A + np.eye(n))
    r = 2.0 / math.sqrt(T)
    return ContinuousSS(A=(2.0 / T) * (sys.A - np.eye(n)) @ M, B=r * M @ sys.B, C=r * sys.C @ M,
                        D=sys.D - sys.C @ M @ sys.B)


def generalized_plant(plant: ContinuousSS, w: HinfWeights, *, period: float) -> tuple[ContinuousSS, float]:
    """The problem of the module docstring on the continuous ``plant``, with its D_22 removed, and that D_22.

    Inputs [n, d, u], outputs [z_1, z_2, y]; states [x, x_S].
    """
    A, B, C, D22 = plant.A, plant.B[:, 0], plant.C[0], float(plant.D[0, 0])
    n = A.shape[0]
    wb = (2.0 / period) * math.tan(math.pi * w.sensitivity_bandwidth_hz * period)  # pre-warped corner, rad/s
    a, M, wd = wb * w.sensitivity_low_gain, w.sensitivity_peak, w.disturbance_weight
    Ag = np.zeros((n + 1, n + 1))
    Ag[:n, :n] = A
    Ag[n, :n], Ag[n, n] = C, -a  # x_S' = -w_b A x_S + y
    Bg = np.zeros((n + 1, 3))
    Bg[:n, 1], Bg[:n, 2] = wd * B, B
    y_row = np.array([1.0, D22 * wd, D22])  # y's feedthrough from [n, d, u]
    Bg[n] = y_row
    rows_C = [np.append(C / M, wb - a / M), np.zeros(n + 1)]
    rows_D = [y_row / M, np.array([0.0, 0.0, w.control_weight])]
    rows_C.append(np.append(C, 0.0))
    rows_D.append(np.array([1.0, D22 * wd, 0.0]))  # y_0 = y - D_22 u
    return ContinuousSS(A=Ag, B=Bg, C=np.array(rows_C), D=np.array(rows_D)), D22


def _synthesise(P: ContinuousSS) -> tuple[float, float, Array, Array, Array, Array]:
    """The least admissible gamma, to :data:`GAMMA_TOLERANCE`, the smaller rcond of its two Riccati
    equations, and its controller: (gamma, rcond, A_k, B_k, C_k, D_k).

    sb10ad's suboptimal synthesis (``job=4``, about a millisecond) at gamma = GAMMA_START / 4^k
    down to :data:`GAMMA_LEAST`, then a bisection in log gamma below the least that succeeded.
    sb10ad's admissibility test need not be monotone in gamma in floating point, so every step
    of the scan is tried; sb10ad's own bisection and scan (``job=3``) cost hundreds of ms.
    DesignError if no gamma of the scan is admissible.
    """
    import slycot
    from slycot.exceptions import SlycotError

    n, m = P.B.shape
    p = P.C.shape[0]

    def attempt(gamma: float) -> tuple[float, Array, Array, Array, Array] | None:
        try:
            out = slycot.sb10ad(n, m, p, 1, 1, gamma, P.A, P.B, P.C, P.D, job=4)
        except SlycotError as e:
            errors.append(e)
            return None
        return float(min(out[9][2], out[9][3])), out[1], out[2], out[3], out[4]  # rcond of X and Y

    errors: list[Exception] = []
    scan = GAMMA_START * 0.25 ** np.arange(int(math.log(GAMMA_START / GAMMA_LEAST, 4)) + 1)
    found = [(g, k) for g, k in ((float(g), attempt(float(g))) for g in scan) if k is not None]
    if not found:
        reason = " ".join(str(errors[0]).split()).split(" in respect")[0].replace(":: ", "")
        raise DesignError(f"the H-infinity synthesis failed at every gamma up to {GAMMA_START:g}: {reason.rstrip(';.')}")
    hi, best = found[-1]
    lo = hi / 4
    while hi > lo * (1.0 + GAMMA_TOLERANCE):
        mid = math.sqrt(lo * hi)
        k = attempt(mid)
        if k is None:
            lo = mid
        else:
            best, hi = k, mid
    return (hi, *best)


def design_hinf(plant: DiscreteSS, weights: HinfWeights, *, saturation: float) -> HinfDesign:
    """The H-infinity controller for the discrete SISO ``plant`` (u to z, V/V, strictly proper) and ``weights``.

    Raises
    ------
    DesignError
        When the synthesis fails (no admissible gamma up to :data:`GAMMA_START`, a Riccati
        equation without a stabilising solution, a rank condition); :func:`design_hinf_or_explain`
        turns it into the weight to relax.

    Examples
    --------
    >>> P = DiscreteSS(A=[[1.0]], B=[[0.01]], C=[[-1.0]], D=[[0.0]], dt=0.01)  # a rate loop: -0.01 / (z - 1)
    >>> d = design_hinf(P, HinfWeights(sensitivity_bandwidth_hz=2.0), saturation=10.0)
    >>> bool(d.gamma > 0), d.controller.dt
    (True, 0.01)
    """
    T = plant.dt
    weights.check_period(T)
    if plant.B.shape[1] != 1 or plant.C.shape[0] != 1:
        raise ConfigError(f"the plant must be SISO, found {plant.C.shape[0]} outputs and {plant.B.shape[1]} inputs",
                          key="plant")
    if np.min(np.abs(np.linalg.eigvals(plant.A) + 1.0), initial=math.inf) < 1e-9:
        raise DesignError("the plant has a pole at z = -1, which the bilinear map cannot take")
    P, D22 = generalized_plant(inverse_tustin(plant), weights, period=T)
    with one_blas_thread():  # a few states: BLAS threads only wait for a core
        gamma, rcond, Ak, Bk, Ck, Dk = _synthesise(P)
    d22_k0 = D22 * float(Dk[0, 0])
    well_posed = 1.0 + d22_k0
    if not abs(well_posed) > 1e-12 * (1.0 + abs(d22_k0)):  # zero but for rounding
        raise DesignError("the H-infinity controller's feedthrough cancels the plant's (1 + D_22 K_0 = 0): the loop "
                          "is not well posed at these weights")
    f = 1.0 / well_posed  # K = K_0 (1 + D_22 K_0)^-1
    K_c = ContinuousSS(A=Ak - D22 * f * np.outer(Bk[:, 0], Ck[0]), B=f * Bk, C=f * Ck, D=f * Dk)
    try:
        K = tustin(K_c, T)
    except np.linalg.LinAlgError:
        raise DesignError("the H-infinity controller has a pole at s = 2/T, which the bilinear map cannot take back") from None
    radius = float(max(abs(np.linalg.eigvals(_closed_loop(plant, K)))))
    if not radius < 1.0:  # the Riccati solutions were too ill-conditioned for the maps back
        raise DesignError(f"the H-infinity controller does not stabilise the sampled plant (closed-loop pole radius "
                          f"{radius:.6g}): the synthesis is numerically unreliable at these weights")
    return HinfDesign(weights=weights, gamma=gamma, controller=K, saturation=saturation, riccati_rcond=rcond)


def _closed_loop(P: DiscreteSS, K: DiscreteSS) -> Array:
    """State matrix of P (strictly proper) under u = K y, states [x_P, x_K]."""
    return np.block([[P.A + P.B @ K.D @ P.C, P.B @ K.C], [K.B @ P.C, K.A]])


#: How each weight is made less demanding, to name the one to relax when a synthesis fails.
RELAXATIONS: dict[str, float] = {
    "sensitivity_bandwidth_hz": 0.25,
    "disturbance_weight": 0.1,
    "sensitivity_low_gain": 10.0,
    "sensitivity_peak": 2.0,
    "control_weight": 100.0,
}


def design_hinf_or_explain(plant: DiscreteSS, weights: HinfWeights, *, saturation: float) -> HinfDesign:
    """:func:`design_hinf`, with a failure turned into a :class:`ConfigError` keyed by the weight to relax.

    The weight named is the one whose change alone, by the fewest steps of :data:`RELAXATIONS`
    (up to three), makes the synthesis succeed; the message gives the value that does. If
    none does, the sensitivity bandwidth is named, with the reason.
    """
    try:
        return design_hinf(plant, weights, saturation=saturation)
    except DesignError as e:
        failure = str(e)
    for steps in (1, 2, 3):
        for name, factor in RELAXATIONS.items():
            value = getattr(weights, name)
            if value == 0.0:
                continue
            relaxed = replace(weights, **{name: value * factor**steps})
            try:
                design_hinf(plant, relaxed, saturation=saturation)
            except (DesignError, ConfigError):
                continue
            raise ConfigError(f"{failure}; relax this weight: {value:g} fails, {getattr(relaxed, name):g} succeeds",
                              key=name)
    raise ConfigError(f"{failure}; no single weight relaxed fixes it: lower this first", key="sensitivity_bandwidth_hz")

