"""A gimbal from a python-control or scipy.signal torque-to-rate model: the same design as the blocks."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from gimbalstab.analysis.loop import continuous_plant_model, fixed_gain_loop
from gimbalstab.controllers import PaperLQG
from gimbalstab.design import design_lqg, design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.model import GimbalModel
from gimbalstab.sim import sampled_plant
from tests._helpers import load
from tests._plants import two_mode
from tests.sim.test_kernel import SIGNALS, SLOPE, assert_close, both

FREQ = np.array([0.5, 5.0, 50.0, 120.0, 166.0, 190.0])  # Hz


def brassboard_tf(scenario):
    """1/(J s) + sum alpha s / (s^2 + 2 zeta w s + w^2) as a python-control transfer function."""
    s = control.tf("s")
    g = 1 / (scenario.gimbal.inertia * s)
    for m in scenario.gimbal.modes:
        g = g + m.modal_gain * s / (s**2 + 2 * m.damping * m.frequency * s + m.frequency**2)
    return g


def blocks(scenario, sys, **kw) -> GimbalModel:
    return GimbalModel.from_lti(sys, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator, **kw)


def _design(scenario, model):
    return design_lqg(model, estimator=scenario.estimator, regulator=scenario.regulator,
                      period=scenario.sampling.period, saturation=scenario.actuator.saturation)


@pytest.mark.parametrize("make", [load, two_mode])
def test_transfer_function_gives_the_presets_design(make) -> None:
    s = make()
    ref, d = design_scenario(s), _design(s, blocks(s, brassboard_tf(s)))
    # the same controller: its poles and its transfer functions from z and cmd to u
    np.testing.assert_allclose(np.sort_complex(d.estimator_poles), np.sort_complex(ref.estimator_poles), rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(d.regulator_poles), np.sort_complex(ref.regulator_poles), rtol=1e-8)
    assert d.command_gain == pytest.approx(ref.command_gain, rel=1e-8)
    f = FREQ[FREQ < 0.5 / s.sampling.period]
    np.testing.assert_allclose(d.controller().linear().frequency_response(f),
                               ref.controller().linear().frequency_response(f), rtol=1e-8)
    assert d.G[d.plant.states.friction] == ref.G[ref.plant.states.friction]


def test_scipy_state_space_and_zpk_work_too() -> None:
    s = load()
    ref = design_scenario(s)
    tf = brassboard_tf(s)
    num, den = np.asarray(tf.num[0][0]), np.asarray(tf.den[0][0])
    for sys in (scipy.signal.TransferFunction(num, den), scipy.signal.ZerosPolesGain(*scipy.signal.tf2zpk(num, den))):
        d = _design(s, blocks(s, sys))
        np.testing.assert_allclose(d.controller().linear().frequency_response(FREQ),
                                   ref.controller().linear().frequency_response(FREQ), rtol=1e-8)


def test_lti_plant_simulates_and_its_bearing_output_feeds_friction() -> None:
    s = load({"friction": {"relative_rate": "bearing"}})
    sv = control.tf("s")
    (mode,) = s.gimbal.modes
    w, z, a, J = mode.frequency, mode.damping, mode.modal_gain, s.gimbal.inertia
    rigid, flex = control.ss(1 / (J * sv)), control.ss(a * sv / (sv**2 + 2 * z * w * sv + w * w))
    A = scipy.linalg.block_diag(rigid.A, flex.A)
    B = np.vstack([rigid.B, flex.B])
    C = np.vstack([np.hstack([rigid.C, flex.C]), np.hstack([rigid.C, np.zeros_like(flex.C)])])  # LOS, rigid body
    two = control.ss(A, B, C, np.zeros((2, 1)), outputs=["los", "bearing"])
    m = blocks(s, two, los_output="los", bearing_output="bearing")
    plant, ref_plant = sampled_plant(s, model=m), sampled_plant(s)
    # the bearing row: torque to it is 1/(J s), as the block model's
    c = m.states.relative_rate("bearing")
    assert float(c @ m.truth.B[:, 0]) == pytest.approx(1.0 / J, rel=1e-10)
    d = _design(s, m)
    fast, ref = both(plant, PaperLQG(d), duration=0.5)
    assert_close(fast, ref, names=SIGNALS, friction_slope=SLOPE)
    # and it is the brassboard's loop: the same LOS rate as the block model's, to the realisation's rounding
    block_run, _ = both(ref_plant, PaperLQG(design_scenario(s)), duration=0.5)
    np.testing.assert_allclose(fast.los_rate, block_run.los_rate, atol=1e-7 * np.max(np.abs(block_run.los_rate)))
    loop = fixed_gain_loop(s, d.controller(), continuous_plant=continuous_plant_model(s, model=m))
    assert loop.spectral_radius() < 1.0


@pytest.mark.parametrize(
    "sys, kw, message",
    [
        (control.tf([[[1.0], [1.0]]], [[[7.34, 0.0], [1.0, 0.0]]]), {}, "must have one input, the torque"),
        (control.tf([1.0, 0.0, 0.0], [7.34, 0.0]), {}, "must be a proper torque-to-rate model"),
        (control.tf([1.0, 0.0], [7.34, 0.0]), {}, "must be strictly proper"),
        (control.tf([1.0], [1.0, 3.0]), {}, "needs exactly one rigid-body pole at s = 0"),
        (control.tf([1.0], [7.34, 0.0], dt=0.001), {}, "must be a continuous-time system"),
        (control.tf([1.0], [7.34, 0.0]), {"los_output": "gyro"}, "no output named 'gyro'; the model's outputs are y[0]"),
        ("1/(J s)", {}, "must be a python-control or scipy.signal LTI system"),
    ],
)
def test_bad_lti_models_are_named(sys, kw, message: str) -> None:
    s = load()
    with pytest.raises(ConfigError, match="^(from_lti|los_output): " + message.replace("(", r"\(").replace("[", r"\[")):
        blocks(s, sys, **kw)


def test_bearing_friction_needs_a_bearing_output() -> None:
    s = load({"friction": {"relative_rate": "bearing"}})
    with pytest.raises(ConfigError, match=r"^friction\.relative_rate: this plant has no bearing-rate output"):
        sampled_plant(s, model=blocks(s, brassboard_tf(s)))
