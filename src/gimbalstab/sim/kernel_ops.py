"""The compiled kernel's small linear-algebra helpers (:mod:`gimbalstab.sim.kernel`), written out for numba.

numba inlines them into the kernel's loop; :mod:`gimbalstab.sim.kernel_cache` hashes this module with the kernel's.
"""

from __future__ import annotations

import numba
import numpy as np

from gimbalstab.sim import kernel_cache  # noqa: F401 - before any cached function: drops a stale cache


@numba.njit(cache=True)
def _step(Phi: np.ndarray, Gamma: np.ndarray, x: np.ndarray, d: float, xn: np.ndarray) -> None:  # pragma: no cover
    """x <- Phi x + Gamma d, in place."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Phi[i, j] * x[j]
        xn[i] = acc + Gamma[i] * d
    for i in range(n):
        x[i] = xn[i]


@numba.njit(cache=True, inline="always")
def _add(x: np.ndarray, g: np.ndarray, a: float) -> None:  # pragma: no cover - compiled
    """x <- x + g a, in place."""
    for i in range(x.shape[0]):
        x[i] = x[i] + g[i] * a


@numba.njit(cache=True, inline="always")
def _dot(a: np.ndarray, x: np.ndarray) -> float:  # pragma: no cover - compiled
    acc = 0.0
    for i in range(x.shape[0]):
        acc += a[i] * x[i]
    return acc


@numba.njit(cache=True, inline="always")
def _row_dot(M: np.ndarray, i: int, x: np.ndarray) -> float:  # pragma: no cover - compiled
    """Row i of M times x (indexing M itself: a row view would cost reference counting)."""
    acc = 0.0
    for j in range(x.shape[0]):
        acc += M[i, j] * x[j]
    return acc
