"""The loop of a fixed-gain controller on the gimbal, broken at the plant input.

The plant P is the ZOH model of the truth plant from u (V) to z (V) at the sample period,
without friction, and with the design's computation delay delta in [0, T] if it has one:
u_k then reaches the plant at t_k + delta, and P carries u_{k-1} as a state. The
controller K is the fixed-gain form's map from z to u_lin in its linear region (cmd = 0).
The loop is ``L(z) = -K(z) P(z)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import GimbalstabError
from gimbalstab.model.lti import ContinuousSS, DiscreteSS, delay_lag, delayed_zoh, with_past_controls, zoh
from gimbalstab.model.plant import GimbalModel, scenario_model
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
    delay
        The loop delay already inside ``plant``, s (>= 0); the delay margin is the delay a
        loop tolerates on top of it.
    """

    plant: DiscreteSS
    controller: DiscreteSS
    continuous_plant: ContinuousSS | None = None
    delay: float = 0.0

    @property
    def period(self) -> float:
        """Sample period T, s."""
        return self.plant.dt

    def response(self, freq_hz: Array) -> Array:
        """L(e^{j 2 pi f T}) at each frequency (Hz), complex."""
        z = np.exp(2j * np.pi * np.asarray(freq_hz, dtype=float) * self.period)
        return -self.controller.response_at(z)[:, 0, 0] * self.plant.response_at(z)[:, 0, 0]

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

    def delayed_closed_loop_matrix(self, extra: float) -> Array:
        """State matrix of the loop with ``extra`` s of delay on top of the loop's own ``delay``.

        With a total delay = m T + d, 0 <= d < T, the plant sees u_{k-m-1} for the first d of each
        sample and u_{k-m} for the rest: x' = Phi x + e^{A (T-d)} Gamma(d) u_{k-m-1} +
        Gamma(T-d) u_{k-m}, Gamma(h) = int_0^h e^{A s} ds B. Past controls are extra states.
        """
        return self._delayed_matrix(self.delay + extra)

    def _delayed_matrix(self, delay: float) -> Array:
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
        Phi_T, B_0, B_1 = delayed_zoh(cp, period=T, delay=d)
        G_rest, G1 = B_0[:, 0], B_1[:, 0]  # Gamma(T-d), e^{A (T-d)} Gamma(d)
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


def continuous_plant_model(scenario: Scenario, *, model: GimbalModel | None = None) -> ContinuousSS:
    """The truth plant from u (V) to z (V), continuous and frictionless (``model``: instead of the scenario's)."""
    m = model or scenario_model(scenario)
    p = m.plant()  # u (V) to [LOS rate, gyro rate]
    return ContinuousSS(A=p.A, B=p.B, C=-m.error_gain * m.scale_factor * p.C[1:2], D=np.zeros((1, 1)))  # z at cmd = 0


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
    full = form.linear()
    return DiscreteSS(A=full.A, B=full.B[:, :1], C=full.C, D=full.D[:, :1], dt=full.dt)


def delayed_plant_model(cp: ContinuousSS, *, period: float, delay: float) -> DiscreteSS:
    """The sampled plant with u_k applied at t_k + delay, any delay >= 0: states [x, u_{k-1}, ..., u_{k-L-1}].

    With delay = L T + r (:func:`~gimbalstab.model.lti.delay_lag`), x' = Phi x + B_0 u_{k-L} +
    B_1 u_{k-L-1}, with B_0 = Gamma(T - r) and B_1 = e^{A (T - r)} Gamma(r); the past controls
    shift down one place per sample. At delay = 0 this is the plain ZOH model; up to one sample
    (L = 0) it has the one extra state u_{k-1}.
    """
    if delay == 0.0:
        return zoh(cp, period)
    lag, rest = delay_lag(delay, period=period)
    Phi_T, B_0, B_1 = delayed_zoh(cp, period=period, delay=rest)
    A, b = with_past_controls(Phi_T, B_0[:, 0], B_1[:, 0], lag=lag, delayed=rest > 0.0)
    C = np.zeros((1, A.shape[0]))
    C[0, : Phi_T.shape[0]] = cp.C[0]
    return DiscreteSS(A=A, B=b[:, None], C=C, D=np.zeros((1, 1)), dt=period)


def fixed_gain_loop(
    scenario: Scenario, form: FixedGainForm, *, continuous_plant: ContinuousSS | None = None, delay: float = 0.0
) -> Loop:
    """The loop of ``form`` on the scenario's plant, broken at the plant input.

    ``continuous_plant`` may pass in :func:`continuous_plant_model` of the scenario, computed
    once, when many controllers are analysed on the same plant. ``delay`` (s, >= 0) is the
    loop delay between the sample and the control reaching the plant (``Scenario.loop_delay``:
    the computation delay plus the measurement's transport delay).
    """
    if abs(form.period - scenario.sampling.period) > 1e-12 * scenario.sampling.period:
        raise GimbalstabError(
            f"controller period {form.period} s differs from the plant's sample period {scenario.sampling.period} s"
        )
    cp = continuous_plant_model(scenario) if continuous_plant is None else continuous_plant
    plant = delayed_plant_model(cp, period=form.period, delay=delay)
    return Loop(plant=plant, controller=controller_loop_model(form), continuous_plant=cp, delay=delay)
