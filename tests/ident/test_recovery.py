"""Recovery from simulated closed-loop experiments: friction, base motion and gyro noise on.

A 30 s multisine (5 Hz to 95 % of Nyquist, 2 V rms, one-second periods) under the default
stabilising PI and its default rate bias, on the brassboard and on the two-mode gimbal, five
seeds each. Reduced size for CI: the plant takes 16 substeps per sample instead of the
preset's 64; two seeds of the brassboard run at 64.
"""

from __future__ import annotations

import warnings

import pytest

from gimbalstab.errors import ConfigWarning
from gimbalstab.ident import identify
from tests._helpers import load
from tests._plants import two_mode
from tests.ident._data import SUBSTEPS, experiment, true_theta

#: Tolerances of the recovery, relative: mode frequency, damping, modal gain, rigid-body gain.
TOLERANCE = {"frequency_hz": 0.01, "damping": 0.25, "gain_per_volt": 0.10, "rigid_body_gain": 0.03}


def scenario(which: str):  # type: ignore[no-untyped-def]
    sub = {"substeps": SUBSTEPS}
    return load({"sampling": sub}) if which == "brassboard" else two_mode(sampling=sub)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("which", ["brassboard", "two_mode"])
def test_identify_recovers_the_plant_within_tolerance_and_three_standard_errors(which: str, seed: int) -> None:
    s = scenario(which)
    log = experiment(s, seconds=30, seed=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigWarning)  # no mode may come out unresolved
        warnings.filterwarnings("ignore", message=".*Nyquist", category=ConfigWarning)
        result = identify(log, scenario=s, modes=len(s.gimbal.modes))
    for name, true in true_theta(s).items():
        value, se = result.parameter(name)
        tol = TOLERANCE[name.split(".")[-1]]
        assert abs(value - true) <= tol * abs(true), f"{name}: {value:.6g} vs {true:.6g} (tolerance {tol:.0%})"
        assert abs(value - true) <= 3.0 * se, f"{name}: {value:.6g} vs {true:.6g}, standard error {se:.3g}"
    assert result.gimbal.inertia == pytest.approx(s.gimbal.inertia, rel=0.03)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 3])
def test_at_the_presets_substeps_the_plant_is_recovered_as_well(seed: int) -> None:
    """At 64 substeps every parameter meets its tolerance and lies within 3 standard errors.

    These two seeds put the damping at +27 % and -23 % (4.5 and 3.8 standard errors) without the
    rate bias (docs/identification.md, "What friction does to the mode").
    """
    s = load()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        result = identify(experiment(s, seconds=30, seed=seed), scenario=s, modes=1)
    for name, true in true_theta(s).items():
        value, se = result.parameter(name)
        tol = TOLERANCE[name.split(".")[-1]]
        assert abs(value - true) <= tol * abs(true) and abs(value - true) <= 3.0 * se, (name, value, true, se)


@pytest.mark.slow
@pytest.mark.parametrize("signal", ["chirp", "prbs"])
def test_chirp_and_prbs_experiments_find_the_mode_and_the_rigid_body(signal: str) -> None:
    import numpy as np

    from gimbalstab.ident import ExcitationSpec, design_excitation, run_experiment

    s = scenario("brassboard")
    e = design_excitation(ExcitationSpec(signal=signal, band_low_hz=5.0, band_high_hz=190.0, rms=2.0, period_s=1.0,
                                         periods=30, sample_period=s.sampling.period))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        result = identify(run_experiment(s, e, rng=np.random.default_rng(1)), scenario=s, modes=1)
    truth = true_theta(s)
    for name in ("rigid_body_gain", "modes[0].frequency_hz", "modes[0].gain_per_volt"):
        value, _ = result.parameter(name)
        assert value == pytest.approx(truth[name], rel=TOLERANCE[name.split(".")[-1]])
