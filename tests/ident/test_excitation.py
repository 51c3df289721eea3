"""The excitation signals: spectra against their definitions, amplitude, periodicity, bad specs."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.ident import ExcitationSpec, design_excitation


def spec(**kw: object) -> ExcitationSpec:
    base: dict[str, object] = dict(band_low_hz=5.0, band_high_hz=150.0, rms=2.0, period_s=1.0, periods=3,
                                   sample_period=0.0025)
    base.update(kw)
    return ExcitationSpec(**base)  # type: ignore[arg-type]


def test_multisine_has_equal_lines_in_the_band_and_nothing_else() -> None:
    e = design_excitation(spec())
    P = e.spec.samples_per_period
    R = np.fft.rfft(e.r[:P])
    f = np.fft.rfftfreq(P, d=0.0025)
    inside = (f >= 5.0) & (f <= 150.0)
    assert np.allclose(np.abs(R[inside]), np.abs(R[inside]).mean(), rtol=1e-9)
    assert np.max(np.abs(R[~inside])) < 1e-9 * np.abs(R[inside]).max()
    assert e.lines_hz.tolist() == f[inside].tolist() and len(e.lines_hz) == 146
    assert np.sqrt(np.mean(e.r**2)) == pytest.approx(2.0, rel=1e-12)
    assert np.max(np.abs(e.r)) < 2.0 * 2.0  # Schroeder phases: crest factor below 2


@pytest.mark.parametrize("signal", ["multisine", "chirp", "prbs"])
def test_every_signal_is_periodic_zero_mean_and_at_its_rms(signal: str) -> None:
    e = design_excitation(spec(signal=signal))
    P = e.spec.samples_per_period
    assert e.r.shape == (3 * P,)
    assert np.array_equal(e.r[:P], e.r[P : 2 * P]) and np.array_equal(e.r[:P], e.r[2 * P :])
    assert abs(e.r.mean()) < 1e-12
    assert np.sqrt(np.mean(e.r**2)) == pytest.approx(2.0, rel=1e-12)


def test_prbs_puts_most_of_its_power_below_its_band_edge() -> None:
    e = design_excitation(spec(signal="prbs"))
    P = e.spec.samples_per_period
    power = np.abs(np.fft.rfft(e.r[:P])) ** 2
    f = np.fft.rfftfreq(P, d=0.0025)
    assert power[(f >= 5.0) & (f <= 150.0)].sum() > 0.6 * power.sum()


def test_c_array_holds_one_period() -> None:
    text = design_excitation(spec(periods=2)).to_c_array()
    assert "static const float gimbalstab_excitation[400]" in text
    assert text.count("f,") + text.count("f\n") == 400


@pytest.mark.parametrize(
    "kw, key, message",
    [
        ({"band_high_hz": 250.0}, "band_hz", "Nyquist = 200 Hz"),
        ({"band_low_hz": 160.0}, "band_hz", "needs 0 < low < high"),
        ({"band_low_hz": 0.5}, "band_hz", "starts below its first line"),
        ({"periods": 1}, "periods", "integer >= 2"),
        ({"rms": 0.0}, "rms", "finite number > 0"),
        ({"signal": "sine"}, "signal", "multisine, chirp, prbs"),
    ],
)
def test_bad_specs_name_the_field(kw: dict[str, object], key: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        spec(**kw)
    assert info.value.key == key
