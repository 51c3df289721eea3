"""The identified plant structure: its parameter vector, its conversions and its sampled response.

Each test compares with something known without the structure's own code: a round trip through the
physical gimbal, the closed-form response of a sampled integrator with a delay or a viscous friction,
and, for a full plant (a mode, a second-order gyro, an electrical pole, friction on either rate), the
delayed ZOH built here from a realisation of its own, sampled exactly in substeps.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from gimbalstab.errors import ConfigError
from gimbalstab.ident import PlantStructure
from gimbalstab.params import GimbalParams, ModeParams, Scenario
from tests._helpers import load

EPS = float(np.finfo(float).eps)


def two_mode_structure(**options: bool) -> PlantStructure:
    """The brassboard with a second mode (120 Hz, zeta 0.02, alpha 0.05) and a 0.4 ms config delay."""
    s = load({"gimbal": {"modes": [{"frequency_hz": 166.0, "damping": 0.01, "modal_gain": -0.16},
                                   {"frequency_hz": 120.0, "damping": 0.02, "modal_gain": 0.05}]},
              "sampling": {"delay": 0.0004}})
    return PlantStructure(scenario=s, modes=2, **options)


def integrator(**overrides: dict) -> tuple[Scenario, PlantStructure]:
    """No modes, an ideal gyro: z/u = -10 K_G b_0 / s before sampling; the delay and damper are parameters."""
    s = load({"gyro": {"model": "ideal"}, "gimbal": {"modes": []}, **overrides})
    return s, PlantStructure(scenario=s, modes=0, fit_delay=True, friction_damping=True)


# --- the parameter vector --------------------------------------------------------------------------


def test_names_follow_the_vector_rigid_body_modes_damper_delay() -> None:
    st = two_mode_structure(fit_delay=True, friction_damping=True)
    assert st.names == ("rigid_body_gain",
                        "modes[0].frequency_hz", "modes[0].damping", "modes[0].gain_per_volt",
                        "modes[1].frequency_hz", "modes[1].damping", "modes[1].gain_per_volt",
                        "friction_damping", "delay")
    assert two_mode_structure(fit_delay=False, friction_damping=False).names == st.names[:-2]
    assert two_mode_structure(fit_delay=True, friction_damping=False).names == (*st.names[:-2], "delay")


@pytest.mark.parametrize("fit_delay", [False, True])
@pytest.mark.parametrize("friction_damping", [False, True])
def test_theta_of_the_configs_gimbal_is_its_physical_parameters_in_the_order_of_names(
        fit_delay: bool, friction_damping: bool) -> None:
    """b_0 = K_c K_T / J, a_i = K_c K_T alpha_i, then b and the config's delay when they are parameters."""
    st = two_mode_structure(fit_delay=fit_delay, friction_damping=friction_damping)
    s = st.scenario
    kckt = s.actuator.torque_gain
    theta = st.theta_of(s.gimbal, friction_damping=40.0)
    expected = {"rigid_body_gain": kckt / s.gimbal.inertia, "friction_damping": 40.0, "delay": 0.0004}
    for i, m in enumerate(s.gimbal.modes):
        expected |= {f"modes[{i}].frequency_hz": m.frequency_hz, f"modes[{i}].damping": m.damping,
                     f"modes[{i}].gain_per_volt": m.modal_gain * kckt}
    # each entry is one product or quotient of two floats: within one rounding
    np.testing.assert_allclose(theta, [expected[n] for n in st.names], rtol=2 * EPS, atol=0.0)
    assert theta.dtype == np.float64 and theta.shape == (len(st.names),)


def test_theta_without_a_friction_damping_given_has_no_damper() -> None:
    """The default b is 0: the damper's entry is 0 and the response is the plant's without friction."""
    st = two_mode_structure(friction_damping=True)
    theta = st.theta_of(st.scenario.gimbal)
    assert st.damping_of(theta) == 0.0
    undamped = two_mode_structure(friction_damping=False)
    f = np.array([5.0, 120.0, 166.0])
    np.testing.assert_array_equal(st.response(theta, f), undamped.response(undamped.theta_of(undamped.scenario.gimbal), f))


