"""The one form of every fixed-gain controller (docs/architecture.md).

    u_lin = C_c x_c + D_c [z, cmd]
    u     = clip(u_lin, -u_max, u_max)
    x_c  <- A_c x_c + B_c [z, cmd] + E_c (u - u_lin)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gimbalstab.design.lqg import LQGDesign
from gimbalstab.errors import ConfigError
from gimbalstab.model.lti import DiscreteSS

Array = np.ndarray


@dataclass(frozen=True)
class FixedGainForm:
    """A linear discrete controller followed by a saturation whose output is fed back.

    Attributes
    ----------
    A_c, B_c, C_c, D_c, E_c
        Shapes (n, n), (n, 2), (n,), (2,), (n,). Inputs are ``[z (V), cmd (V)]``.
    saturation
        u_max, V.
    period
        Sample period, s.
    F_c, F_d
        Optional diagnostic output ``y_d = F_c x_c + F_d [z, cmd]``, shapes (n,) and (2,),
        evaluated with the state before its update (for the LQG, the friction estimate
        T_f hat, in-oz). None when the controller has none.
    """

    A_c: Array
    B_c: Array
    C_c: Array
    D_c: Array
    E_c: Array
    saturation: float
    period: float
    F_c: Array | None = None
    F_d: Array | None = None

    @property
    def order(self) -> int:
        return int(self.A_c.shape[0])

    def check(self, *, where: str = "form") -> None:
        """Refuse a form that no controller can run: a matrix of the wrong shape or with a non-finite or
        complex entry, or a u_max or period that is not a finite number > 0.

        Raises
        ------
        ConfigError
            Keyed ``<where>.<name>``, e.g. ``controller.saturation`` for a design file's.
        """
        n = self.A_c.shape[0] if np.ndim(self.A_c) == 2 else -1
        expected = {"A_c": (n, n), "B_c": (n, 2), "C_c": (n,), "D_c": (2,), "E_c": (n,)}
        if self.F_c is not None or self.F_d is not None:
            expected |= {"F_c": (n,), "F_d": (2,)}
        for name, shape in expected.items():
            value = np.asarray(getattr(self, name))
            if n < 0 or value.shape != shape:
                want = "(n, n)" if n < 0 else str(shape)
                raise ConfigError(f"{name} must have shape {want}, found {value.shape}", key=f"{where}.{name}")
            if value.dtype.kind not in "fiu" or not np.all(np.isfinite(value)):
                raise ConfigError(f"{name} must hold finite real numbers", key=f"{where}.{name}")
        for name in ("saturation", "period"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"must be a finite number > 0, found {value!r}", key=f"{where}.{name}")

    def linear(self) -> DiscreteSS:
        """The linear region as a system from ``[z, cmd]`` (V) to ``u_lin`` (V): u = u_lin, so E_c drops out."""
        n = self.order
        return DiscreteSS(
            A=self.A_c.reshape(n, n), B=self.B_c.reshape(n, 2), C=self.C_c.reshape(1, n),
            D=self.D_c.reshape(1, 2), dt=self.period,
        )

    def to_control(self) -> Any:
        """:meth:`linear` as a python-control ``StateSpace`` with inputs ``z, cmd`` and output ``u``, ``dt`` set.

        Examples
        --------
        >>> from gimbalstab.config import load_scenario
        >>> from gimbalstab.design import design_scenario
        >>> k = design_scenario(load_scenario()).controller().to_control()
        >>> k.input_labels, k.output_labels, k.dt
        (['z', 'cmd'], ['u'], 0.0025)
        """
        return self.linear().to_control(inputs=["z", "cmd"], outputs=["u"])


#: An entry of a controller matrix that is below this fraction of the sum of its terms' magnitudes is
#: zero: the gains it is made of (K, G from Riccati solutions) are accurate only to about 1e-14 of
#: themselves on any machine, so such an entry is a cancellation (the friction cancellation of
#: eq. 16 gives three) whose computed value is rounding, 1e-17 on one CPU and 0 on another.
ROUNDOFF_ZERO = 1e-12


def without_roundoff(value: Array, magnitude: Array) -> Array:
    """``value`` with each entry at most :data:`ROUNDOFF_ZERO` times ``magnitude`` (the sum of the |terms|
    that made it) set to exactly 0, so that the sparsity, the generated C and its operation count
    are the same on every machine.

    Examples
    --------
    >>> without_roundoff(np.array([1e-17, 0.5]), np.array([82.8, 1.0])).tolist()
    [0.0, 0.5]
    """
    return np.where(np.abs(value) <= ROUNDOFF_ZERO * magnitude, 0.0, value)


def lqg_fixed_gain(design: LQGDesign, *, friction_estimate: bool = False) -> FixedGainForm:
    """The LQG of eqs. (10), (11), (16) in fixed-gain form, with x_c the prior x_bar_k (and u_{k-1} when delayed).

    x_hat = (I - K C) x_bar + K z - 10 K cmd; u_lin = -G x_hat - g_u u_{k-1} + g_c cmd;
    x_bar' = A_d x_hat + B_0 u_k + B_1 u_{k-1} and u_{k-1}' = u_k, with u_k the applied
    (saturated) control. Without delay u_{k-1} acts on nothing and is left out, so x_c = x_bar.
    With ``friction_estimate``, the diagnostic row (F_c, F_d) gives T_f hat (in-oz), the
    friction state of x_hat. Entries that cancel to rounding are exactly 0 (:func:`without_roundoff`);
    each ``m_`` array is the sum of the |terms| of its namesake.
    """
    p = design.plant
    n = p.Ad.shape[0]
    K, G, C = design.K, design.G, p.C
    I_KC = np.eye(n) - np.outer(K, C)
    m_I_KC = np.eye(n) + np.abs(np.outer(K, C))
    Hz = K  # x_hat's gain on z
    Hc = -design.error_gain * K  # x_hat's gain on cmd
    g_u, g_c = design.previous_control_gain, design.command_gain
    C_c = np.append(-G @ I_KC, -g_u)
    m_C_c = np.append(np.abs(G) @ m_I_KC, abs(g_u))
    D_c = np.array([-G @ Hz, -G @ Hc + g_c])
    m_D_c = np.array([np.abs(G) @ np.abs(Hz), np.abs(G) @ np.abs(Hc) + abs(g_c)])
    E_c = np.append(p.B0, 1.0)
    A_c, m_A_c = np.zeros((n + 1, n + 1)), np.zeros((n + 1, n + 1))
    A_c[:n, :n], m_A_c[:n, :n] = p.Ad @ I_KC, np.abs(p.Ad) @ m_I_KC
    A_c[:n, n], m_A_c[:n, n] = p.B1, np.abs(p.B1)
    A_c += np.outer(E_c, C_c)  # x_c' gets E_c u = E_c (u_lin + (u - u_lin))
    m_A_c += np.outer(np.abs(E_c), m_C_c)
    B_c, m_B_c = np.zeros((n + 1, 2)), np.zeros((n + 1, 2))
    B_c[:n] = np.column_stack([p.Ad @ Hz, p.Ad @ Hc])
    m_B_c[:n] = np.column_stack([np.abs(p.Ad) @ np.abs(Hz), np.abs(p.Ad) @ np.abs(Hc)])
    B_c += np.outer(E_c, D_c)
    m_B_c += np.outer(np.abs(E_c), m_D_c)
    A_c, B_c = without_roundoff(A_c, m_A_c), without_roundoff(B_c, m_B_c)
    C_c, D_c = without_roundoff(C_c, m_C_c), without_roundoff(D_c, m_D_c)
    f = p.states.friction
    F_c = np.append(without_roundoff(I_KC[f], m_I_KC[f]), 0.0)  # T_f hat = x_hat[friction]
    F_d = np.array([Hz[f], Hc[f]])
    m = n + 1 if p.delayed else n
    return FixedGainForm(
        A_c=A_c[:m, :m].copy(),
        B_c=B_c[:m].copy(),
        C_c=C_c[:m].copy(),
        D_c=D_c,
        E_c=E_c[:m].copy(),
        saturation=design.saturation,
        period=p.period,
        F_c=F_c[:m].copy() if friction_estimate else None,
        F_d=F_d if friction_estimate else None,
    )
