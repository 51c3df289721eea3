"""The discrete Riccati solve's checks and messages, and the response horizon's and weight ratio's edges.

Each tolerance of ``gimbalstab.design.riccati`` is tested from both sides: the PBH rank test's
1e-9 of max(1, |A|, |B|), its band of marginal poles |z| >= 1 - 1e-9, the horizon's poles "off s = 0"
(above 1e-9 of max(1, the fastest)), and the solution's spectral radius < 1.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.design import solve_dare
from gimbalstab.design.riccati import _unit_circle_defects, response_horizon, weight_ratio
from gimbalstab.errors import DesignError

EDGE = 1e-6  # relative step across an edge: far above the rounding of the compared numbers (1e-16), far below 1

#: The advice of eq. (16) for a random-walk state, as solve_dare words it.
RANDOM_WALK_HINT = (
    "; a random-walk state (e.g. friction with tau = inf) cannot be moved by u, so solve the regulator on the "
    "rigid body and modes and cancel the friction with the gain -1/(K_c K_T) as in eq. (16)"
)


def defects(A: np.ndarray, B: np.ndarray) -> list[complex]:
    return [lam for lam, _ in _unit_circle_defects(A, B)]


# --- response_horizon -------------------------------------------------------------------------------

def test_a_pole_is_off_s_0_above_1e_9_rad_s_when_every_pole_is_slow() -> None:
    # With every |s| below 1 rad/s the floor is 1e-9 rad/s absolute. At it, a pole is an integrator
    # (the horizon is the order); just above it, it is a pole whose one period, 2 pi / (1e-9 T) samples,
    # is beyond the cap of 1e5 samples.
    T = 1e-3
    assert response_horizon(np.diag([0.0, -1e-9]), T) == 2
    assert response_horizon(np.diag([0.0, -1e-9 * (1 + EDGE)]), T) == 100_000


def test_a_pole_is_off_s_0_above_1e_9_of_the_fastest() -> None:
    # A 100 Hz lag sets the scale: a pole at 1e-9 of its |s| counts as s = 0 and the horizon is the lag's
    # period, 2 pi / (2 pi 100 T) = 100 samples at T = 1e-4 (the ceiling's 1e-9 leaves an exact 100 at 100);
    # just above it, the slow pole's period is beyond the cap.
    w, T = 2 * np.pi * 100.0, 1e-4
    assert response_horizon(np.diag([-w, -1e-9 * w * (1 - EDGE)]), T) == 100
    assert response_horizon(np.diag([-w, -1e-9 * w * (1 + EDGE)]), T) == 100_000


def test_a_model_without_states_needs_no_samples() -> None:
    # At least the order, and no pole to wait for: a static model (order 0) responds at once.
    assert response_horizon(np.zeros((0, 0)), 1e-3) == 0


# --- weight_ratio -----------------------------------------------------------------------------------

def test_the_weight_ratio_is_computed_in_floating_point_whatever_the_input_type() -> None:
    # An unstable pole at z = 2 over 70 samples: (2^69)^2 = 2^138 at k = 70, exactly representable.
    # Integer matrices, as a user may type them, must give it too: 2^69 does not fit in an int64.
    A, b, M = np.array([[2]]), np.array([1]), np.array([[1]])
    assert weight_ratio(A, b, M, horizon=70) == 2.0**138
    assert weight_ratio(A.astype(float), b.astype(float), M.astype(float), horizon=70) == 2.0**138


# --- _unit_circle_defects (the PBH test before the solve) ---------------------------------------------

def test_a_pole_at_1_minus_1e_9_is_on_the_circle_and_one_inside_it_is_not() -> None:
    # B = 0 moves nothing, so every pole the test looks at is a defect; z < 0 keeps the pole off the
    # snap to 1 that integrators get.
    z = 1.0 - 1e-9
    assert defects(np.array([[-z]]), np.zeros((1, 1))) == [complex(-z)]
    assert defects(np.array([[-z * (1 - EDGE)]]), np.zeros((1, 1))) == []


def test_the_rank_tolerance_is_1e_9_of_unit_size_for_a_small_problem() -> None:
    # A of size just under 1 (|A| = 1 - 1e-9, a pole on the circle's edge): the tolerance is 1e-9 itself.
    # [A - lambda I, B] = [0, b] has the singular value |b| exactly: the input reaches the pole from
    # b = 1e-9 on (the test is s < tol), and one ulp below it does not.
    A = np.array([[-(1.0 - 1e-9)]])
    assert defects(A, np.array([[np.nextafter(1e-9, 0.0)]])) == [complex(A[0, 0])]
    assert defects(A, np.array([[1e-9]])) == []


def test_the_rank_tolerance_scales_with_the_size_of_a() -> None:
    # A pole at -1 beside a stable nilpotent block of size 100: |A|_F = sqrt(10001). The input b on the
    # pole's state is its only way in, [A + I, B]'s smallest singular value is |b| (the block's own are
    # 100.01 and 0.0099998), so the tolerance is 1e-9 |A|_F, crossed here from both sides.
    A = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 100.0], [0.0, 0.0, 0.0]])
    tol = 1e-9 * np.sqrt(10001.0)
    for b, found in ((tol * (1 - EDGE), [-1.0 + 0j]), (tol * (1 + EDGE), [])):
        assert defects(A, np.array([[b], [0.0], [0.0]])) == found, b


def test_the_rank_tolerance_scales_with_the_size_of_b() -> None:
    # A = diag(-1, 0) and a second input of size 100 on the stable state: |B|_F = 100 sets the tolerance
    # at 1e-7 for the first input's reach to the pole at -1 (its singular value |b|; the other is sqrt(10001)).
    A = np.diag([-1.0, 0.0])
    for b, found in ((1e-7 * (1 - EDGE), [-1.0 + 0j]), (1e-7 * (1 + EDGE), [])):
        assert defects(A, np.array([[b, 0.0], [0.0, 100.0]])) == found, b


@pytest.mark.parametrize("order", [(0.5, 1.5), (1.5, 0.5)])
def test_an_unreachable_unstable_pole_is_found_after_a_stable_one(order: tuple[float, float]) -> None:
    # The stable pole is skipped, not the end of the search: whichever comes first, 1.5 is reported.
    A = np.diag(order)
    B = np.array([[1.0], [0.0]]) if order[0] == 0.5 else np.array([[0.0], [1.0]])  # u on the stable state
    state = "x2" if order[0] == 0.5 else "x1"
    with pytest.raises(DesignError, match=rf"eigenvalue 1\.5\+0j, mostly in state '{state}'"):
        solve_dare(A, B, np.eye(2), np.eye(1), what="demo")


def test_an_unreachable_pole_at_nyquist_is_refused() -> None:
    # z = -1 (a mode at half the sample rate) that u cannot reach: on the circle, and not an integrator.
    A = np.diag([-1.0, 0.5])
    with pytest.raises(DesignError, match=r"^demo: .* the eigenvalue -1\+0j, mostly in state 'x1', .* cannot move it$"):
        solve_dare(A, np.array([[0.0], [1.0]]), np.eye(2), np.eye(1), what="demo")


def test_a_random_walk_is_found_in_any_coordinates() -> None:
    # The rate driven by a random-walk friction, [[1, 1], [0, 1]] with u on the rate, seen through a
    # 30 degree rotation: the repeated eigenvalue 1 computes only to sqrt(eps) (7e-9 here), off by more
    # than the rank tolerance, so only the snap to 1 finds the friction that u cannot move.
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    R = np.array([[c, -s], [s, c]])
    A, B = R @ np.array([[1.0, 1.0], [0.0, 1.0]]) @ R.T, R @ np.array([[1.0], [0.0]])
    with pytest.raises(DesignError) as info:
        solve_dare(A, B, np.eye(2), np.eye(1), what="demo")
    assert str(info.value) == (
        "demo: the Riccati equation has no stabilising solution: the eigenvalue 1+0j, mostly in state 'x2', "
        "lies on or outside the unit circle and the input cannot move it" + RANDOM_WALK_HINT
    )


# --- solve_dare's messages: "<what>: ..." is parsed by cli.advice (the problem, then the state) --------

def test_an_unmoved_random_walk_gets_the_advice_of_eq_16() -> None:
    # The rigid body (moved by u) and the friction (a random walk u cannot move), as in docs/model.md's
    # row 7: the message names the friction and says how the paper designs around it.
    A, B = np.array([[1.0, 0.01], [0.0, 1.0]]), np.array([[1.0], [0.0]])
    with pytest.raises(DesignError) as info:
        solve_dare(A, B, np.eye(2), np.eye(1), what="full LQR", state_names=["rate", "friction"])
    assert str(info.value) == (
        "full LQR: the Riccati equation has no stabilising solution: the eigenvalue 1+0j, mostly in state "
        "'friction', lies on or outside the unit circle and the input cannot move it" + RANDOM_WALK_HINT
    )


def test_an_unmoved_unstable_pole_gets_no_random_walk_advice() -> None:
    # |1.5 - 1| = 0.5: not an integrator, so the message ends where the fault is named.
    with pytest.raises(DesignError) as info:
        solve_dare(np.diag([1.5, 0.5]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1), what="demo")
    assert str(info.value) == (
        "demo: the Riccati equation has no stabilising solution: the eigenvalue 1.5+0j, mostly in state 'x1', "
        "lies on or outside the unit circle and the input cannot move it"
    )


def test_a_solver_failure_names_the_problem() -> None:
    with pytest.raises(DesignError, match=r"^Kalman filter: the Riccati solver failed \(.*NaN"):
        solve_dare(np.array([[0.5]]), np.eye(1), np.eye(1), np.array([[np.nan]]), what="Kalman filter")


def test_a_marginal_pole_the_weights_do_not_see_is_not_stabilised() -> None:
    # An integrator that u can move but Q = 0 does not weigh: S = 0, K = 0, the closed-loop pole stays at
    # exactly 1 (spectral radius 1 is not < 1), and the message says what to check.
    with pytest.raises(DesignError) as info:
        solve_dare(np.eye(1), np.eye(1), np.zeros((1, 1)), np.eye(1), what="LQR")
    assert str(info.value) == (
        "LQR: the Riccati solution does not stabilise the loop (spectral radius 1); "
        "check that every unstable or marginal mode is reachable and seen by the weights"
    )

