"""The injection controller: u = clip(inner u + r), then r = 0 after the excitation ends."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.controllers import FixedGainController, InjectionController
from gimbalstab.design.pi_notch import PINotchSpec
from gimbalstab.errors import ConfigError


def test_adds_the_excitation_to_the_inner_controller_and_saturates() -> None:
    spec = PINotchSpec(kp=0.5, integral_corner_hz=1.0, period=0.001, saturation=10.0)
    inner, reference = FixedGainController(spec.controller()), FixedGainController(spec.controller())
    r = np.array([0.3, -0.2, 9.9, 0.0])
    c = InjectionController(inner, excitation=r, saturation=1.0)
    c.reset()
    reference.reset()
    for k, z in enumerate([0.1, 0.4, 0.2, -0.3, 0.5]):
        expected = float(np.clip(reference.step(z, 0.0) + (r[k] if k < len(r) else 0.0), -1.0, 1.0))
        assert c.step(z, 0.0) == pytest.approx(expected, abs=1e-15)
    c.reset()
    assert c.step(0.0, 0.0) == pytest.approx(0.3)  # rewound


def test_rejects_a_nan_excitation() -> None:
    spec = PINotchSpec(kp=0.5, integral_corner_hz=1.0, period=0.001, saturation=10.0)
    with pytest.raises(ConfigError, match="finite 1-D"):
        InjectionController(FixedGainController(spec.controller()), excitation=np.array([0.0, np.nan]),
                            saturation=1.0)