@pytest.mark.parametrize("fit_delay", [False, True])
def test_split_and_damping_of_read_each_part_of_the_vector(fit_delay: bool) -> None:
    st = two_mode_structure(fit_delay=fit_delay, friction_damping=True)
    theta = np.arange(1.0, len(st.names) + 1.0)  # 1, 2, ..., p: every entry tells its index
    b0, modes, delay = st.split(theta)
    assert b0 == 1.0
    np.testing.assert_array_equal(modes, [[2.0, 3.0, 4.0], [5.0, 6.0, 7.0]])
    assert st.damping_of(theta) == 8.0
    assert delay == (9.0 if fit_delay else 0.0004)
    no_damper = two_mode_structure(fit_delay=fit_delay, friction_damping=False)
    theta = np.arange(1.0, len(no_damper.names) + 1.0)
    assert no_damper.damping_of(theta) == 0.0
    assert no_damper.split(theta)[2] == (8.0 if fit_delay else 0.0004)


@pytest.mark.parametrize("fit_delay", [False, True])
def test_theta_to_gimbal_to_theta_is_the_identity(fit_delay: bool) -> None:
    """J = K_c K_T / b_0 and alpha_i = a_i / (K_c K_T) and back: within a rounding or two per entry."""
    st = two_mode_structure(fit_delay=fit_delay, friction_damping=True)
    theta = np.array([5.5, 150.0, 0.03, -0.6, 180.0, 0.2, 0.25, 17.0, *([0.0004] if fit_delay else [])])
    g = st.gimbal(theta)
    kckt = st.torque_gain
    assert g.inertia == pytest.approx(kckt / 5.5, rel=EPS)
    assert [(m.frequency_hz, m.damping) for m in g.modes] == [(150.0, 0.03), (180.0, 0.2)]
    assert [m.modal_gain for m in g.modes] == pytest.approx([-0.6 / kckt, 0.25 / kckt], rel=EPS)
    np.testing.assert_allclose(st.theta_of(g, friction_damping=17.0), theta, rtol=4 * EPS, atol=0.0)


def test_a_negative_fitted_damping_is_a_gimbal_with_zero_damping_and_a_positive_one_is_kept() -> None:
    """A fit may step a damping below 0; the physical mode is refused below 0, so it becomes 0 exactly."""
    st = two_mode_structure(friction_damping=False)
    below = st.gimbal(np.array([5.5, 150.0, -1e-3, -0.6, 180.0, 1e-3, 0.25]))
    assert [m.damping for m in below.modes] == [0.0, 1e-3]


def test_theta_of_a_gimbal_with_another_number_of_modes_names_gimbal_modes() -> None:
    st = two_mode_structure()
    one = GimbalParams(inertia=7.34, modes=(ModeParams(frequency_hz=166.0, damping=0.01, modal_gain=-0.16),))
    with pytest.raises(ConfigError, match=r"^gimbal\.modes: the structure has 2 modes, found 1$") as e:
        st.theta_of(one)
    assert e.value.key == "gimbal.modes"
    assert e.value.message == "the structure has 2 modes, found 1"


# --- the response in closed form -------------------------------------------------------------------


def integrator_response(s: Scenario, b0: float, delay: float, f: np.ndarray) -> np.ndarray:
    """-10 K_G b_0 ((T - d) + d / z) / (z - 1): over a period the rate gains b_0 (T - d) u_k + b_0 d u_{k-1}."""
    T = s.sampling.period
    z = np.exp(2j * np.pi * f * T)
    return -s.gyro.error_gain * s.gyro.scale_factor * b0 * ((T - delay) + delay / z) / (z - 1.0)


F_LINES = np.array([0.5, 7.0, 60.0, 150.0, 199.0])


def test_the_response_of_a_delayed_sampled_integrator_is_its_closed_form() -> None:
    """|z - 1| >= 2 sin(pi 0.5 Hz T) = 0.0079 at these lines: the closed form's roundoff is < 1e3 eps."""
    s, st = integrator()
    T = s.sampling.period
    for delay in (0.0, 0.3 * T, T):
        np.testing.assert_allclose(st.response(np.array([0.5, 0.0, delay]), F_LINES),
                                   integrator_response(s, 0.5, delay, F_LINES), rtol=1e-12, atol=0.0)


