"""Loop analysis of any fixed-gain controller, with the loop broken at the plant input.

The plant P is the ZOH model of the truth plant from u (V) to z (V) at the sample period,
without friction; the controller K is the fixed-gain form's map from z to u_lin in its linear
region (cmd = 0). The loop is ``L(z) = -K(z) P(z)`` and the closed loop is stable when
``1 + L`` has no zeros outside the unit circle.

The routine of record (DESIGN.md 3) is a dense frequency grid, with every crossing refined by
root finding, and an eigenvalue check of the closed loop over the gain range: the stable gain
interval is found from the closed-loop spectral radius, not from the Nyquist plot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import GimbalstabError
from gimbalstab.model.lti import ContinuousSS, DiscreteSS, zoh
from gimbalstab.model.plant import build_model
from gimbalstab.params import Scenario

Array = np.ndarray


@dataclass(frozen=True)
class Loop:
    """A discrete SISO loop ``L = -K P`` as its two state-space halves.

    Attributes
    ----------
    plant
        P, from u (V) to z (V), strictly proper.
    controller
        K, from z (V) to u (V).
    continuous_plant
        The continuous plant that ``plant`` samples with a ZOH, if known: it makes the delay
        margin exact (a delay inside the sample changes the sampled plant, not only its phase).
    """

    plant: DiscreteSS
    controller: DiscreteSS
    continuous_plant: ContinuousSS | None = None

    @property
    def period(self) -> float:
        """Sample period T, s."""
        return self.plant.dt

    def response(self, freq_hz: Array) -> Array:
        """L(e^{j 2 pi f T}) at each frequency (Hz), complex."""
        z = np.exp(2j * np.pi * np.asarray(freq_hz, dtype=float) * self.period)
        return -_freq_resp(self.controller, z) * _freq_resp(self.plant, z)

    def closed_loop_matrix(self, gain: float = 1.0) -> Array:
        """State matrix of the loop with a gain ``gain`` inserted at the plant input."""
        P, K = self.plant, self.controller
        Ap, Bp, Cp = P.A, P.B[:, 0], P.C[0]
        Ac, Bc, Cc, Dc = K.A, K.B[:, 0], K.C[0], float(K.D[0, 0])
        n, m = Ap.shape[0], Ac.shape[0]
        M = np.zeros((n + m, n + m))
        M[:n, :n] = Ap + gain * Dc * np.outer(Bp, Cp)  # u = gain (C_c x_c + D_c z), z = C_p x
        M[:n, n:] = gain * np.outer(Bp, Cc)
        M[n:, :n] = np.outer(Bc, Cp)
        M[n:, n:] = Ac
        return M

    def spectral_radius(self, gain: float = 1.0) -> float:
        """Largest closed-loop |pole| at ``gain``."""
        return float(max(abs(np.linalg.eigvals(self.closed_loop_matrix(gain)))))

    def delayed_closed_loop_matrix(self, delay: float) -> Array:
        """State matrix of the loop with a continuous delay (s) between the hold and the plant.

        With delay = m T + d, 0 <= d < T, the plant sees u_{k-m-1} for the first d of each
        sample and u_{k-m} for the rest: x' = Phi x + e^{A (T-d)} Gamma(d) u_{k-m-1} +
        Gamma(T-d) u_{k-m}, Gamma(h) = int_0^h e^{A s} ds B. Past controls are extra states.
        """
        if self.continuous_plant is None:
            raise GimbalstabError("an exact delay margin needs the loop's continuous plant")
        cp, K, T = self.continuous_plant, self.controller, self.period
        m = int(math.floor(delay / T + 1e-12))
        d = max(0.0, delay - m * T)
        Phi, G_rest = _zoh_pair(cp, T - d)
        _, G_first = _zoh_pair(cp, d)
        G1 = Phi @ G_first  # e^{A (T-d)} Gamma(d)
        Phi_T, _ = _zoh_pair(cp, T)
        Cp = cp.C[0]
        Ac, Bc, Cc, Dc = K.A, K.B[:, 0], K.C[0], float(K.D[0, 0])
        n, nc, nb = Phi_T.shape[0], Ac.shape[0], m + 1
        N = n + nc + nb
        u_now = np.zeros(N)
        u_now[:n] = Dc * Cp
        u_now[n : n + nc] = Cc

        def lag(j: int) -> Array:
            if j == 0:
                return u_now
            row = np.zeros(N)
            row[n + nc + j - 1] = 1.0
            return row

        M = np.zeros((N, N))
        M[:n, :n] = Phi_T
        M[:n] += np.outer(G1, lag(m + 1)) + np.outer(G_rest, lag(m))
        M[n : n + nc, :n] = np.outer(Bc, Cp)
        M[n : n + nc, n : n + nc] = Ac
        M[n + nc] = u_now
        for j in range(1, nb):
            M[n + nc + j] = lag(j)
        return M


def _freq_resp(sys: DiscreteSS, z: Array) -> Array:
    """C (zI - A)^-1 B + D at each complex z, for a SISO system.

    Uses the modal form sum_i r_i / (z - lambda_i) when A is well diagonalisable, and a
    batched linear solve otherwise.
    """
    n = sys.A.shape[0]
    d = float(sys.D[0, 0])
    if n == 0:
        return np.full(z.shape, d, dtype=complex)
    lam, V = np.linalg.eig(sys.A)
    if np.linalg.cond(V) < 1e6:
        r = (sys.C[0] @ V) * np.linalg.solve(V, sys.B[:, 0].astype(complex))
        return np.asarray((r[None, :] / (z[:, None] - lam[None, :])).sum(axis=1) + d)
    M = z[:, None, None] * np.eye(n)[None] - sys.A[None]
    x = np.linalg.solve(M, np.broadcast_to(sys.B[:, 0].astype(complex), (len(z), n))[..., None])[..., 0]
    return np.asarray(x @ sys.C[0] + d)


def _zoh_pair(sys: ContinuousSS, h: float) -> tuple[Array, Array]:
    """(e^{A h}, int_0^h e^{A s} ds B) for a single-input system; identity and 0 at h = 0."""
    n = sys.A.shape[0]
    if h <= 0.0:
        return np.eye(n), np.zeros(n)
    d = zoh(sys, h)
    return d.A, d.B[:, 0]


def continuous_plant_model(scenario: Scenario) -> ContinuousSS:
    """The truth plant from u (V) to z (V), continuous and frictionless."""
    m = build_model(gimbal=scenario.gimbal, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator)
    return ContinuousSS(
        A=m.truth.A,
        B=m.truth.B * m.torque_gain,  # torque = K_c K_T u
        C=-m.error_gain * m.scale_factor * m.truth.C[1:2],  # z = -10 K_G x4 at cmd = 0
        D=np.zeros((1, 1)),
    )


def plant_loop_model(scenario: Scenario) -> DiscreteSS:
    """The ZOH model of the truth plant from u (V) to z (V) at the sample period, frictionless.

    Examples
    --------
    >>> import warnings
    >>> from gimbalstab.config import load_scenario
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     p = plant_loop_model(load_scenario())
    >>> p.A.shape, p.dt
    ((5, 5), 0.0025)
    """
    return zoh(continuous_plant_model(scenario), scenario.sampling.period)


def controller_loop_model(form: FixedGainForm) -> DiscreteSS:
    """The fixed-gain form's linear map from z to u_lin (cmd = 0, no saturation)."""
    n = form.order
    return DiscreteSS(
        A=form.A_c.reshape(n, n),
        B=form.B_c[:, :1].reshape(n, 1),
        C=form.C_c.reshape(1, n),
        D=np.array([[form.D_c[0]]]),
        dt=form.period,
    )


