"""Continuous and discrete state-space types, and the one discretization function.

Both types cross into python-control with ``to_control()`` (python-control is an
optional extra: ``pip install 'gimbalstab[control]'``); docs/python-control.md maps our
names to python-control's.
"""

from __future__ import annotations

import math

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from gimbalstab.errors import ConfigError, GimbalstabError

Array = np.ndarray


def _as_matrix(name: str, value: object, shape: tuple[int, int]) -> Array:
    out = np.array(value, dtype=float)
    if out.shape != shape:
        raise ConfigError(f"{name} must have shape {shape}, found {out.shape}", key=name)
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{name} must be finite", key=name)
    out.setflags(write=False)
    return out


def _checked(A: object, B: object, C: object, D: object) -> tuple[Array, Array, Array, Array]:
    A_ = np.asarray(A, dtype=float)
    if A_.ndim != 2 or A_.shape[0] != A_.shape[1]:
        raise ConfigError(f"A must be square, found shape {A_.shape}", key="A")
    n = A_.shape[0]
    B_ = np.asarray(B, dtype=float)
    C_ = np.asarray(C, dtype=float)
    if B_.ndim != 2 or C_.ndim != 2:
        raise ConfigError(f"B and C must be 2-D, found {B_.ndim}-D and {C_.ndim}-D", key="B")
    m, p = B_.shape[1], C_.shape[0]
    return (
        _as_matrix("A", A_, (n, n)),
        _as_matrix("B", B_, (n, m)),
        _as_matrix("C", C_, (p, n)),
        _as_matrix("D", D, (p, m)),
    )


def _python_control() -> Any:
    try:
        import control
    except ImportError:
        raise GimbalstabError(
            "to_control() needs python-control; install it with: pip install 'gimbalstab[control]'"
        ) from None
    return control


def _names(given: Sequence[str] | None, n: int, what: str) -> list[str] | None:
    if given is None:
        return None
    names = list(given)
    if len(names) != n:
        raise ConfigError(f"{what} needs {n} names, found {len(names)}", key=what)
    return names


def _response(A: Array, B: Array, C: Array, D: Array, points: Array) -> Array:
    """C (p I - A)^-1 B + D at each complex p, shape (len(points), outputs, inputs).

    A SISO system uses its modal form sum_i r_i / (p - lambda_i) when A is well
    diagonalisable; otherwise, and for MIMO systems, a batched linear solve.
    """
    n = A.shape[0]
    p = np.asarray(points, dtype=complex).reshape(-1)
    if n == 0:
        return np.broadcast_to(D.astype(complex), (len(p), *D.shape)).copy()
    if B.shape[1] == 1 and C.shape[0] == 1:
        lam, V = np.linalg.eig(A)
        if np.linalg.cond(V) < 1e6:
            r = (C[0] @ V) * np.linalg.solve(V, B[:, 0].astype(complex))
            return np.asarray((r[None, :] / (p[:, None] - lam[None, :])).sum(axis=1) + D[0, 0]).reshape(-1, 1, 1)
    M = p[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(p), *B.shape)))
    return np.asarray(C[None] @ X + D[None])


@dataclass(frozen=True)
class _StateSpace:
    """The matrices of a state-space system, 2-D and read-only; the time base is the subclass's."""

    A: Array
    B: Array
    C: Array
    D: Array

    def __post_init__(self) -> None:
        A, B, C, D = _checked(self.A, self.B, self.C, self.D)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "D", D)

    @property
    def _control_dt(self) -> float:
        return 0.0

    def to_control(
        self,
        *,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
        states: Sequence[str] | None = None,
    ) -> Any:
        """The same system as a python-control ``StateSpace``, with its ``dt`` and optional signal names.

        Examples
        --------
        >>> g = ContinuousSS(A=[[-1.0]], B=[[1.0]], C=[[1.0]], D=[[0.0]]).to_control(inputs=["torque"])
        >>> g.input_labels, g.dt
        (['torque'], 0)
        >>> DiscreteSS(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=0.001).to_control().dt
        0.001
        """
        return _to_control(self.A, self.B, self.C, self.D, self._control_dt, inputs, outputs, states)


@dataclass(frozen=True)
class ContinuousSS(_StateSpace):
    """dx/dt = A x + B u, y = C x + D u. Matrices are 2-D and read-only."""

    def frequency_response(self, freq_hz: Array) -> Array:
        """G(j 2 pi f) at each frequency (Hz): complex, shape (len(freq_hz), outputs, inputs)."""
        return _response(self.A, self.B, self.C, self.D, 2j * np.pi * np.asarray(freq_hz, dtype=float))


@dataclass(frozen=True)
class DiscreteSS(_StateSpace):
    """x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k], with sample period ``dt`` > 0 (s)."""

    dt: float

    def __post_init__(self) -> None:
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not (0 < self.dt < np.inf):
            raise ConfigError(f"dt must be a positive, finite sample period in s, found {self.dt!r}", key="dt")
        object.__setattr__(self, "dt", float(self.dt))
        super().__post_init__()

    @property
    def _control_dt(self) -> float:
        return self.dt

    def frequency_response(self, freq_hz: Array) -> Array:
        """G(e^{j 2 pi f dt}) at each frequency (Hz): complex, shape (len(freq_hz), outputs, inputs)."""
        return self.response_at(np.exp(2j * np.pi * np.asarray(freq_hz, dtype=float) * self.dt))

    def response_at(self, z: Array) -> Array:
        """C (z I - A)^-1 B + D at each complex z: shape (len(z), outputs, inputs)."""
        return _response(self.A, self.B, self.C, self.D, z)


