"""Emit the self-tuning LQG as plain C99: ``<name>.h``, ``<name>.c`` and ``main_example.c``.

The tables are read from the Python controller's own parts, so C and Python share one
description of every number: the bank's stacks and likelihood constants from its
:class:`~gimbalstab.selftune.ModeFrequencyEstimator`, the watchdog's memory, rate limit and
return threshold from its :class:`~gimbalstab.selftune.Supervisor`, the regulator rows from
the schedule's designs and the fallback. The step's text is :mod:`.c_templates`; the fault
gate, the literals, the names, the example and the interface comment are those of the
fixed-gain emitter (:mod:`gimbalstab.codegen`). A double build computes what
:meth:`SelfTuningLQG.step` computes, to rounding (docs/selftune.md, "Embedded C").
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from gimbalstab import __version__
from gimbalstab.codegen import CSources, Provenance, StepCost, c_literal, check_c_name
from gimbalstab.codegen.literals import c_table
from gimbalstab.codegen.names import EXAMPLE_STEM
from gimbalstab.codegen.templates import EXAMPLE
from gimbalstab.controllers.fixed_gain import FaultPolicy
from gimbalstab.errors import ConfigError
from gimbalstab.selftune.build import SelfTuneDesign
from gimbalstab.selftune.c_cost import selftune_step_cost
from gimbalstab.selftune.c_header import FAULTS, HEADER, PROVENANCE
from gimbalstab.selftune.c_templates import SOURCE

Array = np.ndarray


def _literal(value: float, key: str) -> str:
    if math.isinf(value) and value > 0:
        return "HUGE_VAL"
    if not math.isfinite(value):
        raise ConfigError(f"must be finite (or +inf) for the C build, found {value!r}", key=key)
    return c_literal(value)


def selftune_tables(design: SelfTuneDesign) -> dict[str, Array]:
    """The step's tables, in the order of the C source, from the Python controller's parts.

    Per design i of the schedule: ``AD`` (A_d, row-major), ``B0``, ``C``, ``K`` (the bank's and
    the scheduled LQG's), ``G``, ``G_U``, ``G_C`` (eq. 16), ``S`` and ``LOG_S`` (the innovation
    variance, V^2, and its log); ``FB_*`` the fallback's.
    """
    est = design.controller().estimator
    ds, fb = design.schedule.designs, design.fallback
    n, m = est.K.shape
    return {
        "GRID_HZ": np.asarray(est.grid, dtype=float), "AD": est.A_d.reshape(n, m * m), "B0": est.B_0, "C": est.C,
        "K": est.K, "G": np.stack([d.G for d in ds]), "G_U": np.array([d.previous_control_gain for d in ds]),
        "G_C": np.array([d.command_gain for d in ds]), "S": est.S, "LOG_S": est.log_S,
        "FB_AD": fb.plant.Ad.reshape(-1), "FB_B0": fb.plant.B0, "FB_C": fb.plant.C, "FB_K": fb.K, "FB_G": fb.G,
        "FB_G_U": np.array(fb.previous_control_gain), "FB_G_C": np.array(fb.command_gain),
    }


_COMMENTS = {
    "GRID_HZ": "the schedule's mode frequencies, Hz", "AD": "A_d of each design, row-major",
    "B0": "B_0 of each design, per V", "C": "C of each design", "K": "current-form Kalman gain of each design, eq. (10)",
    "G": "regulator row of each design, eq. (16)", "G_U": "g_u of each design", "G_C": "command gain of each design, V/V",
    "S": "innovation variance C P C' + R_d of each filter, V^2", "LOG_S": "its natural log",
    "FB_AD": "the fallback's A_d, row-major", "FB_B0": "its B_0", "FB_C": "its C", "FB_K": "its Kalman gain",
    "FB_G": "its regulator row",
}


def _check_common(design: SelfTuneDesign) -> None:
    """One error gain, one saturation and one period for every design: the C holds each once."""
    everything = (*design.schedule.designs, design.fallback)
    for what in ("error_gain", "saturation"):
        values = {float(getattr(d, what)) for d in everything}
        if len(values) != 1:
            raise ConfigError(f"the designs differ in {what} ({sorted(values)}); the C build needs one",
                              key="selftune")


def generate_selftune_c(design: SelfTuneDesign, *, name: str, provenance: Provenance,
                        faults: FaultPolicy | None = None) -> CSources:
    """Generate the C99 sources of the self-tuning LQG.

    Parameters
    ----------
    design
        The schedule, its check and the fallback (:func:`~gimbalstab.selftune.design_selftune`).
    name
        Prefix of the files and symbols: ``<name>.h``, ``<name>_step``, ``<NAME>_GRID``.
    provenance
        Printed in the header comment of both files; its ``interface``, if any, becomes the
        header's INTERFACE comment.
    faults
        The spans of z and cmd, the safe output and the input-fault limit (default
        :class:`~gimbalstab.controllers.FaultPolicy`), as in the fixed-gain C.

    Raises
    ------
    ConfigError
        For a name that is not a usable C identifier, or designs that differ in error gain or
        saturation.

    Examples
    --------
    >>> import warnings; warnings.simplefilter("ignore")
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.selftune import SelfTuneSpec, design_selftune
    >>> d = design_selftune(load_scenario(), SelfTuneSpec(frequency_range_hz=(108.0, 180.0), grid_points=8,
    ...                                                   max_rms_loss=0.05))
    >>> src = generate_selftune_c(d, name="gs_st", provenance=Provenance(controller="selftune", config_hash="0" * 64))
    >>> sorted(src.files), "#define GS_ST_GRID 8" in src.header
    (['gs_st.c', 'gs_st.h', 'main_example.c'], True)
    """
    check_c_name(name)
    _check_common(design)
    policy = FaultPolicy() if faults is None else faults
    ctrl = design.controller()
    est, sup, spec = ctrl.estimator, ctrl.supervisor, design.spec.supervisor
    tables = selftune_tables(design)
    n, m = est.K.shape
    fb, T, u_max = design.fallback, float(ctrl.period), float(design.fallback.saturation)
    varies = (bool(np.any(np.diff(tables["G_U"]) != 0.0)), bool(np.any(np.diff(tables["G_C"]) != 0.0)))
    cost = selftune_step_cost(grid=n, order=m, scalar_varies=varies)
    constants = {
        "error_gain": float(fb.error_gain), "u_max_literal": u_max, "z_limit_literal": policy.z_limit,
        "cmd_limit_literal": policy.cmd_limit, "u_safe_literal": policy.safe_output,
        "nominal_literal": float(design.schedule.nominal_hz), "lam": est.lam, "one_minus_lam": 1.0 - est.lam,
        "lam_fast": est.lam_fast, "change_threshold": est.change_threshold, "watch_lam": sup.lam,
        "watch_one_minus_lam": 1.0 - sup.lam, "step_limit": sup.step_limit,
        "innovation_limit_literal": spec.innovation_limit, "spread_limit_literal": spec.spread_limit,
        "settle_tolerance": spec.settle_tolerance, "min_excitation_literal": spec.min_excitation,
        "return_threshold": sup.return_threshold, "period_literal": T,
    }
    h = hashlib.sha256()
    for values in (*tables.values(), np.array(list(constants.values()))):
        h.update(np.ascontiguousarray(values, dtype="<f8").tobytes())
    policy.check_output(u_max)
    spans = f"|z| <= {policy.z_limit:g} V, |cmd| <= {policy.cmd_limit:g} V"
    common = {"name": name, "NAME": name.upper(), "grid": n, "order": m}
    lo, hi = design.schedule.range_hz

    def provenance_for(filename: str) -> str:
        return PROVENANCE.substitute(
            common, filename=filename, version=provenance.version or __version__, controller=provenance.controller,
            config_hash=provenance.config_hash, tables_hash=h.hexdigest(), period="%.17g" % T,
            u_max="%.17g" % u_max, mode=design.schedule.mode, low=f"{lo:g}", high=f"{hi:g}",
            nominal=f"{design.schedule.nominal_hz:g}", cost=cost.summary(),
            faults=(f"{spans}, safe output {policy.safe_output:g} V, also after {policy.input_fault_limit} "
                    "rejected samples in a row"),
        ).rstrip("\n")

    iface = provenance.interface
    interface = "" if iface is None else "\n" + iface.comment(
        name=name, period=T, saturation=u_max, z_limit=policy.z_limit, cmd_limit=policy.cmd_limit,
        safe_output=policy.safe_output, input_fault_limit=policy.input_fault_limit, faults=FAULTS)
    header = HEADER.substitute(
        common, provenance=provenance_for(f"{name}.h") + interface, period_literal=c_literal(T), spans=spans,
        safe=f"{policy.safe_output:g}", input_fault_limit=policy.input_fault_limit,
        innovation_limit=f"{spec.innovation_limit:g}", spread_limit=f"{spec.spread_limit:g}",
        min_excitation=f"{spec.min_excitation:g}")
    real_t = f"{name}_real"
    text = "\n".join(
        c_table(k, v, real_t=real_t, real="double", comment=_COMMENTS[k]) if v.ndim else
        f"static const {real_t} {k} = {c_literal(float(v))}; /* the fallback's {k[3:].lower()} */\n"
        for k, v in tables.items())
    source = SOURCE.substitute(common, provenance=provenance_for(f"{name}.c"), tables=text,
                               **{k: _literal(float(v), f"selftune.{k}") for k, v in constants.items()})
    example = EXAMPLE.substitute(common, link=" -lm")  # sqrt
    files = {f"{name}.h": header, f"{name}.c": source, f"{EXAMPLE_STEM}.c": example}
    return CSources(name=name, real="double", header=header, source=source, example=example, cost=cost, files=files)
