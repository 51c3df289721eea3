"""A friction law that is not part of the package: what adding a law takes, and nothing more.

T_f = b v, a linear damper on the relative rate, with its ``[friction.linear_damper]`` table.
The registry line that adds it is :data:`ENTRY` (registered by the tests that use it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from gimbalstab.model.friction.registry import FrictionLawEntry
from gimbalstab.params import FrictionParams
from gimbalstab.params_library import check_finite, nonnegative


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
        return self.coefficient * rel_rate, state


ENTRY = FrictionLawEntry("linear_damper", LinearDamper, LinearDamperParams, None)
