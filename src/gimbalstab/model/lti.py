"""Continuous and discrete state-space types, and the one discretization function."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from gimbalstab.errors import ConfigError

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


@dataclass(frozen=True)
class ContinuousSS:
    """dx/dt = A x + B u, y = C x + D u. Matrices are 2-D and read-only."""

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


@dataclass(frozen=True)
class DiscreteSS:
    """x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k], with sample period ``dt`` > 0 (s)."""

    A: Array
    B: Array
    C: Array
    D: Array
    dt: float

    def __post_init__(self) -> None:
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not (0 < self.dt < np.inf):
            raise ConfigError(f"dt must be a positive, finite sample period in s, found {self.dt!r}", key="dt")
        object.__setattr__(self, "dt", float(self.dt))
        A, B, C, D = _checked(self.A, self.B, self.C, self.D)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "D", D)


def zoh(sys: ContinuousSS, dt: float) -> DiscreteSS:
    """Exact zero-order-hold discretization, for control and noise inputs alike.

    Every input, whether the control u or a white noise w, is taken as piecewise
    constant over a sample (DESIGN.md 1.6). Then ``[A_d, B_d] = expm([[A, B], [0, 0]] dt)``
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
