"""The innovation monitor's share of the generated C (:mod:`gimbalstab.controllers.monitor`).

Every piece is empty for a controller without a monitor, so its C is what it was.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from string import Template
from typing import Any

import numpy as np

from gimbalstab.codegen.literals import c_literal, c_table, group_sums
from gimbalstab.codegen.plan import INPUTS, LinearSum, StepCost
from gimbalstab.codegen.templates import MONITOR_FIELDS, MONITOR_MACROS, MONITOR_OBSERVE, MONITOR_REINIT, MONITOR_TABLES
from gimbalstab.controllers.monitor import InnovationMonitor
from gimbalstab.design.fixed_gain import FixedGainForm


@dataclass(frozen=True)
class MonitorParts:
    """The text the monitor adds at each placeholder of the templates, and its work per step."""

    macros: str = ""
    fields: str = ""
    tables: str = ""
    init: str = ""
    reset: str = ""
    declarations: str = ""
    observe: str = ""
    reinit: str = ""
    summary: str = ""
    reset_doc: str = ""
    step_doc: str = ""
    multiplications: int = 0
    additions: int = 0

    def cost(self, base: StepCost) -> StepCost:
        """``base`` plus the monitor's arithmetic (the gate's comparison included)."""
        if not self.observe:
            return base
        return dataclasses.replace(
            base,
            multiplications=base.multiplications + self.multiplications,
            additions=base.additions + self.additions,
            comparisons=base.comparisons + 1,
        )


def _sum(gain: str, values: np.ndarray, variables: list[str]) -> LinearSum:
    return LinearSum(tuple((f"{gain}[{j}]", variables[j]) for j, g in enumerate(values) if g != 0.0))


def _fill(template: Template, common: dict[str, Any], **values: Any) -> str:
    return template.substitute(common, **values)


def monitor_parts(
    monitor: InnovationMonitor | None, *, form: FixedGainForm, common: dict[str, Any], real: str
) -> MonitorParts:
    """The C of ``monitor`` for ``form`` (whose order it must fit), or empty parts for None."""
    if monitor is None:
        return MonitorParts()
    monitor.check_form(form.order)
    real_t = f"{common['name']}_real"
    H_c, H_d = monitor.H_c, monitor.H_d
    on_state = _sum("H_c", H_c, [f"s->x[{j}]" for j in range(form.order)])
    on_input = _sum("H_d", H_d, list(INPUTS))
    tables = [
        c_table(name, values, real_t=real_t, real=real, comment=comment)
        for name, values, comment, used in (
            ("H_c", H_c, "state to innovation", on_state.terms),
            ("H_d", H_d, "[z, cmd] to innovation", on_input.terms),
        )
        if used
    ]
    settings = dict(window=monitor.window, reset_after=monitor.reset_after)
    NAME, name = common["NAME"], common["name"]
    terms = len(on_state.terms) + len(on_input.terms)
    return MonitorParts(
        macros=_fill(MONITOR_MACROS, common, **settings),
        fields=_fill(MONITOR_FIELDS, common),
        tables=_fill(
            MONITOR_TABLES,
            common,
            tables="".join(tables).rstrip("\n"),
            weight_literal=c_literal(monitor.weight, real=real),
            gate_literal=c_literal(monitor.threshold, real=real),
            variance=f"{monitor.variance:.6g}",
            false_alarm=f"{monitor.false_alarm:g}",
        ),
        init="\n    s->n_violations = 0ul;\n    s->n_reinits = 0ul;",
        reset=f"\n    {name}_clear_window(s);",
        declarations=f"    {real_t} nu, q;\n    unsigned int j;\n",
        observe=_fill(MONITOR_OBSERVE, common, innovation=group_sums(on_state.c_expression(), on_input.c_expression())),
        reinit=_fill(MONITOR_REINIT, common, estimator_order=monitor.estimator_order),
        summary=(
            f"; innovation monitor: window {monitor.window}, gate {monitor.threshold:.6g}, "
            f"re-initialises after {monitor.reset_after} consecutive violations"
        ),
        reset_doc=", clear the innovation monitor's window",
        step_doc=(
            f"\n * Each accepted sample's innovation enters the monitor's window of {NAME}_WINDOW; a window\n"
            f" * whose sum passes the gate raises {NAME}_FAULT_INNOVATION, and {NAME}_RESET_AFTER such\n"
            " * samples in a row re-initialise the estimator's states."
        ),
        multiplications=terms + 2,  # the terms of nu, then nu * nu * WEIGHT
        additions=max(terms - 1, 0) + monitor.window,  # the sum of nu, then q over the window
    )
