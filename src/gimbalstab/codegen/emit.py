"""Emit plain C99 for any fixed-gain controller: ``<name>.h``, ``<name>.c``
and ``main_example.c``.

The C has no dynamic memory and needs no libm (``isfinite`` is a macro). The gains are
``static const`` tables printed with ``%.17g``, so they round-trip to the same doubles
(a float build gets float literals, so it compiles cleanly under ``-Wconversion``);
the arithmetic follows :class:`gimbalstab.controllers.FixedGainController` operation by
operation, so a double build agrees with it to rounding.
"""

from __future__ import annotations

import hashlib
import json
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab import __version__
from gimbalstab.codegen.interface import Interface
from gimbalstab.codegen.names import EXAMPLE_STEM, check_c_name
from gimbalstab.codegen.plan import StepCost, StepPlan, plan_step, step_cost
from gimbalstab.codegen.literals import c_literal, c_table, group_sums
from gimbalstab.codegen.monitor import monitor_parts
from gimbalstab.codegen.templates import EXAMPLE, EXAMPLE_LOOP, HEADER, PROVENANCE, SOURCE
from gimbalstab.controllers.fixed_gain import FaultPolicy
from gimbalstab.controllers.monitor import InnovationMonitor
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError

REAL_TYPES = ("double", "float")
_TABLES = ("A_c", "B_c", "C_c", "D_c", "E_c")
_TABLE_COMMENTS = {
    "A_c": "state to next state",
    "B_c": "[z, cmd] to next state",
    "C_c": "state to u_lin",
    "D_c": "[z, cmd] to u_lin",
    "E_c": "saturation excess u - u_lin to next state",
}


def config_hash(data: Mapping[str, Any]) -> str:
    """sha256 (hex) of the canonical JSON of a configuration mapping (sorted keys, no spaces).

    Examples
    --------
    >>> config_hash({"b": 1, "a": {"c": "inf"}}) == config_hash({"a": {"c": "inf"}, "b": 1})
    True
    """
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def gains_hash(form: FixedGainForm) -> str:
    """sha256 (hex) of A_c, B_c, C_c, D_c, E_c, u_max and T as little-endian float64."""
    h = hashlib.sha256()
    for name in _TABLES:
        h.update(np.ascontiguousarray(getattr(form, name), dtype="<f8").tobytes())
    h.update(struct.pack("<2d", float(form.saturation), float(form.period)))
    return h.hexdigest()


_FLOAT_MAX = float(np.finfo(np.float32).max)


def _check_float_range(form: FixedGainForm, real: str) -> None:
    if real != "float":
        return
    for name in (*_TABLES, "saturation"):
        values = np.abs(np.asarray(getattr(form, name)))  # checked real: ints compare as their floats
        if values.size and float(np.max(values)) > _FLOAT_MAX:
            raise ConfigError(
                f"{name} holds {float(np.max(values)):.3g}, beyond the float range ({_FLOAT_MAX:.3g}); use --real double",
                key="real",
            )


@dataclass(frozen=True, kw_only=True)
class Provenance:
    """Where a generated controller came from; printed in the header comment.

    Attributes
    ----------
    controller
        Which design produced the form, e.g. ``"lqg"``.
    config_hash
        From :func:`config_hash` of the scenario's canonical dict.
    version
        The gimbalstab version (default: the running one).
    interface
        The signals' units and signs, the timing and the design's record, printed as the
        header's INTERFACE comment (None: no such comment).
    """

    controller: str
    config_hash: str
    version: str = __version__
    interface: Interface | None = None


@dataclass(frozen=True)
class CSources:
    """The generated files: ``<name>.h``, ``<name>.c`` and ``main_example.c``, as text."""

    name: str
    real: str
    header: str
    source: str
    example: str
    cost: StepCost
    files: dict[str, str] = field(repr=False)

    def write(self, directory: Path) -> list[Path]:
        """Write the files into ``directory`` (created if missing) and return their paths.

        Raises
        ------
        ConfigError
            If the directory cannot be created or a file in it cannot be written.
        """
        directory = Path(directory)
        written = []
        try:
            directory.mkdir(parents=True, exist_ok=True)
            for filename, text in self.files.items():
                path = directory / filename
                path.write_text(text, encoding="utf-8")
                written.append(path)
        except OSError as exc:
            raise ConfigError(
                f"cannot write the C files to {directory}: {exc.strerror or exc.__class__.__name__}", key="out"
            ) from None
        return written


def _tables(form: FixedGainForm, real_t: str, real: str) -> str:
    out = []
    for name in _TABLES:
        values = np.asarray(getattr(form, name))  # checked real; c_literal prints each as a float
        if np.any(values != 0.0):
            out.append(c_table(name, values, real_t=real_t, real=real, comment=_TABLE_COMMENTS[name]))
        else:  # never referenced: an unused static const would not compile with -Werror
            out.append(f"/* {name}: {_TABLE_COMMENTS[name]}, all zero: left out */\n")
    return "\n".join(out)


def _update(plan: StepPlan) -> str:
    lines = []
    if plan.uses_excess:
        lines.append("    du = u - u_lin;")
    for i in range(plan.order):
        expr = group_sums(plan.state_state[i].c_expression(), plan.state_input[i].c_expression())
        if plan.state_excess[i]:
            expr = f"{expr} + E_c[{i}] * du" if expr else f"E_c[{i}] * du"
        lines.append(f"    xn[{i}] = {expr or '0'};")
    if plan.order:
        lines.append(f"    for (i = 0; i < {plan.order}; ++i) {{\n        s->x[i] = xn[i];\n    }}")
    return "\n".join(lines)


