"""A linear loop under white gyro noise: the simulated LOS-rate variance is the discrete Lyapunov solution's."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from gimbalstab.analysis.loop import continuous_plant_model
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import design_scenario
from gimbalstab.model.lti import zoh
from gimbalstab.model.plant import scenario_model
from gimbalstab.sim import sampled_plant, simulate
from tests._helpers import load


def test_los_rate_variance_equals_the_lyapunov_solution() -> None:
    """No friction, a still base, white gyro noise v_k of variance R / T: the loop is linear and exact.

    At the samples, [x; x_c]' = M [x; x_c] + b v_k with u_k = C_c x_c + D_c z_k and z_k = C_z x_k + v_k,
    so cov = M cov M' + (R / T) b b'. The sample variance of N samples has the relative standard
    deviation sqrt(2 sum_k rho_k^2 / N) (Gaussian, rho the LOS rate's autocorrelation, from M^k cov),
    1 % for 60 s; ten seeds must average to the Lyapunov variance within 4 of their standard error.
    """
    s = load({"friction": {"coulomb_torque": 0.0}})
    form = design_scenario(s).controller()
    T = s.sampling.period
    P = zoh(continuous_plant_model(s), T)
    Ad, Bd, Cz, Dz = P.A, P.B[:, 0], P.C[0], form.D_c[0]
    M = np.block([[Ad + Dz * np.outer(Bd, Cz), np.outer(Bd, form.C_c)], [np.outer(form.B_c[:, 0], Cz), form.A_c]])
    b = np.concatenate([Bd * Dz, form.B_c[:, 0]])
    cov = scipy.linalg.solve_discrete_lyapunov(M, (s.gyro_noise.psd / T) * np.outer(b, b))
    los = scenario_model(s).states.los_rate
    var = cov[los, los]
    assert max(abs(np.linalg.eigvals(M))) < 0.9  # the correlation sum below converges within a few hundred terms
    rho2, Mk = 0.0, np.eye(len(b))
    for k in range(400):
        rho2 += (1 if k == 0 else 2) * ((Mk @ cov)[los, los] / var) ** 2
        Mk = M @ Mk
    discard = int(round(2.0 / T))  # the zero start decays as 0.8^k: gone in 2 s
    ratios = []
    for seed in range(10):
        r = simulate(sampled_plant(s, base_motion=False), FixedGainController(form), duration=62.0,
                     rng=np.random.default_rng(seed))
        ratios.append(np.var(r.los_rate[discard:]) / var)
    n = len(r.los_rate) - discard
    sd = np.sqrt(2.0 * rho2 / n)
    assert 0.005 < sd < 0.02
    assert abs(np.mean(ratios) - 1.0) < 4.0 * sd / np.sqrt(len(ratios)), (np.mean(ratios), sd)