def fixed_gain_loop(scenario: Scenario, form: FixedGainForm, *, continuous_plant: ContinuousSS | None = None) -> Loop:
    """The loop of ``form`` on the scenario's plant, broken at the plant input.

    ``continuous_plant`` may pass in :func:`continuous_plant_model` of the scenario, computed
    once, when many controllers are analysed on the same plant.
    """
    if abs(form.period - scenario.sampling.period) > 1e-12 * scenario.sampling.period:
        raise GimbalstabError(
            f"controller period {form.period} s differs from the plant's sample period {scenario.sampling.period} s"
        )
    cp = continuous_plant_model(scenario) if continuous_plant is None else continuous_plant
    return Loop(plant=zoh(cp, form.period), controller=controller_loop_model(form), continuous_plant=cp)


@dataclass(frozen=True)
class Crossover:
    """One crossing of the loop's frequency response.

    Attributes
    ----------
    frequency_hz
        Where, Hz.
    value
        For a gain crossover (|L| = 1): the phase margin, deg, 180 + angle L wrapped to (-180, 180].
        For a phase crossover (L real negative): the gain margin 1/|L| in dB (positive: the gain
        may rise that much; negative: it may fall that much).
    """

    frequency_hz: float
    value: float


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of a loop broken at the plant input.

    Attributes
    ----------
    stable
        Whether the nominal closed loop is stable (all poles strictly inside the unit circle).
    gain_margin_upper_db, gain_margin_lower_db
        The stable gain interval around 1 from the eigenvalue check, dB: the loop stays stable for
        gains in (10^(lower/20), 10^(upper/20)). ``inf`` or ``-inf`` when unbounded within the
        search range; NaN when the nominal loop is unstable.
    gain_crossovers
        Every |L| = 1 crossing with its phase margin, deg.
    phase_crossovers
        Every L real-negative crossing with its gain margin, dB.
    phase_margin_deg
        The smallest |phase margin| over the gain crossovers, deg (inf if there are none): with
        unstable controller poles a crossover can have a negative margin, which phase lead
        (rather than lag) would use up.
    delay_margin_s
        The smallest input delay that destabilises the loop, s. Exact (closed-loop eigenvalues
        of the sampled-data loop with the delay) when the loop knows its continuous plant;
        otherwise the frequency-domain value below.
    delay_margin_freq_s
        min over crossovers of (PM mod 360) / w_c, s: the usual estimate, which ignores that a
        delay inside the sample also changes the sampled plant.
    delay_margin_exact
        Whether ``delay_margin_s`` is the exact value.
    min_return_difference, min_return_difference_hz
        min |1 + L| over the grid and where it occurs.
    closed_loop_poles
        Nominal closed-loop poles (z-plane).
    controller_poles
        Poles of the controller K (z-plane).
    """

    stable: bool
    gain_margin_upper_db: float
    gain_margin_lower_db: float
    gain_crossovers: tuple[Crossover, ...]
    phase_crossovers: tuple[Crossover, ...]
    phase_margin_deg: float
    delay_margin_s: float
    delay_margin_freq_s: float
    delay_margin_exact: bool
    min_return_difference: float
    min_return_difference_hz: float
    closed_loop_poles: Array
    controller_poles: Array

    @property
    def crossovers_hz(self) -> list[float]:
        """Gain-crossover frequencies, Hz."""
        return [c.frequency_hz for c in self.gain_crossovers]

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary; infinities become the strings ``"inf"``/``"-inf"``, NaN None."""

        def num(x: float) -> float | str | None:
            if math.isnan(x):
                return None
            return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")

        return {
            "stable": self.stable,
            "gain_margin_upper_db": num(self.gain_margin_upper_db),
            "gain_margin_lower_db": num(self.gain_margin_lower_db),
            "phase_margin_deg": num(self.phase_margin_deg),
            "delay_margin_s": num(self.delay_margin_s),
            "delay_margin_freq_s": num(self.delay_margin_freq_s),
            "crossovers_hz": self.crossovers_hz,
            "phase_margins_deg": [c.value for c in self.gain_crossovers],
            "phase_crossovers_hz": [c.frequency_hz for c in self.phase_crossovers],
            "phase_crossover_gain_margins_db": [c.value for c in self.phase_crossovers],
            "min_return_difference": self.min_return_difference,
            "min_return_difference_hz": self.min_return_difference_hz,
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in self.closed_loop_poles],
            "controller_poles": [[float(p.real), float(p.imag)] for p in self.controller_poles],
            "max_controller_pole_radius": float(max(abs(self.controller_poles), default=0.0)),
        }


