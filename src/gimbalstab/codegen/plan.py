"""What one step computes, term by term, and what it costs.

Only the non-zero gains of the fixed-gain form become terms, so the
generated C and the operation count below describe the same arithmetic. Dropping an
exactly zero term does not change a sum of finite numbers, so the C still computes
what :class:`gimbalstab.controllers.FixedGainController` computes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm

INPUTS = ("z", "cmd")  # the C names of e = [z, cmd]


@dataclass(frozen=True)
class LinearSum:
    """``sum_j gain_j * variable_j`` over the non-zero gains, as C operands."""

    terms: tuple[tuple[str, str], ...]  # (gain, variable), e.g. ("A_c[0][3]", "s->x[3]")

    @property
    def multiplications(self) -> int:
        return len(self.terms)

    @property
    def additions(self) -> int:
        return max(len(self.terms) - 1, 0)

    def c_expression(self) -> str:
        return " + ".join(f"{g} * {v}" for g, v in self.terms)


@dataclass(frozen=True)
class StepPlan:
    """The sums of one step: ``u_lin = (C_c x) + (D_c e)`` and, per state i,
    ``x_i' = (A_c x)_i + (B_c e)_i + E_c,i (u - u_lin)``, evaluated in that order."""

    order: int
    output_state: LinearSum  # C_c x
    output_input: LinearSum  # D_c e
    state_state: tuple[LinearSum, ...]  # rows of A_c x
    state_input: tuple[LinearSum, ...]  # rows of B_c e
    state_excess: tuple[bool, ...]  # E_c,i != 0

    @property
    def uses_excess(self) -> bool:
        """Whether u - u_lin is needed at all."""
        return any(self.state_excess)


@dataclass(frozen=True)
class StepCost:
    """Floating-point work of one generated step in the linear regime or in saturation.

    Attributes
    ----------
    multiplications, additions
        Real multiplies and adds (subtractions included).
    comparisons
        The four comparisons of z and cmd with their spans and the two of the saturation.
    finiteness_tests
        ``isfinite`` on z, cmd and u_lin.
    divisions, square_roots
        Real divides and square roots (none in a fixed-gain step).
    """

    multiplications: int
    additions: int
    comparisons: int
    finiteness_tests: int
    divisions: int = 0
    square_roots: int = 0

    @property
    def flops(self) -> int:
        """Multiplications, additions, divisions and square roots, one flop each: the usual flop count."""
        return self.multiplications + self.additions + self.divisions + self.square_roots

    def summary(self) -> str:
        other = "".join(f", {n} {what}{'s' if n != 1 else ''}" for n, what in (
            (self.divisions, "division"), (self.square_roots, "square root")) if n)
        return (
            f"{self.flops} flops ({self.multiplications} multiplications, {self.additions} additions{other}), "
            f"{self.comparisons} comparisons, {self.finiteness_tests} finiteness tests"
        )


def _sum(gain: str, values: np.ndarray, variables: list[str]) -> LinearSum:
    return LinearSum(tuple((f"{gain}[{j}]", variables[j]) for j, g in enumerate(values) if g != 0.0))


def plan_step(form: FixedGainForm) -> StepPlan:
    """The terms of one step of ``form``, zero gains left out.

    Raises
    ------
    ConfigError
        If a matrix of the form has the wrong shape or a non-finite entry, or if
        u_max or T is not a finite positive number.
    """
    form.check()
    n = form.order
    x = [f"s->x[{j}]" for j in range(n)]
    inputs = list(INPUTS)
    # Only which gains are zero is read here (checked real, so ints compare as floats do);
    # their values are the tables' (emit).
    return StepPlan(
        order=n,
        output_state=_sum("C_c", form.C_c, x),
        output_input=_sum("D_c", form.D_c, inputs),
        state_state=tuple(_sum(f"A_c[{i}]", form.A_c[i], x) for i in range(n)),
        state_input=tuple(_sum(f"B_c[{i}]", form.B_c[i], inputs) for i in range(n)),
        state_excess=tuple(bool(e != 0.0) for e in form.E_c),
    )


def step_cost(form: FixedGainForm) -> StepCost:
    """Count the floating-point operations of one generated step, from the sparsity of the form.

    Every exactly zero gain is skipped by the generated code and by the count, so the
    count is what a DSP has to execute per sample (the work is the same whether or
    not the output saturates).

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.design import FixedGainForm
    >>> pi = FixedGainForm(A_c=np.eye(1), B_c=np.array([[0.01, 0.0]]), C_c=np.ones(1),
    ...                    D_c=np.array([2.0, 0.0]), E_c=np.array([0.1]), saturation=10.0, period=0.0025)
    >>> step_cost(pi).flops
    9
    """
    p = plan_step(form)
    mul = p.output_state.multiplications + p.output_input.multiplications
    add = p.output_state.additions + p.output_input.additions
    add += int(bool(p.output_state.terms) and bool(p.output_input.terms))
    add += int(p.uses_excess)  # du = u - u_lin
    for sx, se, excess in zip(p.state_state, p.state_input, p.state_excess):
        mul += sx.multiplications + se.multiplications + int(excess)
        add += sx.additions + se.additions + int(bool(sx.terms) and bool(se.terms))
        add += int(excess and bool(sx.terms or se.terms))
    return StepCost(multiplications=mul, additions=add, comparisons=6, finiteness_tests=3)