def test_a_delay_outside_the_period_is_clipped_to_its_ends_from_either_side() -> None:
    """d = -1e-6 s is d = 0 and d = T + 1e-6 s is d = T; d = 1e-6 s and T - 1e-6 s are not the ends.

    The ends differ from the points 1e-6 s inside them by 1e-6 / T = 4e-4 of the response at least
    (the term d / z - d), far above the 1e-12 to which the closed form holds.
    """
    s, st = integrator()
    T = s.sampling.period
    for outside, end in ((-1e-6, 0.0), (T + 1e-6, T)):
        np.testing.assert_allclose(st.response(np.array([0.5, 0.0, outside]), F_LINES),
                                   integrator_response(s, 0.5, end, F_LINES), rtol=1e-12, atol=0.0)
    for inside in (1e-6, T - 1e-6):
        np.testing.assert_allclose(st.response(np.array([0.5, 0.0, inside]), F_LINES),
                                   integrator_response(s, 0.5, inside, F_LINES), rtol=1e-12, atol=0.0)


def test_a_viscous_friction_on_the_integrator_is_a_first_order_lag() -> None:
    """J w' = K_c K_T u - b w: the pole p = exp(-b T / J), and z/u = -10 K_G b_0 J (1 - p) / b / (z - p).

    b = 40 in-oz s/rad on J = 7.34 gives p = 0.9865; |z - p| >= 0.0135, so the roundoff is < 1e3 eps.
    """
    s, st = integrator()
    T, J = s.sampling.period, s.gimbal.inertia
    b0, b = s.actuator.torque_gain / J, 40.0
    p = np.exp(-b * T / J)
    z = np.exp(2j * np.pi * F_LINES * T)
    expected = -s.gyro.error_gain * s.gyro.scale_factor * b0 * J * (1.0 - p) / b / (z - p)
    np.testing.assert_allclose(st.response(np.array([b0, b, 0.0]), F_LINES), expected, rtol=1e-11, atol=0.0)


# --- the response of a full plant against a realisation of its own ---------------------------------


def own_response(s: Scenario, theta_gimbal: GimbalParams, *, b: float, delay_steps: int, steps: int,
                 f: np.ndarray) -> np.ndarray:
    """z/u of the plant sampled at T with a loop delay of delay_steps / steps of T, built independently.

    States: the bearing rate w_b' = tau / J; per mode y_i'' + 2 zeta w y_i' + w^2 y_i = alpha_i tau
    (LOS = w_b + sum y_i'); the gyro g'' + 2 zeta_g w_g g' + w_g^2 g = w_g^2 LOS (g = LOS if ideal); the
    motor m' = w_e (K_c K_T u - m) (tau = m - friction) or tau = K_c K_T u - friction; friction b c.x
    on the LOS or the bearing rate. Sampled exactly over ``steps`` substeps h of T with expm, the
    first ``delay_steps`` of them under u_{k-1}: x_{k+1} = A_h^n x_k + G_0 u_k + G_1 u_{k-1}.
    """
    kckt, J, w_e = s.actuator.torque_gain, theta_gimbal.inertia, s.actuator.electrical_pole
    modes = theta_gimbal.modes
    n_body = 1 + 2 * len(modes)
    second = s.gyro.model == "second_order"
    n = n_body + (2 if second else 0) + (1 if w_e > 0 else 0)
    los, bearing = np.zeros(n), np.zeros(n)
    los[0] = bearing[0] = 1.0
    for i in range(len(modes)):
        los[2 + 2 * i] = 1.0
    torque = np.zeros(n)  # d x / d t per unit of body torque
    torque[0] = 1.0 / J
    A = np.zeros((n, n))
    for i, m in enumerate(modes):
        y, v = 1 + 2 * i, 2 + 2 * i
        A[y, v] = 1.0
        A[v, y], A[v, v] = -m.frequency**2, -2.0 * m.damping * m.frequency
        torque[v] = m.modal_gain
    if second:
        g = n_body
        w_g, z_g = s.gyro.frequency, s.gyro.damping
        A[g, g + 1] = 1.0
        A[g + 1, g], A[g + 1, g + 1] = -w_g**2, -2.0 * z_g * w_g
        A[g + 1] += w_g**2 * los
        out = np.zeros(n)
        out[g] = 1.0
    else:
        out = los
    c = {"los": los, "bearing": bearing}[s.friction.relative_rate]
    A -= b * np.outer(torque, c)
    B = np.zeros(n)
    if w_e > 0:
        A[:, n - 1] += torque
        A[n - 1, n - 1] = -w_e
        B[n - 1] = w_e * kckt
    else:
        B = kckt * torque
    h = s.sampling.period / steps
    M = expm(np.block([[A, B[:, None]], [np.zeros((1, n + 1))]]) * h)
    Ah, Bh = M[:n, :n], M[:n, n]
    powers = [np.linalg.matrix_power(Ah, steps - 1 - j) @ Bh for j in range(steps)]
    G1, G0 = sum(powers[:delay_steps]), sum(powers[delay_steps:])
    Phi = np.linalg.matrix_power(Ah, steps)
    C = -s.gyro.error_gain * s.gyro.scale_factor * out
    zs = np.exp(2j * np.pi * f * s.sampling.period)
    return np.array([C @ np.linalg.solve(z * np.eye(n) - Phi, G0 + np.asarray(G1) / z) for z in zs])


