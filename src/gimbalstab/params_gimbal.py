"""The torque-to-LOS-rate path: a rigid body plus modes, or any SISO LTI model ([gimbal.lti]).

Pure data, validated on construction, like the rest of :mod:`gimbalstab.params` (which
re-exports these). An LTI model also has a modal form: the inertia from its rigid-body
residue and one mode per complex pole pair (docs/model.md). :meth:`LtiBodyParams.modal_form`
is the one place that derives it; the notch placement, the PSD bands and the Nyquist check
read it through :attr:`GimbalParams.modes`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import Field, dataclass, field, fields
from typing import Any

import numpy as np

from gimbalstab.errors import ConfigError
from gimbalstab.params_library import check_finite, nonnegative, positive

#: A pole |s| <= RIGID_POLE_TOL * max(1, largest |pole|) counts as the rigid body's pole at s = 0.
RIGID_POLE_TOL = 1e-8
#: The largest condition number of the eigenvectors for which an LTI model's residues are computed.
MAX_EIGVEC_COND = 1e10


def rigid_body_poles(poles: np.ndarray) -> np.ndarray:
    """Mask of the poles that sit at s = 0 (to :data:`RIGID_POLE_TOL` of the largest pole)."""
    size = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    return np.asarray(np.abs(poles) <= RIGID_POLE_TOL * size)


def written_fields(table: Any) -> tuple[Field[Any], ...]:
    """The fields of a parameter dataclass that its TOML table holds.

    Left out: an optional table that is not there (None), the data read from a CSV file
    (``metadata["from_file"]``; the table's ``file`` key stands for them) and the values
    derived from another field that is set (``metadata["derived_from"]``: a gimbal's inertia
    and modes when it has ``lti``).
    """
    return tuple(
        f for f in fields(table)
        if getattr(table, f.name) is not None and not f.metadata.get("from_file")
        and not (f.metadata.get("derived_from") and getattr(table, f.metadata["derived_from"]) is not None)
    )


@dataclass(frozen=True, kw_only=True)
class ModeParams:
    """One flexible mode of the torque-to-LOS-rate path: alpha s / (s^2 + 2 zeta w s + w^2)."""

    frequency_hz: float  # w / (2 pi), Hz
    damping: float  # zeta, dimensionless
    modal_gain: float  # alpha, (rad/s)/(in-oz s); negative on the brassboard (non-collocated)

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "frequency_hz")
        nonnegative(self, "damping")

    @property
    def frequency(self) -> float:
        """w, rad/s."""
        return 2.0 * math.pi * self.frequency_hz


def _numbers(value: Any, key: str, *, nested: str) -> tuple[float, ...]:
    """A flat sequence of finite real numbers as floats; ``nested`` says what an array of arrays means here."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise ConfigError(f"must be an array of numbers, found {value!r}", key=key)
    if any(isinstance(v, Sequence | np.ndarray) and not isinstance(v, str) for v in value):
        raise ConfigError(f"{nested}; found an array of arrays {list(value)!r}", key=key)
    if any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
        raise ConfigError(f"must be an array of numbers, found {list(value)!r}", key=key)
    if not all(math.isfinite(v) for v in value):
        raise ConfigError(f"must hold finite numbers, found {list(value)!r}", key=key)
    return tuple(float(v) for v in value)


#: What an array of arrays in ``num`` or ``den`` would be, and why it is refused.
_NOT_SISO = ("must be a flat array of coefficients, highest power of s first: a transfer function here is SISO "
             "(torque in, one rate out); give a model with several outputs as A, B, C, D")


def _matrix(value: Any, key: str) -> tuple[tuple[float, ...], ...]:
    """A rectangular array of rows of finite numbers."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, str) or not all(
        isinstance(row, Sequence) and not isinstance(row, str) for row in value
    ):
        raise ConfigError(f"must be an array of rows (an array of arrays of numbers), found {value!r}", key=key)
    rows = tuple(_numbers(row, key, nested="must be an array of rows of numbers") for row in value)
    if len({len(row) for row in rows}) > 1:
        raise ConfigError(f"rows must all have the same length, found lengths {[len(r) for r in rows]}", key=key)
    return rows


def _shape(rows: tuple[tuple[float, ...], ...]) -> tuple[int, int]:
    return len(rows), len(rows[0]) if rows else 0


@dataclass(frozen=True, kw_only=True)
class LtiBodyParams:
    """[gimbal.lti]: the torque (in-oz) to rate (rad/s) path as one continuous SISO LTI model.

    Either a transfer function ``num``/``den`` (coefficients, highest power of s first) to
    the LOS rate, or a state space ``A``, ``B``, ``C`` (and ``D``, zero) with one input and
    one row of C per rate output, named by ``outputs``. ``los_output`` names the LOS rate
    (the gyro's input, the regulated rate), ``bearing_output`` the rigid-body rate a friction
    law may see (``friction.relative_rate = "bearing"``). The model must be strictly proper
    and have exactly one pole at s = 0 (the rigid body) and none in the right half-plane.
    """

    num: tuple[float, ...] = ()  # (rad/s)/(in-oz), coefficients of s^m .. s^0
    den: tuple[float, ...] = ()  # coefficients of s^n .. s^0
    A: tuple[tuple[float, ...], ...] = ()  # n x n, 1/s
    B: tuple[tuple[float, ...], ...] = ()  # n x 1, per in-oz
    C: tuple[tuple[float, ...], ...] = ()  # p x n, rad/s per state unit
    D: tuple[tuple[float, ...], ...] = ()  # p x 1, must be zero (or left out)
    outputs: tuple[str, ...] = ()  # names of the rows of C; y0, y1, ... when left out
    los_output: str = ""  # the LOS-rate output; may be left out when there is one output
    bearing_output: str = ""  # the rigid-body rate output, if any

    def __post_init__(self) -> None:
        tf = bool(self.num or self.den)
        ss = bool(self.A or self.B or self.C or self.D)
        if tf and ss:
            raise ConfigError("give a transfer function (num, den) or a state space (A, B, C, D), not both", key="num")
        if not (tf or ss):
            raise ConfigError("give the model as num and den (a transfer function) or as A, B, C (a state space)")
        set_ = functools.partial(object.__setattr__, self)
        if tf:
            set_("num", _numbers(self.num, "num", nested=_NOT_SISO))
            set_("den", _numbers(self.den, "den", nested=_NOT_SISO))
            self._check_tf()
        else:
            for name in "ABCD":
                set_(name, _matrix(getattr(self, name), name))
            self._check_ss()
        if not isinstance(self.outputs, Sequence) or not all(isinstance(n, str) and n for n in self.outputs):
            raise ConfigError(f"must be an array of non-empty names, found {self.outputs!r}", key="outputs")
        set_("outputs", tuple(self.outputs))
        self._check_outputs()
        self._check_poles()

    def _check_tf(self) -> None:
        num, den = np.trim_zeros(np.array(self.num), "f"), np.trim_zeros(np.array(self.den), "f")
        if den.size < 2:
            raise ConfigError(f"must have degree >= 1 (the rigid body's pole at s = 0), found {list(self.den)!r}",
                              key="den")
        if num.size == 0:
            raise ConfigError("must not be all zeros", key="num")
        if num.size > den.size:
            raise ConfigError(f"has degree {num.size - 1} above den's degree {den.size - 1}: the model is not proper",
                              key="num")
        if num.size == den.size:
            raise ConfigError(f"has degree {num.size - 1}, den's degree: the model is proper but not strictly proper "
                              "(a rate cannot follow a torque step at once)", key="num")

    def _check_ss(self) -> None:
        (n, m), (nb, mb), (p, mc) = _shape(self.A), _shape(self.B), _shape(self.C)
        if n == 0 or n != m:
            raise ConfigError(f"must be square with at least one row, found {n} x {m}", key="A")
        if mb != 1:
            raise ConfigError(f"must have one column, the torque input (a SISO plant), found {mb} columns", key="B")
        if nb != n:
            raise ConfigError(f"must have {n} rows, as A, found {nb}", key="B")
        if p == 0 or mc != n:
            raise ConfigError(f"must have {n} columns, as A, and at least one row, found {p} x {mc}", key="C")
        if self.D:
            if _shape(self.D) != (p, 1):
                raise ConfigError(f"must be {p} x 1, as C's rows by B's column, found {_shape(self.D)}", key="D")
            if any(v != 0.0 for row in self.D for v in row):
                raise ConfigError(f"must be zero: the model must be strictly proper (a rate cannot follow a torque "
                                  f"step at once), found {[list(r) for r in self.D]!r}", key="D")

    def _check_outputs(self) -> None:
        p = 1 if self.num else len(self.C)
        names = self.outputs
        if names and len(names) != p:
            raise ConfigError(f"must name the model's {p} output(s) (the rows of C), found {len(names)} names",
                              key="outputs")
        if len(set(names)) != len(names):
            raise ConfigError(f"must be distinct, found {list(names)!r}", key="outputs")
        if not self.los_output and p > 1:
            raise ConfigError(f"must name the LOS-rate output, one of {', '.join(self.output_names)}", key="los_output")
        for key in ("los_output", "bearing_output"):
            name = getattr(self, key)
            if name and name not in self.output_names:
                raise ConfigError(f"no output named {name!r}; the model's outputs are {', '.join(self.output_names)}",
                                  key=key)

    def _check_poles(self) -> None:
        A = self.matrices()[0]
        poles = np.linalg.eigvals(A)
        where = "den" if self.num else "A"
        if np.count_nonzero(rigid_body_poles(poles)) != 1:
            raise ConfigError(
                "needs exactly one pole at s = 0, the rigid body (a gimbal on bearings integrates torque into "
                f"rate); found poles {', '.join(f'{p:.4g}' for p in np.sort_complex(poles))}",
                key=where,
            )
        if np.any(poles.real > RIGID_POLE_TOL * max(1.0, float(np.max(np.abs(poles))))):
            raise ConfigError(f"has a pole in the right half-plane (an unstable plant), found poles "
                              f"{', '.join(f'{p:.4g}' for p in np.sort_complex(poles))}", key=where)
        self.modal_form()  # the residues exist and the rigid body shows in the LOS rate

    @property
    def output_names(self) -> tuple[str, ...]:
        """The outputs' names: ``outputs``, or ``("y0", "y1", ...)`` when it is left out."""
        return self.outputs or tuple(f"y{i}" for i in range(1 if self.num else len(self.C)))

    @property
    def los_index(self) -> int:
        """Row of C that is the LOS rate."""
        return self.output_names.index(self.los_output) if self.los_output else 0

    @property
    def bearing_index(self) -> int | None:
        """Row of C that is the rigid-body (bearing) rate, or None."""
        return self.output_names.index(self.bearing_output) if self.bearing_output else None

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the model; a transfer function in controllable canonical form."""
        if self.num:
            import scipy.signal  # only a transfer function needs it

            A, B, C, D = scipy.signal.tf2ss(self.num, self.den)
            return A, B, C, D
        A, B, C = (np.array(getattr(self, k), dtype=float) for k in "ABC")
        return A, B, C, np.zeros((C.shape[0], 1))

    @functools.cached_property
    def _modal(self) -> tuple[float, tuple[ModeParams, ...], float]:
        A, B, C, _ = self.matrices()
        c = C[self.los_index]
        lam, V = np.linalg.eig(A)
        where = "den" if self.num else "A"
        if not np.linalg.cond(V) < MAX_EIGVEC_COND:
            raise ConfigError("has repeated poles: its modal form (inertia and modes) is not defined; separate "
                              f"them, found poles {', '.join(f'{p:.4g}' for p in np.sort_complex(lam))}", key=where)
        residues = (c @ V) * np.linalg.solve(V, B)[:, 0]  # r_i of c (sI - A)^-1 B = sum_i r_i / (s - lam_i)
        rigid = int(np.flatnonzero(rigid_body_poles(lam))[0])
        r0 = float(residues[rigid].real)
        if not r0 > 0:
            raise ConfigError(f"the rigid-body residue 1/J of the LOS output ({self.output_names[self.los_index]}) "
                              f"must be > 0 (torque speeds the gimbal up), found {r0:.4g}", key="los_output")
        modes = [
            ModeParams(frequency_hz=float(abs(p)) / (2.0 * math.pi), damping=float(-p.real / abs(p)),
                       modal_gain=float(2.0 * r.real))
            for p, r in zip(lam, residues) if p.imag > 0
        ]
        modes.sort(key=lambda m: m.frequency_hz)
        return 1.0 / r0, tuple(modes), float(c @ B[:, 0])

    def modal_form(self) -> tuple[float, tuple[ModeParams, ...]]:
        """(J, modes): the inertia from the rigid-body residue, one mode per complex pole pair.

        A pole pair p, p* with residues r, r* of the LOS output is the mode of frequency
        |p| / 2 pi, damping -Re p / |p| and modal gain 2 Re r: the coefficient of s in its
        term (b1 s + b0) / (s^2 + 2 zeta w s + w^2), which is the brassboard's alpha (b0 = 0
        there). Real poles other than s = 0 are not modes. Sorted by frequency.
        """
        inertia, modes, _ = self._modal
        return inertia, modes

    @property
    def instant_gain(self) -> float:
        """C_los B, (rad/s)/(in-oz s): how the LOS rate first responds to a torque step."""
        return self._modal[2]


@dataclass(frozen=True, kw_only=True)
class GimbalParams:
    """Rigid body plus N >= 0 flexible modes: G(s) = 1/(J s) + sum_i alpha_i s / (s^2 + 2 zeta_i w_i s + w_i^2).

    The brassboard has one mode (Table I); ``modes = ()`` is a rigid body. With ``lti``
    the path is that model, and ``inertia`` and ``modes`` are its modal form
    (:meth:`LtiBodyParams.modal_form`): build it with :meth:`from_lti`.
    """

    inertia: float = field(metadata={"derived_from": "lti"})  # J, in-oz-s^2
    modes: tuple[ModeParams, ...] = field(default=(), metadata={"derived_from": "lti"})
    lti: LtiBodyParams | None = None  # the path as one LTI model, in place of the blocks

    def __post_init__(self) -> None:
        check_finite(self)
        positive(self, "inertia")
        if not isinstance(self.modes, tuple) or not all(isinstance(m, ModeParams) for m in self.modes):
            raise ConfigError(f"must be a tuple of ModeParams, found {self.modes!r}", key="modes")
        if self.lti is not None:
            inertia, modes = self.lti.modal_form()
            for key, mine, its in (("inertia", self.inertia, inertia), ("modes", self.modes, modes)):
                if mine != its:
                    raise ConfigError(f"cannot be set with gimbal.lti: it is the LTI model's modal form ({its!r}); "
                                      f"change gimbal.lti instead, found {mine!r}", key=key)

    @classmethod
    def from_lti(cls, lti: LtiBodyParams) -> GimbalParams:
        """The gimbal whose path is ``lti``, with its modal form as ``inertia`` and ``modes``.

        Examples
        --------
        >>> g = GimbalParams.from_lti(LtiBodyParams(num=(1.0,), den=(2.0, 0.0)))
        >>> g.inertia, g.modes
        (2.0, ())
        """
        inertia, modes = lti.modal_form()
        return cls(inertia=inertia, modes=modes, lti=lti)

    @property
    def instant_gain(self) -> float:
        """1/J + sum_i alpha_i, (rad/s)/(in-oz s): how the LOS rate first responds to a torque step."""
        if self.lti is not None:
            return self.lti.instant_gain
        gain = 1.0 / self.inertia
        for mode in self.modes:
            gain += mode.modal_gain
        return gain
