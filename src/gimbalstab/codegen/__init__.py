"""Embedded C for fixed-gain controllers: plain C99 that computes what the Python computes."""

from gimbalstab.codegen.emit import REAL_TYPES, CSources, Provenance, config_hash, gains_hash, generate_c
from gimbalstab.codegen.interface import Interface
from gimbalstab.codegen.literals import c_literal
from gimbalstab.codegen.names import C_KEYWORDS, C_STANDARD_HEADERS, check_c_name
from gimbalstab.codegen.plan import StepCost, StepPlan, plan_step, step_cost

__all__ = [
    "C_KEYWORDS",
    "C_STANDARD_HEADERS",
    "CSources",
    "Interface",
    "Provenance",
    "REAL_TYPES",
    "StepCost",
    "StepPlan",
    "c_literal",
    "check_c_name",
    "config_hash",
    "gains_hash",
    "generate_c",
    "plan_step",
    "step_cost",
]