def frequency_grid(period: float, *, points: int = 20000, low_hz: float = 1e-3) -> Array:
    """A log-spaced grid from ``low_hz`` to just below Nyquist, Hz."""
    nyq = 0.5 / period
    return np.logspace(math.log10(low_hz), math.log10(nyq * (1 - 1e-9)), points)


def _refine(fun: Callable[[float], float], f: Array, idx: Array) -> list[float]:
    out = []
    for i in idx:
        a, b = float(f[i]), float(f[i + 1])
        try:
            out.append(float(scipy.optimize.brentq(fun, a, b, xtol=1e-12 * b, rtol=1e-12)))
        except ValueError:
            out.append(0.5 * (a + b))
    return out


def _gain_boundary(loop: Loop, lo: float, hi: float, *, iters: int = 80) -> float:
    """Bisect (in log gain) between a stable gain ``lo`` and an unstable gain ``hi``."""
    a, b = math.log(lo), math.log(hi)
    for _ in range(iters):
        mid = 0.5 * (a + b)
        if loop.spectral_radius(math.exp(mid)) < 1.0:
            a = mid
        else:
            b = mid
        if abs(b - a) < 1e-12:
            break
    return math.exp(0.5 * (a + b))


def stable_gain_interval(loop: Loop, *, span_db: float = 120.0, points: int = 241) -> tuple[float, float]:
    """(lower, upper) gain margins in dB from the closed-loop eigenvalues at gains around 1.

    Scans gains 10^(g/20) for g in [-span_db, span_db], keeps the connected stable interval
    containing 0 dB, and bisects its ends. Returns (nan, nan) if the nominal loop is unstable.
    """
    if loop.spectral_radius(1.0) >= 1.0:
        return math.nan, math.nan
    up = np.linspace(0.0, span_db, points // 2 + 1)[1:]
    upper = math.inf
    prev = 0.0
    for g in up:
        if loop.spectral_radius(10 ** (g / 20)) >= 1.0:
            upper = 20 * math.log10(_gain_boundary(loop, 10 ** (prev / 20), 10 ** (g / 20)))
            break
        prev = g
    lower = -math.inf
    prev = 0.0
    for g in -up:
        if loop.spectral_radius(10 ** (g / 20)) >= 1.0:
            lower = 20 * math.log10(_gain_boundary(loop, 10 ** (prev / 20), 10 ** (g / 20)))
            break
        prev = g
    return lower, upper


def exact_delay_margin(loop: Loop, *, max_samples: float = 20.0, steps_per_sample: int = 20) -> float:
    """The smallest input delay (s) that destabilises the sampled-data loop, from eigenvalues.

    Scans delays from 0 to ``max_samples`` sample periods and bisects the first unstable
    one; ``inf`` if none is found, NaN if the undelayed loop is unstable.
    """

    def stable(tau: float) -> bool:
        return bool(max(abs(np.linalg.eigvals(loop.delayed_closed_loop_matrix(tau)))) < 1.0)

    if not stable(0.0):
        return math.nan
    T = loop.period
    grid = np.arange(1, int(max_samples * steps_per_sample) + 1) * (T / steps_per_sample)
    lo = 0.0
    for tau in grid:
        if not stable(float(tau)):
            a, b = lo, float(tau)
            while b - a > 1e-9 * T:
                mid = 0.5 * (a + b)
                a, b = (mid, b) if stable(mid) else (a, mid)
            return 0.5 * (a + b)
        lo = float(tau)
    return math.inf


def loop_margins(
    loop: Loop, *, points: int = 20000, exact_delay: bool = True, gain_span_db: float = 120.0
) -> LoopMargins:
    """Every crossover, the stable gain interval, phase, delay and modulus margins, and the poles.

    Parameters
    ----------
    loop
        From :func:`fixed_gain_loop`.
    points
        Size of the log-spaced frequency grid up to Nyquist.
    exact_delay
        Compute the exact delay margin when the loop knows its continuous plant (a few hundred
        eigenvalue problems); False keeps the frequency-domain estimate, for fast screening.
    gain_span_db
        The eigenvalue scan covers gains within ± this many dB (1 dB steps); margins beyond it
        are reported as ±inf. A tuner that only asks "is GM >= 6 dB?" can scan ±7 dB.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.model.lti import DiscreteSS
    >>> P = DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=0.01)  # -1/(z-1)
    >>> K = DiscreteSS(A=np.zeros((0, 0)), B=np.zeros((0, 1)), C=np.zeros((1, 0)), D=[[0.5]], dt=0.01)
    >>> m = loop_margins(Loop(plant=P, controller=K))
    >>> round(m.gain_margin_upper_db, 6)  # the pole 1 - 0.5 k leaves at k = 4
    12.041200
    """
    f = frequency_grid(loop.period, points=points)
    L = loop.response(f)
    mag = np.abs(L)

    def logmag(x: float) -> float:
        return float(np.log(np.abs(loop.response(np.array([x]))[0])))

    def imag(x: float) -> float:
        return float(loop.response(np.array([x]))[0].imag)

    gidx = np.nonzero(np.diff(np.sign(np.log(mag))) != 0)[0]
    gains = []
    for fc in _refine(logmag, f, gidx):
        Lc = loop.response(np.array([fc]))[0]
        pm = (math.degrees(np.angle(Lc)) + 180.0 + 180.0) % 360.0 - 180.0  # 180 + angle, in [-180, 180)
        gains.append(Crossover(frequency_hz=fc, value=float(pm)))
    pidx = np.nonzero((np.diff(np.sign(L.imag)) != 0) & (L.real[:-1] + L.real[1:] < 0))[0]
    phases = []
    for fp in _refine(imag, f, pidx):
        Lp = loop.response(np.array([fp]))[0]
        if Lp.real < 0:
            phases.append(Crossover(frequency_hz=fp, value=float(-20 * math.log10(abs(Lp)))))
    nyq = loop.response(np.array([0.5 / loop.period]))[0]
    if nyq.real < 0 and abs(nyq.imag) < 1e-9 * max(1.0, abs(nyq)):
        phases.append(Crossover(frequency_hz=0.5 / loop.period, value=float(-20 * math.log10(abs(nyq)))))

    pm_min = min((abs(c.value) for c in gains), default=math.inf)
    # A delay only adds phase lag: at a crossover it needs (PM mod 360) deg of it.
    delays = [math.radians(c.value % 360.0) / (2 * math.pi * c.frequency_hz) for c in gains]
    delay_freq = float(min(delays, default=math.inf))
    exact = exact_delay and loop.continuous_plant is not None
    lower, upper = stable_gain_interval(loop, span_db=gain_span_db, points=2 * int(math.ceil(gain_span_db)) + 1)
    rd = np.abs(1.0 + L)
    i = int(np.argmin(rd))
    poles = np.linalg.eigvals(loop.closed_loop_matrix(1.0))
    kpoles = np.linalg.eigvals(loop.controller.A) if loop.controller.A.size else np.empty(0, dtype=complex)
    return LoopMargins(
        stable=bool(max(abs(poles)) < 1.0),
        gain_margin_upper_db=upper,
        gain_margin_lower_db=lower,
        gain_crossovers=tuple(gains),
        phase_crossovers=tuple(phases),
        phase_margin_deg=float(pm_min),
        delay_margin_s=exact_delay_margin(loop) if exact else delay_freq,
        delay_margin_freq_s=delay_freq,
        delay_margin_exact=exact,
        min_return_difference=float(rd[i]),
        min_return_difference_hz=float(f[i]),
        closed_loop_poles=poles,
        controller_poles=np.asarray(kpoles, dtype=complex),
    )
