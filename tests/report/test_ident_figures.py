"""The identification figure: what it draws, not how it looks."""

from __future__ import annotations

import numpy as np

from gimbalstab.ident import FRFEstimate, PlantStructure, identify
from gimbalstab.report.ident_figures import identification_figure
from tests._helpers import load
from tests.ident._data import true_theta


def test_draws_estimates_fit_band_and_coherence() -> None:
    s = load()
    st = PlantStructure(scenario=s, modes=1, friction_damping=False)
    f = np.arange(5.0, 190.0, 1.0)
    G = st.response(np.array(list(true_theta(s).values())), f)
    frf = FRFEstimate(frequency_hz=f, response=G * 1.01, direct=G * 0.9, sigma=0.02 * np.abs(G),
                      coherence=np.full(len(f), 0.9), averages=10, period=s.sampling.period)
    result = identify(frf, scenario=s, modes=1, friction_damping=False)
    fig = identification_figure(result, truth=G)
    mag, phase, coh = fig.axes
    labels = [line.get_label() for line in mag.get_lines()]
    assert labels == ["indirect S_rz / S_ru", "direct S_uz / S_uu", "fit, 1 mode(s)", "true"]
    assert len(mag.collections) == 1  # the +-2 sigma band
    assert np.allclose(coh.get_lines()[0].get_ydata(), 0.9)
    fit_db = mag.get_lines()[2].get_ydata()
    assert np.allclose(fit_db, 20 * np.log10(np.abs(result.response(f))))
