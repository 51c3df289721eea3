"""The discrete algebraic Riccati equation, with errors that explain themselves."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg

from gimbalstab.errors import DesignError

Array = np.ndarray

#: The range of :func:`weight_ratio` over which a design's weights are valid: sqrt(eps) to 1 / eps
#: (1.5e-8 to 4.5e15). Below it, a marginal pole (the rigid body's, the random-walk friction's, both
#: at 1) is moved by about sqrt(ratio) < 1.2e-4: within four digits of the sqrt(eps) to which a
#: repeated eigenvalue at 1 is computed. Above it, the problem's other weight is smaller than the
#: rounding of this one and is lost. Where the Riccati solver fails out there depends on the CPU
#: (on the brassboard, from ratios of 1e-17 and 1e23); inside the range it does not (docs/model.md).
WEIGHT_RATIO_RANGE = (float(np.sqrt(np.finfo(float).eps)), float(1.0 / np.finfo(float).eps))


def weight_ratio(A: Array, b: Array, M: Array) -> float:
    """max over k = 1..n of (A^(k-1) b)' M (A^(k-1) b), n = A's order.

    What one sample of a unit input b shows in the weighted output x' M x over the next n samples,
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
    for _ in range(A.shape[0]):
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
