"""Base-motion generators: each gives the base rate at the start of every plant substep.

Every model has ``generate(n, rng) -> np.ndarray`` of ``n`` base rates (rad/s) on the
substep grid t_j = j h, and is built by :func:`base_motion_model` from the scenario's
``[base_motion]`` table and the substep h.

========== ================================================ =====================
model      what                                             class
========== ================================================ =====================
shaped     eq. (17) driven by white noise (the default)     :class:`ShapedBaseMotion`
psd_table  Gaussian record with a one-sided PSD table       :class:`PsdTableBaseMotion`
sinusoids  sum of sinusoids                                 :class:`SinusoidalBaseMotion`
recorded   recorded time series, linearly resampled         :class:`RecordedBaseMotion`
========== ================================================ =====================
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from gimbalstab.model.basemotion.deterministic import RecordedBaseMotion, SinusoidalBaseMotion
from gimbalstab.model.basemotion.shaped import (  # noqa: F401
    ShapedBaseMotion,
    _draw,
    _plain,
    draw_stationary,
    shaping_filter,
)
from gimbalstab.model.basemotion.spectral import PsdTableBaseMotion, interpolate_psd
from gimbalstab.params import BaseMotionParams

# _draw and _plain stay importable from here, where the simulator and its tests found them
# before this module became a package.


class BaseMotionModel(Protocol):
    """Anything that yields a base-rate record on the substep grid."""

    def generate(self, n: int, rng: np.random.Generator) -> np.ndarray: ...


def base_motion_model(p: BaseMotionParams, *, substep: float) -> BaseMotionModel:
    """The generator that ``p.model`` names, at substep ``substep`` (s).

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> import warnings; warnings.simplefilter("ignore")
    >>> type(base_motion_model(load_scenario().base_motion, substep=0.0025 / 64)).__name__
    'ShapedBaseMotion'
    """
    if p.model == "psd_table":
        return PsdTableBaseMotion.build(p.psd_table, substep=substep)
    if p.model == "sinusoids":
        return SinusoidalBaseMotion.build(p.sinusoids, substep=substep)
    if p.model == "recorded":
        return RecordedBaseMotion.build(p.recorded, substep=substep)
    return ShapedBaseMotion.build(p, substep=substep)


__all__ = [
    "BaseMotionModel",
    "PsdTableBaseMotion",
    "RecordedBaseMotion",
    "ShapedBaseMotion",
    "SinusoidalBaseMotion",
    "base_motion_model",
    "draw_stationary",
    "interpolate_psd",
    "shaping_filter",
]
