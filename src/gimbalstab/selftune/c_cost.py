"""The arithmetic of one generated self-tuning step, counted part by part from the dimensions.

Each function below counts one function or block of the C (:mod:`.c_templates`) from its loop
bounds: N filters (the schedule's grid) of order M. The count is of the longest path: the
parabola has a peak inside the grid, the supervisor is in the fallback (it then checks whether
to return), no sample is rejected. A negation and ``fabs`` are not counted (sign bits). The test
``tests/selftune/test_c_cost.py`` runs the C with every real operation counted and finds these
numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

from gimbalstab.codegen import StepCost


@dataclass(frozen=True)
class Ops:
    """Real operations of one piece of the step."""

    mul: int = 0
    add: int = 0
    div: int = 0
    sqrt: int = 0
    cmp: int = 0
    finite: int = 0

    def __add__(self, other: Ops) -> Ops:
        return Ops(self.mul + other.mul, self.add + other.add, self.div + other.div, self.sqrt + other.sqrt,
                   self.cmp + other.cmp, self.finite + other.finite)

    def __mul__(self, times: int) -> Ops:
        return Ops(self.mul * times, self.add * times, self.div * times, self.sqrt * times, self.cmp * times,
                   self.finite * times)


def dot(M: int) -> Ops:
    """``<name>_dot``: M products summed left to right."""
    return Ops(mul=M, add=M - 1)


def kalman_filter(M: int) -> Ops:
    """``<name>_filter``: x_bar (M dot products, + B_0 u), nu (a dot product, two subtractions), x_hat."""
    x_bar = (dot(M) + Ops(mul=1, add=1)) * M
    nu = dot(M) + Ops(add=2)
    x_hat = Ops(mul=1, add=1) * M
    return x_bar + nu + x_hat


def bank(N: int, M: int) -> Ops:
    """``<name>_bank``: N filters with their score and two forgotten likelihoods, the argmaxes,
    the change test, the excitation, and the estimate."""
    per_filter = kalman_filter(M) + Ops(mul=2, add=1, div=1) + Ops(mul=2, add=2)  # score; L and F
    argmaxes = Ops(cmp=2 * (N - 1))
    change = Ops(add=1, cmp=1)
    excitation = Ops(add=1) + Ops(mul=3, add=1)  # du; lambda e + (1 - lambda) du du
    return per_filter * N + argmaxes + change + excitation + refine()


def refine() -> Ops:
    """``<name>_refine``: the parabola's slopes and curvature, its peak clamped, the spread."""
    steps = Ops(add=2)  # h_lo, h_hi
    slopes = Ops(add=2, div=2)
    curvature = Ops(mul=1, add=2, div=1)
    slope = Ops(mul=2, add=2, div=1)
    peak = Ops(add=1, div=1, cmp=1) + Ops(add=2) + Ops(cmp=2)  # curvature < 0, peak; its bounds; the clamp
    spread = Ops(div=1, sqrt=1)
    return steps + slopes + curvature + slope + peak + spread


def interpolation(N: int, M: int, scalar_varies: tuple[bool, bool]) -> Ops:
    """The bracket of the scheduled frequency and (1 - t) a + t b of A_d, B_0, C, K, G, g_u, g_c."""
    bracket = Ops(cmp=2) + Ops(cmp=N) + Ops(add=2, div=1) + Ops(add=1)  # clamp, searchsorted, t, 1 - t
    matrices = Ops(mul=2, add=1) * (M * M + 4 * M)
    scalars = Ops(cmp=2) + Ops(mul=2, add=1) * sum(scalar_varies)
    return bracket + matrices + scalars


def lqg(M: int) -> Ops:
    """One LQG: its filter and eq. (16), u_lin = -G x_hat - g_u u + g_c cmd."""
    return kalman_filter(M) + dot(M) + Ops(mul=2, add=2)


def supervisor() -> Ops:
    """``<name>_supervise``: two forgotten powers, their ratio, the clamp and the rate limit, the
    four checks, and (in the fallback) the settling test and the trusted time."""
    powers = Ops(mul=3, add=1) * 2
    ratio = Ops(div=1, cmp=1)
    rate_limit = Ops(cmp=2) + Ops(add=1, cmp=2) + Ops(add=1)
    checks = Ops(cmp=5)
    returning = Ops(add=1, cmp=1) + Ops(add=1, cmp=1)
    return powers + ratio + rate_limit + checks + returning


def step_ops(*, grid: int, order: int, scalar_varies: tuple[bool, bool]) -> Ops:
    """All of ``<name>_step``: the input gate, 10 cmd, the bank, the two LQGs, the clip, the supervisor."""
    gate = Ops(cmp=4, finite=2)
    ez = Ops(mul=1)
    lqgs = interpolation(grid, order, scalar_varies) + lqg(order) * 2 + Ops(finite=2, cmp=4)  # isfinite; two clips
    return gate + ez + bank(grid, order) + lqgs + supervisor()


def selftune_step_cost(*, grid: int, order: int, scalar_varies: tuple[bool, bool] = (True, True)) -> StepCost:
    """The longest path of one self-tuning step with ``grid`` filters of ``order`` states.

    ``scalar_varies`` says whether g_u and g_c differ across the grid (a constant one is never
    interpolated).

    Examples
    --------
    >>> c = selftune_step_cost(grid=16, order=6, scalar_varies=(False, True))
    >>> c.flops, c.divisions, c.square_roots
    (2240, 24, 1)
    """
    o = step_ops(grid=grid, order=order, scalar_varies=scalar_varies)
    return StepCost(multiplications=o.mul, additions=o.add, comparisons=o.cmp, finiteness_tests=o.finite,
                    divisions=o.div, square_roots=o.sqrt)
