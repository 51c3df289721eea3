"""The conventional baseline: a discrete PI controller followed by biquad notches.

    e_k   = z_k                                  (z = 10 (cmd - K_G x4) + v is the rate error)
    v_k   = Kp e_k + I_k                         (PI output)
    u_lin = N(q) v_k                             (cascade of notches, unity DC gain)
    u_k   = clip(u_lin, -u_max, u_max)
    I_k+1 = I_k + Kp w_i T e_k + (T / T_t) (u_k - u_lin)   (back-calculation anti-windup)

Each notch is N_i(z) = g_i (z^2 - 2 cos(th_i) z + 1) / (z^2 - 2 r_i cos(th_i) z + r_i^2), with
th_i = 2 pi f_i T: zeros on the unit circle at f_i, poles at radius r_i, and g_i chosen for
N_i(1) = 1. The whole controller is expressed in the one fixed-gain form of docs/architecture.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError

Array = np.ndarray


@dataclass(frozen=True, kw_only=True)
class Notch:
    """One biquad notch.

    Attributes
    ----------
    frequency_hz
        Notch frequency f, Hz; must lie strictly between 0 and Nyquist.
    radius
        Pole radius r, in (0, 1); r -> 1 makes the notch vanish.
    """

    frequency_hz: float  # Hz
    radius: float  # dimensionless, in (0, 1)

    def __post_init__(self) -> None:
        for name in ("frequency_hz", "radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"must be a finite number, found {value!r}", key=name)
        if not self.frequency_hz > 0:
            raise ConfigError(f"must be > 0 Hz, found {self.frequency_hz!r}", key="frequency_hz")
        if not 0.0 < self.radius < 1.0:
            raise ConfigError(f"pole radius must lie in (0, 1), found {self.radius!r}", key="radius")


@dataclass(frozen=True, kw_only=True)
class PINotchSpec:
    """Everything that defines a PI + notch controller.

    Attributes
    ----------
    kp
        Proportional gain Kp, V of u per V of z.
    integral_corner_hz
        w_i / (2 pi), Hz: the PI is Kp (1 + w_i / s), so Ki = Kp w_i.
    notches
        The cascade, applied after the PI; may be empty.
    period
        Sample period T, s.
    saturation
        u_max, V.
    tracking_time
        Back-calculation time constant T_t, s; None (the default) means T_t = 1 / w_i.
    """

    kp: float  # V/V
    integral_corner_hz: float  # Hz
    notches: tuple[Notch, ...] = field(default_factory=tuple)
    period: float  # s
    saturation: float  # V
    tracking_time: float | None = None  # s; None: 1 / w_i

    def __post_init__(self) -> None:
        for name in ("kp", "integral_corner_hz", "period", "saturation"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"must be a finite number, found {value!r}", key=name)
        if not self.kp > 0:
            raise ConfigError(f"must be > 0, found {self.kp!r}", key="kp")
        if not self.integral_corner_hz >= 0:
            raise ConfigError(f"must be >= 0 Hz, found {self.integral_corner_hz!r}", key="integral_corner_hz")
        if not self.period > 0:
            raise ConfigError(f"must be > 0 s, found {self.period!r}", key="period")
        if not self.saturation > 0:
            raise ConfigError(f"must be > 0 V, found {self.saturation!r}", key="saturation")
        if self.tracking_time is not None and not (math.isfinite(self.tracking_time) and self.tracking_time > 0):
            raise ConfigError(f"must be > 0 s, found {self.tracking_time!r}", key="tracking_time")
        object.__setattr__(self, "notches", tuple(self.notches))
        nyquist = 0.5 / self.period
        for i, n in enumerate(self.notches):
            if not isinstance(n, Notch):
                raise ConfigError(f"must be a Notch, found {type(n).__name__}", key=f"notches[{i}]")
            if n.frequency_hz >= nyquist:
                raise ConfigError(
                    f"notch frequency {n.frequency_hz:g} Hz is at or above the Nyquist frequency "
                    f"{nyquist:g} Hz (period {self.period:g} s)",
                    key=f"notches[{i}].frequency_hz",
                )

    @property
    def integral_gain(self) -> float:
        """Ki = Kp w_i, V/(V s)."""
        return self.kp * 2.0 * math.pi * self.integral_corner_hz

    @property
    def antiwindup_gain(self) -> float:
        """T / T_t: the fraction of the saturation excess fed back into I each sample."""
        if self.tracking_time is not None:
            return min(1.0, self.period / self.tracking_time)
        wi = 2.0 * math.pi * self.integral_corner_hz
        return min(1.0, self.period * wi) if wi > 0 else 0.0

    def controller(self) -> FixedGainForm:
        """This design in the fixed-gain form that the simulator, the margins and codegen run."""
        return pi_notch_fixed_gain(self)


def notch_coefficients(notch: Notch, *, period: float) -> tuple[Array, Array]:
    """Numerator and denominator (in powers of z^-1) of one notch with unity DC gain.

    Examples
    --------
    >>> b, a = notch_coefficients(Notch(frequency_hz=100.0, radius=0.9), period=0.0025)
    >>> [round(float(x), 12) + 0.0 for x in b], [round(float(x), 12) + 0.0 for x in a]
    ([0.905, 0.0, 0.905], [1.0, 0.0, 0.81])
    """
    th = 2.0 * math.pi * notch.frequency_hz * period
    c, r = math.cos(th), notch.radius
    b = np.array([1.0, -2.0 * c, 1.0])
    a = np.array([1.0, -2.0 * r * c, r * r])
    g = a.sum() / b.sum()  # N(1) = 1
    return g * b, a


def _biquad_ss(b: Array, a: Array) -> tuple[Array, Array, Array, float]:
    """Direct-form state space of (b0 + b1 q^-1 + b2 q^-2) / (1 + a1 q^-1 + a2 q^-2)."""
    b0, b1, b2 = b
    a1, a2 = a[1], a[2]
    A = np.array([[-a1, -a2], [1.0, 0.0]])
    B = np.array([1.0, 0.0])
    C = np.array([b1 - b0 * a1, b2 - b0 * a2])
    return A, B, C, float(b0)


def pi_notch_fixed_gain(spec: PINotchSpec) -> FixedGainForm:
    """The PI + notch controller in the fixed-gain form of docs/architecture.md.

    The state is ``[I, notch 1 (2 states), notch 2, ...]``. Inputs are ``[z, cmd]``; the command
    does not enter, because z already is the rate error. E_c feeds the saturation excess
    ``u - u_lin`` back into the integrator only (back-calculation anti-windup).

    Examples
    --------
    >>> spec = PINotchSpec(kp=2.0, integral_corner_hz=5.0, notches=(Notch(frequency_hz=166.0, radius=0.8),),
    ...                    period=0.0025, saturation=10.0)
    >>> f = pi_notch_fixed_gain(spec)
    >>> f.order, f.A_c.shape, f.B_c.shape
    (3, (3, 3), (3, 2))
    """
    T = spec.period
    # The PI alone: state I, output v = I + Kp e.
    A = np.array([[1.0]])
    B = np.array([spec.integral_gain * T])
    C = np.array([1.0])
    D = spec.kp
    # Series connection with each notch: x' = A x + B e feeds the notch input v = C x + D e.
    for notch in spec.notches:
        An, Bn, Cn, Dn = _biquad_ss(*notch_coefficients(notch, period=T))
        n0 = A.shape[0]
        A_new = np.zeros((n0 + 2, n0 + 2))
        A_new[:n0, :n0] = A
        A_new[n0:, :n0] = np.outer(Bn, C)
        A_new[n0:, n0:] = An
        B = np.concatenate([B, Bn * D])
        C = np.concatenate([Dn * C, Cn])
        D = Dn * D
        A = A_new
    n = A.shape[0]
    E = np.zeros(n)
    E[0] = spec.antiwindup_gain
    return FixedGainForm(
        A_c=A,
        B_c=np.column_stack([B, np.zeros(n)]),
        C_c=C,
        D_c=np.array([D, 0.0]),
        E_c=E,
        saturation=spec.saturation,
        period=T,
    )


def check_design_period(spec: PINotchSpec, period: float, *, key: str = "pi_notch.period") -> None:
    """Refuse a PI + notch design made for another sample period than ``period`` (s).

    Raises
    ------
    ConfigError
        Naming ``key``, with the way to get a design for this gimbal.
    """
    if abs(spec.period - period) > 1e-12 * period:
        raise ConfigError(
            f"the PI design's period {spec.period} s differs from sampling.period = {period} s; tune one for "
            "this gimbal with 'gimbalstab tune --config ...' and pass its file with --design",
            key=key,
        )
