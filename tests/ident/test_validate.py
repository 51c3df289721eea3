"""``validate``: the plant simulated in the log's closed loop against the log.

A noise-free, frictionless experiment is fitted exactly by its own plant, in time and on the
FRF: the simulator's substep loop and the fit's ZOH model are two implementations of the
same sampled plant. On a noisy log, the identified plant predicts the true plant's response
to within the noise left in the period average, and a plant with a wrong mode does not.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.ident import identify, validate
from tests._helpers import load
from tests.ident._data import SUBSTEPS, experiment

#: Friction a linear viscous damper (no Coulomb part), so that the true plant is linear and known.
VISCOUS = {"law": "coulomb_viscous", "coulomb_torque": 0.0, "coulomb_viscous": {"viscous_coefficient": 70.0}}


def test_a_noise_free_frictionless_log_is_fitted_exactly_by_its_own_plant() -> None:
    s = load({"sampling": {"substeps": 8}, "friction": {"coulomb_torque": 0.0}, "base_motion": {"drive_psd": 0.0},
              "gyro_noise": {"psd": 0.0}})
    v = validate(experiment(s, seconds=6, seed=1), scenario=s)
    (plant,) = v.models
    assert plant.time_percent == pytest.approx(100.0, abs=1e-6)
    assert plant.period_percent == pytest.approx(100.0, abs=1e-6)
    assert plant.frf_percent == pytest.approx(100.0, abs=1e-5)  # the high-pass transient is dropped to e^-16


def test_a_negative_friction_damping_is_not_simulated_and_said_so() -> None:
    s = load({"sampling": {"substeps": 4}})
    v = validate(experiment(s, seconds=6, seed=1), scenario=s, friction_damping=-3.0)
    assert len(v.models) == 1 and "not positive" in v.notes[0]


@pytest.mark.slow
def test_the_identified_plant_predicts_the_true_one_within_the_noise_and_a_wrong_one_does_not() -> None:
    s = load({"sampling": {"substeps": SUBSTEPS}, "friction": VISCOUS})
    log = experiment(s, seconds=30, seed=4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        result = identify(log, scenario=s, modes=1)
        mode = s.gimbal.modes[0]
        wrong = dataclasses.replace(s, gimbal=dataclasses.replace(
            s.gimbal, modes=(dataclasses.replace(mode, frequency_hz=0.95 * mode.frequency_hz),)))
    b, b_se = result.parameter("friction_damping")
    true, ident, off = (validate(log, scenario=x, friction_damping=d).models[-1]
                        for x, d in ((s, 70.0), (result.scenario, b), (wrong, 70.0)))
    v = validate(log, scenario=s)
    z_bar = v.measured_period
    noise = (1.0 - v.noise_limit[1] / 100.0) * np.linalg.norm(z_bar - z_bar.mean())  # ||noise left in the average||
    assert np.linalg.norm(ident.period_response - true.period_response) < 3.0 * noise
    assert np.linalg.norm(off.period_response - true.period_response) > 3.0 * noise
    assert ident.period_percent > off.period_percent and ident.frf_percent > off.frf_percent
    assert abs(b - 70.0) < 3.0 * b_se  # with a linear damper the fitted friction damping is its coefficient


def test_a_period_other_than_the_logs_is_an_error() -> None:
    s = load({"sampling": {"substeps": 4}})
    log = experiment(s, seconds=4, seed=1)
    with pytest.raises(ConfigError, match="the log was sampled at 0.0025 s") as info:
        validate(log, scenario=load({"sampling": {"period": 0.001}}))
    assert info.value.key == "sampling.period"


def test_a_sidecar_without_the_stabilising_pi_is_an_error() -> None:
    s = load({"sampling": {"substeps": 4}})
    log = experiment(s, seconds=4, seed=1)
    bare = dataclasses.replace(log, meta={k: v for k, v in log.meta.items() if k != "controller"})
    with pytest.raises(ConfigError, match="needs the stabilising controller") as info:
        validate(bare, scenario=s)
    assert info.value.key == "controller"
