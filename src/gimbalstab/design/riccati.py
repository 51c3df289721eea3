"""The discrete algebraic Riccati equation, with errors that explain themselves."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from gimbalstab.errors import DesignError

Array = np.ndarray

#: Four digits short of double precision, either way: the range of :func:`weight_ratio` over which a
#: design's weights are valid, [1e4 eps, 1 / (1e4 eps)] = [2.2e-12, 4.5e11]. Below it, the weights
#: barely move a marginal pole (the rigid body's and the random-walk friction's, both at 1): through r
#: integrators from the weighted input to the weighted output the pole moves by about
#: ratio^(1 / 2r), while rounding moves a repeated eigenvalue at 1 by about eps^(1 / 2r), so at
#: 1e4 eps the move is 10^(2 / r) times the rounding (100 for the LQR's one integrator, 10 for the
#: friction's two). Above it, the problem's other weight keeps fewer than four digits beside this
#: one's rounding. Where the Riccati solver fails out there depends on the CPU; inside it does not
#: (docs/model.md, valid weights).
WEIGHT_RATIO_MARGIN = 1e4
WEIGHT_RATIO_RANGE = (float(WEIGHT_RATIO_MARGIN * np.finfo(float).eps), float(1.0 / (WEIGHT_RATIO_MARGIN * np.finfo(float).eps)))


def response_horizon(A: Array, period: float) -> int:
    """Samples for every state of the continuous ``A`` to respond: at least its order, and one period of its
    slowest non-marginal pole (1 / (f_min T), f_min = min |s| / 2 pi over the poles off s = 0), at most 1e5.

    Examples
    --------
    >>> response_horizon(np.array([[0.0, 1.0], [0.0, -2 * np.pi * 100.0]]), 1e-4)  # an integrator and a 100 Hz lag
    100
    """
    s = np.abs(np.linalg.eigvals(A))
    moving = s[s > 1e-9 * max(float(np.max(s, initial=0.0)), 1.0)]
    n = A.shape[0]
    if moving.size == 0:
        return n
    return int(min(max(n, math.ceil(2.0 * math.pi / (float(np.min(moving)) * period) - 1e-9)), 100_000))


def weight_ratio(A: Array, b: Array, M: Array, *, horizon: int | None = None) -> float:
    """max over k = 1..H of (A^(k-1) b)' M (A^(k-1) b), H = ``horizon`` (default: A's order).

    What one sample of a unit input b shows in the weighted output x' M x over the next H samples,
    at its largest: divided by the weight on the input (the LQR's R_u), or with b a noise input and
    M = C'C divided by the measurement noise's variance (the Kalman filter's R_d), it is the
    dimensionless ratio of a Riccati problem's two weights in the plant's own units, which alone
    (not the weights' sizes) decides the solution's numerics.

    Examples
    --------
    >>> round(weight_ratio(np.array([[1.0]]), np.array([0.5]), np.eye(1)), 6)  # an integrator: 0.5^2
    0.25
    """
    v = np.asarray(b, float).copy()
    best = 0.0
    for _ in range(A.shape[0] if horizon is None else max(horizon, A.shape[0])):
        best = max(best, float(v @ M @ v))
        v = A @ v
    return best


def _unit_circle_defects(A: Array, B: Array, *, tol: float = 1e-9) -> list[tuple[complex, Array]]:
    """Eigenvalues with |lambda| >= 1 that B cannot move (PBH test).

    Each comes with the direction the input cannot reach: the left null vector w of
    ``[A - lambda I, B]`` (w' A = lambda w', w' B = 0), which names the state at fault.
    """
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A)), float(np.linalg.norm(B)))
    out = []
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - 1e-9:
            continue
        if abs(lam - 1.0) < 1e-6:  # an integrator: a repeated eigenvalue 1 (rigid body and random-walk
            lam = 1.0  # friction) is computed only to about sqrt(eps), which would blur the rank test
        U, s, _ = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]))
        if s[-1] < tol * scale:
            out.append((complex(lam), U[:, -1]))
    return out


def solve_dare(
    A: Array,
    B: Array,
    Q: Array,
    R: Array,
    *,
    what: str,
    state_names: Sequence[str] | None = None,
) -> Array:
    """Stabilising solution S of S = A'SA - A'SB (B'SB + R)^-1 B'SA + Q.

    Parameters
    ----------
    A, B, Q, R
        2-D arrays of compatible shapes.
    what
        A phrase naming the problem for error messages, e.g. ``"LQR on the rigid body and modes"``.
    state_names
        Names of the states, used to say which one is at fault.

    Raises
    ------
    DesignError
        When an eigenvalue on or outside the unit circle cannot be moved by B, or the
        solver fails, or the result does not stabilise ``A - B K``.

    Examples
    --------
    >>> import numpy as np
    >>> S = solve_dare(np.array([[1.0]]), np.array([[1.0]]), np.eye(1), np.eye(1), what="demo")
    >>> round(float(S[0, 0]), 6)
    1.618034
    """
    names = list(state_names) if state_names is not None else [f"x{i + 1}" for i in range(A.shape[0])]
    defects = _unit_circle_defects(A, B)
    if defects:
        lam, vec = defects[0]
        state = names[int(np.argmax(np.abs(vec)))]
        hint = ""
        if abs(lam - 1.0) < 1e-9:
            hint = (
                "; a random-walk state (e.g. friction with tau = inf) cannot be moved by u, so "
                "solve the regulator on the rigid body and modes and cancel the friction with "
                "the gain -1/(K_c K_T) as in eq. (16)"
            )
        raise DesignError(
            f"{what}: the Riccati equation has no stabilising solution: the eigenvalue "
            f"{lam.real:.6g}{lam.imag:+.3g}j, mostly in state {state!r}, lies on or outside "
            f"the unit circle and the input cannot move it{hint}"
        )
    try:
        S = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"{what}: the Riccati solver failed ({exc})") from None
    K = np.linalg.solve(B.T @ S @ B + R, B.T @ S @ A)
    rho = max(abs(np.linalg.eigvals(A - B @ K)))
    if not np.all(np.isfinite(S)) or rho >= 1.0:
        raise DesignError(
            f"{what}: the Riccati solution does not stabilise the loop (spectral radius {rho:.6g}); "
            "check that every unstable or marginal mode is reachable and seen by the weights"
        )
    return np.asarray(0.5 * (S + S.T))