def _declarations(plan: StepPlan, real_t: str) -> str:
    lines = [f"    {real_t} u_lin, u;"]
    if plan.uses_excess:
        lines.append(f"    {real_t} du;")
    if plan.order:
        lines.append(f"    {real_t} xn[{plan.order}];")
        lines.append("    int i;")
    return "\n".join(lines) + "\n"


def generate_c(
    form: FixedGainForm,
    *,
    name: str,
    provenance: Provenance,
    real: str = "double",
    faults: FaultPolicy | None = None,
    monitor: InnovationMonitor | None = None,
) -> CSources:
    """Generate the C99 sources of a fixed-gain controller.

    Parameters
    ----------
    form
        The controller, e.g. from :func:`gimbalstab.design.lqg_fixed_gain`.
    name
        Prefix of the files and symbols: ``<name>.h``, ``<name>_step``, ``<NAME>_ORDER``.
    provenance
        Printed in the header comment of both files.
    real
        ``"double"`` or ``"float"``: the typedef ``<name>_real`` of gains, state and arithmetic.
        A float build's literals are the gains rounded to float (see :func:`c_literal`).
    faults
        The spans of z and cmd, the safe output and the input-fault limit (default
        :class:`~gimbalstab.controllers.FaultPolicy`), as in the Python controller.
    monitor
        The innovation monitor (:func:`~gimbalstab.controllers.lqg_innovation_monitor`), run
        as :class:`~gimbalstab.controllers.FixedGainController` runs it; None for none.

    Raises
    ------
    ConfigError
        For a name that is not a usable C identifier, an unknown real type, a malformed form,
        or, for ``"float"``, a gain beyond the float range.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.design import design_scenario, lqg_fixed_gain
    >>> import warnings; warnings.simplefilter("ignore")
    >>> form = lqg_fixed_gain(design_scenario(load_scenario()))
    >>> src = generate_c(form, name="lqg", provenance=Provenance(controller="lqg", config_hash="0" * 64))
    >>> sorted(src.files)
    ['lqg.c', 'lqg.h', 'main_example.c']
    >>> "double lqg_real;" in src.header
    True
    """
    check_c_name(name)
    if real not in REAL_TYPES:
        raise ConfigError(f"must be one of {', '.join(REAL_TYPES)}, found {real!r}", key="real")
    plan = plan_step(form)
    _check_float_range(form, real)
    policy = FaultPolicy() if faults is None else faults
    policy.check_output(form.saturation)
    spans = f"|z| <= {policy.z_limit:g} V, |cmd| <= {policy.cmd_limit:g} V"
    real_t = f"{name}_real"
    common = {"name": name, "NAME": name.upper(), "order": plan.order, "state_size": max(plan.order, 1)}
    parts = monitor_parts(monitor, form=form, common=common, real=real)
    cost = parts.cost(step_cost(form))

    def provenance_for(filename: str) -> str:
        return PROVENANCE.substitute(
            filename=filename,
            version=provenance.version,
            controller=provenance.controller,
            config_hash=provenance.config_hash,
            gains_hash=gains_hash(form),
            period="%.17g" % float(form.period),
            u_max="%.17g" % float(form.saturation),
            order=plan.order,
            real=real,
            cost=cost.summary(),
            faults=(f"{spans}, safe output {policy.safe_output:g} V, also after "
                    f"{policy.input_fault_limit} rejected samples in a row{parts.summary}"),
        ).rstrip("\n")

    interface = "" if provenance.interface is None else "\n" + provenance.interface.comment(
        name=name, period=float(form.period), saturation=float(form.saturation), z_limit=policy.z_limit,
        cmd_limit=policy.cmd_limit, safe_output=policy.safe_output, input_fault_limit=policy.input_fault_limit)
    header = HEADER.substitute(
        common,
        provenance=provenance_for(f"{name}.h") + interface,
        real=real,
        period_literal=c_literal(form.period),
        spans=spans,
        safe=f"{policy.safe_output:g}",
        input_fault_limit=policy.input_fault_limit,
        monitor_macros=parts.macros,
        monitor_fields=parts.fields,
        reset_doc=parts.reset_doc,
        step_doc=parts.step_doc,
    )
    source = SOURCE.substitute(
        common,
        provenance=provenance_for(f"{name}.c"),
        tables=_tables(form, real_t, real),
        u_max_literal=c_literal(form.saturation, real=real),
        z_limit_literal=c_literal(policy.z_limit, real=real),
        cmd_limit_literal=c_literal(policy.cmd_limit, real=real),
        u_safe_literal=c_literal(policy.safe_output, real=real),
        declarations=_declarations(plan, real_t) + parts.declarations,
        output=group_sums(plan.output_state.c_expression(), plan.output_input.c_expression()) or "0",
        update=_update(plan),
        monitor_tables=parts.tables,
        monitor_init=parts.init,
        monitor_reset=parts.reset,
        monitor_observe=parts.observe,
        monitor_reinit=parts.reinit,
    )
    iface = provenance.interface
    example = EXAMPLE.substitute(common, link="") if iface is None else EXAMPLE_LOOP.substitute(common, **iface.example_values())
    files = {f"{name}.h": header, f"{name}.c": source, f"{EXAMPLE_STEM}.c": example}
    return CSources(name=name, real=real, header=header, source=source, example=example, cost=cost, files=files)
