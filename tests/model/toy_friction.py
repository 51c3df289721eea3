"""A friction law that is not part of the package: what adding a law takes, and nothing more.

T_f = b v, a linear damper on the relative rate, with its ``[friction.linear_damper]`` table and
its compiled step. tests/model/test_friction_registry.py adds it with one registry line: at run
time with ``registry.register`` (then without its compiled step, which only a built-in entry
gets), and as one more ``BUILT_IN`` entry of a copy of the package, where the kernel runs it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba.extending import register_jitable

from gimbalstab.params import FrictionParams
from gimbalstab.params_library import check_finite, nonnegative


@register_jitable
def linear_damper_step(p: Any, rel: float, s: float, h: float, stick: float) -> tuple[float, float]:
    """T_f = b v, ``p = [b]``; the (empty) state passes through."""
    return p[0] * rel, s


@dataclass(frozen=True, kw_only=True)
class LinearDamperParams:
    """[friction.linear_damper]: T_f = b v."""

    coefficient: float = 2.0  # b, in-oz s/rad

    def __post_init__(self) -> None:
        check_finite(self)
        nonnegative(self, "coefficient")


@dataclass(frozen=True)
class LinearDamper:
    """T_f = b v (in-oz), memoryless."""

    coefficient: float  # b, in-oz s/rad

    code: ClassVar[int] = -1  # set by the registry
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @classmethod
    def from_table(cls, p: FrictionParams, table: LinearDamperParams) -> LinearDamper:
        return cls(coefficient=table.coefficient)

    @property
    def params(self) -> np.ndarray:
        return np.array([self.coefficient])

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def step(self, state: np.ndarray, rel_rate: float, h: float, external_torque: float) -> tuple[float, np.ndarray]:
        return linear_damper_step((self.coefficient,), rel_rate, 0.0, h, external_torque)[0], state