def _to_control(
    A: Array, B: Array, C: Array, D: Array, dt: float,
    inputs: Sequence[str] | None, outputs: Sequence[str] | None, states: Sequence[str] | None,
) -> Any:
    control = _python_control()
    names = {
        "inputs": _names(inputs, B.shape[1], "inputs"),
        "outputs": _names(outputs, C.shape[0], "outputs"),
        "states": _names(states, A.shape[0], "states"),
    }
    return control.ss(A, B, C, D, dt if dt > 0 else 0, **{k: v for k, v in names.items() if v is not None})


def zoh(sys: ContinuousSS, dt: float) -> DiscreteSS:
    """Exact zero-order-hold discretization, for control and noise inputs alike.

    Every input, whether the control u or a white noise w, is taken as piecewise
    constant over a sample (docs/model.md). Then ``[A_d, B_d] = expm([[A, B], [0, 0]] dt)``
    and a noise of two-sided PSD ``q`` held over the sample has covariance
    ``B_d (q/dt) B_d^T``.

    Parameters
    ----------
    sys
        The continuous system.
    dt
        Sample period, s.

    Examples
    --------
    >>> import numpy as np
    >>> d = zoh(ContinuousSS(A=[[0.0]], B=[[1.0]], C=[[1.0]], D=[[0.0]]), 0.5)
    >>> float(d.B[0, 0])
    0.5
    """
    dt = float(dt)
    if not (dt > 0 and np.isfinite(dt)):
        raise ConfigError(f"sample period must be positive and finite, found {dt!r}", key="dt")
    n, m = sys.B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = sys.A
    M[:n, n:] = sys.B
    E = scipy.linalg.expm(M * dt)
    return DiscreteSS(A=E[:n, :n], B=E[:n, n:], C=sys.C, D=sys.D, dt=dt)


#: A delay within this fraction of a sample of a whole number of samples is that number.
_WHOLE = 1e-9


def delay_lag(delay: float, *, period: float) -> tuple[int, float]:
    """A loop delay >= 0 as (whole samples L, the rest r): delay = L T + r, r in [0, T] for L = 0, else [0, T).

    Over sample k the plant sees u_{k-L-1} for the first r s and u_{k-L} after; a delay of
    up to T is all rest (L = 0), as before whole samples existed. A delay within
    1e-9 of a sample of a whole number of samples (> 1) is that number.

    Examples
    --------
    >>> delay_lag(0.0025, period=0.0025)
    (0, 0.0025)
    >>> delay_lag(0.006, period=0.0025)[0]
    2
    """
    if not (delay >= 0.0 and math.isfinite(delay)):
        raise ConfigError(f"must be >= 0 and finite, found {delay!r} s", key="delay")
    if delay <= period * (1.0 + _WHOLE):
        return 0, min(delay, period)
    lag = int(math.floor(delay / period + _WHOLE))
    return lag, max(0.0, delay - lag * period)


def delayed_zoh(sys: ContinuousSS, *, period: float, delay: float) -> tuple[Array, Array, Array]:
    """ZOH over one sample when the inputs change ``delay`` s into it: x' = Phi x + B_0 u_k + B_1 u_{k-1}.

    Over [t_k, t_k + delay) the plant still sees u_{k-1}, then u_k, so B_0 = Gamma(T - delay) and
    B_1 = e^{A (T - delay)} Gamma(delay), with Gamma(h) the ZOH input matrix over h seconds;
    B_0 + B_1 = Gamma(T). The design, the loop analysis and the simulator's split substep all
    use this split.

    Parameters
    ----------
    sys
        The continuous system.
    period
        Sample period T, s.
    delay
        delta in [0, T], s.

    Examples
    --------
    >>> sys = ContinuousSS(A=[[0.0]], B=[[1.0]], C=[[1.0]], D=[[0.0]])  # an integrator
    >>> Phi, B0, B1 = delayed_zoh(sys, period=1.0, delay=0.25)
    >>> float(B0[0, 0]), float(B1[0, 0])
    (0.75, 0.25)
    """
    if not 0.0 <= delay <= period:
        raise ConfigError(f"must lie in [0, T] = [0, {period}] s, found {delay!r}", key="delay")
    full = zoh(sys, period)
    if delay == 0.0:
        return full.A, full.B, np.zeros_like(full.B)
    if delay == period:
        return full.A, np.zeros_like(full.B), full.B
    late, early = zoh(sys, period - delay), zoh(sys, delay)
    return full.A, late.B, late.A @ early.B


def with_past_controls(Phi: Array, B_0: Array, B_1: Array, *, lag: int, delayed: bool) -> tuple[Array, Array]:
    """(A, b) of x' = Phi x + B_0 u_{k-L} + B_1 u_{k-L-1} with the past controls as states, for the input u_k.

    The states are [x, u_{k-1}, ..., u_{k-M}], M = L (+ 1 when ``delayed``: B_1 acts), and each
    past control moves one place down per sample. With L = 0 and no B_1 this is (Phi, B_0).
    The design and the loop analysis both build a delay beyond the sample this way.

    Examples
    --------
    >>> A, b = with_past_controls(np.eye(1), np.ones(1), np.zeros(1), lag=2, delayed=False)
    >>> A.tolist(), b.tolist()
    ([[1.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [0.0, 1.0, 0.0])
    """
    n, M = Phi.shape[0], lag + (1 if delayed else 0)
    A = np.zeros((n + M, n + M))
    A[:n, :n] = Phi
    b = np.zeros(n + M)
    if lag == 0:
        b[:n] = B_0
    else:
        A[:n, n + lag - 1] = B_0  # u_{k-L}
    if delayed:
        A[:n, n + lag] = B_1  # u_{k-L-1}
    if M:
        b[n] = 1.0  # u_{k-1} <- u_k
    for i in range(1, M):
        A[n + i, n + i - 1] = 1.0  # u_{k-i-1} <- u_{k-i}
    return A, b
