"""Base-motion models: the PSD synthesis reproduces its table, the deterministic models are
exact, and the default eq. (17) generator has the filter's stationary variance."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from gimbalstab.errors import ConfigError, SimulationError
from gimbalstab.model.basemotion import (
    PsdTableBaseMotion,
    RecordedBaseMotion,
    ShapedBaseMotion,
    SinusoidalBaseMotion,
    base_motion_model,
    interpolate_psd,
)
from gimbalstab.params_library import PsdTableParams, RecordedParams, SinusoidsParams

# A one-sided base-rate PSD, (rad/s)^2/Hz: rising to a 2 Hz peak, then rolling off.
TABLE = PsdTableParams(frequency_hz=(0.5, 2.0, 10.0, 50.0), psd=(1e-4, 1e-3, 1e-4, 1e-6))


def test_psd_synthesis_reproduces_the_table_within_1_db():
    fs = 1024.0
    model = PsdTableBaseMotion.build(TABLE, substep=1 / fs)
    x = model.generate(2**21, np.random.default_rng(7))
    f, P = scipy.signal.welch(x, fs=fs, nperseg=4096)  # one-sided, averaged over ~1000 segments
    band = (f >= 1.0) & (f <= 45.0)  # the table's band, two Hann main lobes inside its edges
    err_db = 10 * np.log10(P[band] / model.psd_at(f[band]))
    assert np.max(np.abs(err_db)) < 1.0
    assert abs(np.mean(err_db)) < 0.1
    assert np.var(x) == pytest.approx(model.variance, rel=0.03)  # one-sided: var = int_0^inf S df


def test_psd_synthesis_is_one_sided_by_parseval_on_a_flat_band():
    flat = PsdTableBaseMotion.build(PsdTableParams(frequency_hz=(10.0, 20.0), psd=(2e-3, 2e-3)), substep=1e-3)
    x = flat.generate(2**21, np.random.default_rng(3))
    # 21000 independent bins in the band: the sample variance scatters by 0.7 % about int S df.
    assert np.var(x) == pytest.approx(2e-3 * 10.0, rel=0.03)


def test_psd_synthesis_is_reproducible_and_seed_dependent():
    m = PsdTableBaseMotion.build(TABLE, substep=1e-3)
    a = m.generate(4096, np.random.default_rng(1))
    np.testing.assert_array_equal(a, m.generate(4096, np.random.default_rng(1)))
    assert not np.array_equal(a, m.generate(4096, np.random.default_rng(2)))


def test_interpolation_is_log_log_and_zero_outside():
    f = np.array([0.1, 0.5, 1.0, 2.0, 6.0, 50.0, 60.0])
    got = interpolate_psd(f, np.array(TABLE.frequency_hz), np.array(TABLE.psd))
    slope = np.log(10.0) / np.log(4.0)  # decades of PSD per decade of frequency, 0.5 -> 2 Hz
    np.testing.assert_allclose(got, [0, 1e-4, 1e-4 * 2**slope, 1e-3, 1e-3 * (6 / 2) ** (-np.log(10) / np.log(5)), 1e-6, 0],
                               rtol=1e-12)


def test_table_above_the_substep_nyquist_is_refused():
    with pytest.raises(ConfigError, match=r"^base_motion\.psd_table\.file: the table reaches 50 Hz, above"):
        PsdTableBaseMotion.build(TABLE, substep=0.02)


def test_sum_of_sinusoids_is_exact():
    p = SinusoidsParams(amplitudes=(0.1, 0.02), frequencies_hz=(1.0, 7.5), phases_deg=(0.0, 90.0))
    h = 1e-3
    x = SinusoidalBaseMotion.build(p, substep=h).generate(5000, np.random.default_rng(0))
    t = np.arange(5000) * h
    np.testing.assert_allclose(x, 0.1 * np.sin(2 * np.pi * t) + 0.02 * np.cos(2 * np.pi * 7.5 * t), rtol=0, atol=1e-15)


def test_random_phases_come_from_the_generator():
    p = SinusoidsParams(amplitudes=(0.1,), frequencies_hz=(1.0,), phases_deg=(0.0,), random_phases=True)
    m = SinusoidalBaseMotion.build(p, substep=1e-3)
    a, b = (m.generate(1000, np.random.default_rng(s)) for s in (1, 2))
    assert not np.allclose(a, b)
    assert np.max(np.abs(a)) == pytest.approx(0.1, rel=1e-4)
    np.testing.assert_array_equal(a, m.generate(1000, np.random.default_rng(1)))


def test_recorded_series_is_resampled_linearly_onto_the_substep_grid():
    t = np.array([2.0, 2.5, 3.0, 4.0])  # s, unevenly sampled, starting at 2 s
    r = np.array([0.0, 0.1, -0.1, 0.3])  # rad/s
    m = RecordedBaseMotion.build(RecordedParams(time=tuple(t), rate=tuple(r)), substep=0.125)
    got = m.generate(17, np.random.default_rng(0))
    np.testing.assert_allclose(got, np.interp(2.0 + 0.125 * np.arange(17), t, r), rtol=0, atol=1e-15)
    assert got[2] == pytest.approx(0.05, rel=1e-14) and got[-1] == 0.3
    with pytest.raises(SimulationError, match="spans 2 s; the run needs 2.125 s"):
        m.generate(18, np.random.default_rng(0))


def test_default_model_has_the_stationary_variance_of_eq17_under_white_noise(scenario):
    # Independent value: eq. (17) as a transfer function (numerator and denominator written out
    # here), driven by white noise of two-sided PSD q, has variance q C X C' with
    # A X + X A' + B B' = 0 (scipy's continuous Lyapunov solver). The generator holds the drive
    # over substeps of 39 us, far shorter than the filter's 0.16 s and 0.11 s time constants.
    p = scenario.base_motion
    h = scenario.sampling.period / scenario.sampling.substeps
    model = base_motion_model(p, substep=h)
    assert isinstance(model, ShapedBaseMotion)
    w1, w2 = 2 * np.pi * p.frequency1_hz, 2 * np.pi * p.frequency2_hz
    num = [p.gain * p.lead_time_constant, p.gain, 0.0, 0.0]  # K s^2 (tau s + 1)
    den = np.polymul([1 / w1**2, 2 * p.damping1 / w1, 1.0], [1 / w2**2, 2 * p.damping2 / w2, 1.0])
    A, B, C, _ = scipy.signal.tf2ss(num, den)
    X = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    variance = p.drive_psd * float((C @ X @ C.T)[0, 0])
    assert np.sqrt(variance) == pytest.approx(0.089, abs=0.0005)  # docs/model.md: 89 mrad/s
    # Each record starts from the stationary distribution and stays in it: the first and the
    # 2000th sample over 3000 independent records have the variance, within 5 standard errors
    # (sqrt(2 / n) of it for a normal sample's variance).
    rng = np.random.default_rng(4)
    records = np.array([model.generate(2001, rng)[[0, 2000]] for _ in range(3000)])
    for column in records.T:
        assert abs(np.mean(column**2) / variance - 1.0) < 5 * np.sqrt(2 / len(column))