@pytest.mark.parametrize(("overrides", "b", "delay_steps"), [
    ({}, 0.0, 0),
    ({}, 25.0, 3),
    ({"friction": {"relative_rate": "bearing"}}, 25.0, 5),
    ({"gyro": {"model": "ideal"}, "actuator": {"electrical_pole_hz": 60.0}}, 25.0, 2),
    ({"actuator": {"electrical_pole_hz": 60.0}, "friction": {"relative_rate": "bearing"}}, 0.0, 8),
], ids=["nominal", "damper-on-los-delayed", "damper-on-bearing", "ideal-gyro-motor-pole", "motor-pole-whole-delay"])
def test_the_response_of_a_two_mode_plant_is_that_of_an_independent_delayed_zoh(
        overrides: dict, b: float, delay_steps: int) -> None:
    """Two exact samplings of one plant differ by roundoff only.

    The realisations differ, so each answer carries the roundoff of its solve of (zI - Phi) x = Gamma,
    eps * cond(zI - Phi) relative: cond is at most 1.7e8 at these lines (the states' scales spread
    from 1 to w_g^2 = 1e6, and 0.5 Hz lies next to z = 1), 4e-8; rtol 1e-7 (measured: 3e-11 at most).
    A wrong sign, index or scale anywhere changes the response by percent at least.
    """
    s = load({"gimbal": {"modes": [{"frequency_hz": 166.0, "damping": 0.01, "modal_gain": -0.16},
                                   {"frequency_hz": 120.0, "damping": 0.02, "modal_gain": 0.05}]},
              **overrides})
    st = PlantStructure(scenario=s, modes=2, fit_delay=True, friction_damping=True)
    steps = 8
    theta = st.theta_of(s.gimbal, friction_damping=b)
    theta[-1] = delay_steps * s.sampling.period / steps
    f = np.array([0.5, 7.0, 60.0, 150.0, 166.0, 172.0, 199.0])
    expected = own_response(s, st.gimbal(theta), b=b, delay_steps=delay_steps, steps=steps, f=f)
    np.testing.assert_allclose(st.response(theta, f), expected, rtol=1e-7, atol=0.0)


# --- the poles the config fixes ---------------------------------------------------------------------


def test_known_poles_are_the_rigid_body_and_the_sampled_gyro_pair() -> None:
    """z = 1 and exp((-zeta_g +- j sqrt(1 - zeta_g^2)) w_g T); none but z = 1 for an ideal gyro."""
    s = load()
    poles = PlantStructure(scenario=s, modes=1).known_poles()
    w, zeta, T = s.gyro.frequency, s.gyro.damping, s.sampling.period
    pair = np.exp((-zeta + np.array([1j, -1j]) * np.sqrt(1.0 - zeta**2)) * w * T)
    assert poles.dtype == np.complex128 and poles[0] == 1.0
    # np.roots' eigenvalues of the companion matrix: a few eps relative to w_g, times w_g T = 2.5
    np.testing.assert_allclose(np.sort_complex(poles[1:]), np.sort_complex(pair), rtol=1e-13, atol=0.0)
    ideal = PlantStructure(scenario=load({"gyro": {"model": "ideal"}}), modes=1).known_poles()
    np.testing.assert_array_equal(ideal, [1.0 + 0j])
