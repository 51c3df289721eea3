"""The code generator's edges, on the text alone: literals and tables that are C of the right type, the monitor's text,
the plan's terms and its operation count on forms whose sparsity is counted by hand, the form's checks.

No C is compiled here: a literal's or table's syntax is checked against the C99 grammar of a floating
constant (6.4.4.2) and an initializer list, and the count against the terms of the emitted step.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import math
import re
import struct

import numpy as np
import pytest
from scipy.stats import chi2

from gimbalstab.codegen import Provenance, generate_c, step_cost
from gimbalstab.codegen.emit import config_hash, gains_hash
from gimbalstab.codegen.monitor import MonitorParts, monitor_parts
from gimbalstab.codegen.literals import c_literal, c_table, group_sums
from gimbalstab.codegen.plan import LinearSum, StepCost, plan_step
from gimbalstab.controllers import FaultPolicy, InnovationMonitor
from gimbalstab.design import FixedGainForm
from gimbalstab.errors import ConfigError

# A C99 decimal floating constant: a fraction or an exponent makes it floating (an integer "10" is an int,
# and "10f" is not C at all); the suffix f makes it float.
DECIMAL_FLOATING = r"-?(?:(?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)"
DOUBLE_CONSTANT = re.compile(rf"^{DECIMAL_FLOATING}$")
FLOAT_CONSTANT = re.compile(rf"^{DECIMAL_FLOATING}f$")

VALUES = [0.1, -1.0 / 3.0, 10.0, -0.0, 1.0, 1e10, 1e16, 1e22, 1e300, 1e-300, 5e-324, 123456789.0, 16777217.0, 2.5e-3]


def form(A, B, C, D, E) -> FixedGainForm:
    return FixedGainForm(A_c=np.array(A, float).reshape(len(C), len(C)), B_c=np.array(B, float).reshape(len(C), 2),
                         C_c=np.array(C, float), D_c=np.array(D, float), E_c=np.array(E, float),
                         saturation=1.0, period=0.0025)


def generate(f: FixedGainForm, real: str = "double"):
    return generate_c(f, name="gs_t", real=real, provenance=Provenance(controller="test", config_hash="0" * 64))


# --- literals -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("value", VALUES)
def test_a_double_literal_is_a_double_constant_holding_the_value(value):
    text = c_literal(value)
    assert DOUBLE_CONSTANT.match(text), text
    assert float(text) == value and np.signbit(float(text)) == np.signbit(value)


@pytest.mark.parametrize("value", [v for v in VALUES if abs(v) < 3e38])
def test_a_float_literal_is_a_float_constant_holding_the_nearest_float(value):
    text = c_literal(value, real="float")
    assert FLOAT_CONSTANT.match(text), text
    # %.9g names a float32 exactly (9 = ceil(24 log10 2) + 1 digits): the compiler converts nothing
    assert np.float32(float(text[:-1])) == np.float32(value)


def test_literals_of_integral_values_get_a_fraction():
    # the documented examples, and the integral values that %g prints without a point or an exponent
    assert (c_literal(0.1), c_literal(0.1, real="float"), c_literal(10.0, real="float")) == (
        "0.10000000000000001", "0.100000001f", "10.0f")
    assert c_literal(10.0) == "10.0" and c_literal(1e16) == "10000000000000000.0"
    assert c_literal(1e22) == "1e+22" and c_literal(16777217.0, real="float") == "16777216.0f"
    assert c_literal(1e10, real="float") == "1e+10f"  # %.9g goes to an exponent: no fraction needed


# --- tables -------------------------------------------------------------------------------------------------


def _initializer(text: str, name: str, real_t: str) -> tuple[str, list]:
    """(dims, values) of ``static const real_t name dims = {..};``; the braces parsed as nested lists."""
    m = re.fullmatch(rf"/\* {name}: (.*) \*/\nstatic const {real_t} {name}((?:\[\d+\])+) = (.*);\n", text, re.S)
    assert m is not None, text
    body = re.sub(r"(\d)f\b", r"\1", m.group(3)).replace("{", "[").replace("}", "]")
    return m.group(2), ast.literal_eval(body)


@pytest.mark.parametrize("real", ["double", "float"])
def test_a_table_is_a_static_const_array_of_its_values(real):
    values = np.array([[0.5, -2.0, 1e-9], [3.0, 0.0, 7.25]])
    text = c_table("A_c", values, real_t="gs_real", real=real, comment="state to next state")
    assert text.startswith("/* A_c: state to next state */\n")
    dims, parsed = _initializer(text, "A_c", "gs_real")
    constant = FLOAT_CONSTANT if real == "float" else DOUBLE_CONSTANT  # every entry of the table's own type
    assert all(constant.match(t) for t in re.findall(r"[-0-9.e+]+f?", text.split("= ", 1)[1])), text
    dtype = np.float32 if real == "float" else float  # a float table holds the nearest floats exactly
    assert dims == "[2][3]" and np.array_equal(np.array(parsed, dtype=dtype), values.astype(dtype))
    assert text.count("\n") == 1 + 1 + 2 + 1  # comment, declaration with "{", one line per row, "};"
    vector = c_table("C_c", values[1], real_t="gs_real", real=real, comment="state to u_lin")
    dims, parsed = _initializer(vector, "C_c", "gs_real")
    assert dims == "[3]" and parsed == [3.0, 0.0, 7.25] and vector.count("\n") == 2
    assert all(constant.match(t) for t in re.findall(r"[-0-9.e+]+f?", vector.split("= ", 1)[1])), vector


def test_sums_are_grouped_left_to_right_as_numpy_adds_them():
    assert group_sums("a", "b") == "(a) + (b)"
    assert group_sums("a", "", "c") == "(a) + (c)"
    assert group_sums("", "b", "") == "b" and group_sums("a") == "a"
    assert group_sums("", "") == "" and group_sums() == ""


# --- the plan and its count ---------------------------------------------------------------------------------


def test_an_empty_sum_costs_nothing():
    assert (LinearSum(()).multiplications, LinearSum(()).additions, LinearSum(()).c_expression()) == (0, 0, "")
    one = LinearSum((("D_c[0]", "z"),))
    assert (one.multiplications, one.additions, one.c_expression()) == (1, 0, "D_c[0] * z")


def test_the_plan_keeps_exactly_the_non_zero_gains():
    f = form(A=[[0.9, 0.0], [0.1, 0.5]], B=[[1.0, 0.0], [0.0, 0.0]], C=[0.0, 3.0], D=[0.0, -2.0], E=[0.0, 0.2])
    p = plan_step(f)
    assert p.order == 2
    assert p.output_state.terms == (("C_c[1]", "s->x[1]"),) and p.output_input.terms == (("D_c[1]", "cmd"),)
    assert [s.terms for s in p.state_state] == [(("A_c[0][0]", "s->x[0]"),),
                                               (("A_c[1][0]", "s->x[0]"), ("A_c[1][1]", "s->x[1]"))]
    assert [s.terms for s in p.state_input] == [(("B_c[0][0]", "z"),), ()]
    assert p.state_state[1].c_expression() == "A_c[1][0] * s->x[0] + A_c[1][1] * s->x[1]"
    assert p.state_excess == (False, True) and p.uses_excess
    assert not plan_step(form(A=[[0.9]], B=[[1.0, 0.0]], C=[1.0], D=[0.0, 0.0], E=[0.0])).uses_excess


# Each case: the form, then its multiplications and additions counted by hand from its non-zero gains:
# u_lin = (C_c x) + (D_c e): one product per term, one add fewer than the terms per sum, one add joining
# the two sums when both have terms; du = u - u_lin: one add if any E_c,i != 0; each state: the same
# for (A_c x)_i + (B_c e)_i, plus one product and (when the row has other terms) one add for E_c,i du.
COUNTED = {
    # the docstring's PI: u_lin 2 mul 1 add, du 1 add, the state 3 mul 2 add
    "pi": (form(A=[[1.0]], B=[[0.01, 0.0]], C=[1.0], D=[2.0, 0.0], E=[0.1]), 5, 4),
    # no anti-windup: u_lin = 3 x1 (1 mul); x0: 0.9 x0 + z (2 mul, 1 add); x1: 0.1 x0 + 0.5 x1 (2 mul, 1 add)
    "no_antiwindup": (form(A=[[0.9, 0.0], [0.1, 0.5]], B=[[1.0, 0.0], [0.0, 0.0]], C=[0.0, 3.0], D=[0.0, 0.0],
                           E=[0.0, 0.0]), 5, 2),
    # a state driven by the excess alone (x1' = 0.2 du: 1 mul, no add), an input-only state (x0' = z - cmd)
    "excess_only": (form(A=[[0.0, 0.0], [0.0, 0.0]], B=[[1.0, -1.0], [0.0, 0.0]], C=[0.5, 0.0], D=[0.0, 0.0],
                         E=[0.0, 0.2]), 1 + 2 + 1, 1 + 1),
    # a state-only u_lin and a state-only row with its excess: u_lin 2 mul 1 add, du 1, x0 2 mul 1 add + 1 mul 1 add
    "state_only": (form(A=[[0.5, 0.5], [0.0, 0.0]], B=[[0.0, 0.0], [0.0, 0.0]], C=[1.0, 1.0], D=[0.0, 0.0],
                        E=[0.3, 0.0]), 2 + 3, 1 + 1 + 2),
    # the static gain: u_lin = D_c e, 2 mul 1 add
    "static": (FixedGainForm(A_c=np.zeros((0, 0)), B_c=np.zeros((0, 2)), C_c=np.zeros(0), D_c=np.array([4.0, -1.0]),
                             E_c=np.zeros(0), saturation=1.0, period=0.0025), 2, 1),
}


@pytest.mark.parametrize("case", sorted(COUNTED))
def test_the_count_is_the_hand_count_and_the_emitted_step_does_that_work(case):
    f, mul, add = COUNTED[case]
    cost = step_cost(f)
    assert (cost.multiplications, cost.additions, cost.flops) == (mul, add, mul + add)
    assert (cost.comparisons, cost.finiteness_tests, cost.divisions, cost.square_roots) == (6, 3, 0, 0)
    src = generate(f).source
    step = src[src.index("_step(gs_t_state"):]
    assert step.count(" * ") == mul and step.count(" + ") + step.count(" - u_lin") == add


def test_a_row_with_no_terms_updates_its_state_to_zero_and_no_gain_makes_u_lin_zero():
    f = form(A=[[0.0, 0.0], [0.0, 0.0]], B=[[0.0, 0.0], [0.0, 0.0]], C=[0.0, 0.0], D=[0.0, 0.0], E=[0.0, 0.7])
    src = generate(f).source
    assert "xn[0] = 0;" in src and "xn[1] = E_c[1] * du;" in src and "du = u - u_lin;" in src
    assert re.search(r"u_lin = 0;", src)
    for name in ("A_c", "B_c", "C_c", "D_c"):
        assert f"/* {name}: " in src and f"static const gs_t_real {name}" not in src
        assert re.search(rf"/\* {name}: [^*]*, all zero: left out \*/", src)
    assert "static const gs_t_real E_c[2] = {0.0, 0.69999999999999996};" in src


def test_the_summary_counts_each_kind_of_work():
    assert step_cost(COUNTED["pi"][0]).summary() == (
        "9 flops (5 multiplications, 4 additions), 6 comparisons, 3 finiteness tests")
    more = StepCost(multiplications=2, additions=1, comparisons=7, finiteness_tests=3, divisions=1, square_roots=2)
    assert more.flops == 6
    assert more.summary() == ("6 flops (2 multiplications, 1 additions, 1 division, 2 square roots), "
                              "7 comparisons, 3 finiteness tests")


# --- the form's checks name the matrix, the expected and the found shape ------------------------------------


def _good(**change) -> FixedGainForm:
    base = dict(A_c=np.eye(2), B_c=np.ones((2, 2)), C_c=np.ones(2), D_c=np.ones(2), E_c=np.ones(2),
                saturation=1.0, period=0.0025)
    return FixedGainForm(**{**base, **change})


def test_the_plan_refuses_a_form_that_its_own_check_refuses():
    # the form's checks are FixedGainForm.check's (tests/design/test_fixed_gain.py); the plan runs them first
    with pytest.raises(ConfigError, match=r"^form\.C_c: C_c must have shape \(2,\), found \(3,\)$"):
        plan_step(_good(C_c=np.ones(3)))
    with pytest.raises(ConfigError, match=r"^form\.saturation: must be a finite number > 0, found nan$"):
        plan_step(_good(saturation=np.nan))


def test_integer_gains_are_real_numbers():
    assert plan_step(_good(A_c=np.eye(2, dtype=int), D_c=np.array([1, 0]))).output_input.terms == (("D_c[0]", "z"),)


# --- emit: hashes, the float range, the files, and what the text says about the form and the faults ----------


def test_the_config_hash_is_the_sha256_of_the_canonical_json():
    # canonical: keys sorted, no spaces (the docstring), so the same mapping in any order hashes alike
    assert config_hash({"b": 1, "a": [1.5, "x"]}) == hashlib.sha256(b'{"a":[1.5,"x"],"b":1}').hexdigest()
    assert config_hash({"a": {"d": 2, "c": 1}}) == hashlib.sha256(b'{"a":{"c":1,"d":2}}').hexdigest()
    with pytest.raises(ValueError):  # NaN is not JSON: it would hash a text no reader can parse back
        config_hash({"a": math.nan})


def test_the_gains_hash_covers_every_gain_u_max_and_the_period_as_little_endian_doubles():
    f = COUNTED["no_antiwindup"][0]
    gains = [np.ravel(getattr(f, k)) for k in ("A_c", "B_c", "C_c", "D_c", "E_c")]  # row-major, in this order
    data = b"".join(struct.pack(f"<{v.size}d", *v) for v in gains)
    assert gains_hash(f) == hashlib.sha256(data + struct.pack("<2d", 1.0, 0.0025)).hexdigest()
    one_ulp = dataclasses.replace(f, period=np.nextafter(0.0025, 1.0))
    assert gains_hash(one_ulp) != gains_hash(f) != gains_hash(dataclasses.replace(f, saturation=2.0))
    assert f"gains      : sha256 {gains_hash(f)}" in generate(f).header
    assert gains_hash(_good(A_c=np.eye(2, dtype=int))) == gains_hash(_good())  # the values as float64, whatever the dtype


@pytest.mark.parametrize("name", ["A_c", "B_c", "C_c", "D_c", "E_c", "saturation"])
def test_a_float_build_takes_the_largest_float_and_refuses_beyond_it(name):
    f32 = float(np.finfo(np.float32).max)
    f = _good()
    at = dataclasses.replace(f, **{name: f32 if name == "saturation" else np.full_like(getattr(f, name), -f32)})
    assert generate(at, real="float").real == "float"
    beyond = np.nextafter(f32, math.inf)
    over = dataclasses.replace(f, **{name: beyond if name == "saturation" else np.full_like(getattr(f, name), -beyond)})
    with pytest.raises(ConfigError, match=rf"^real: {name} holds 3\.4e\+38, beyond the float range \(3\.4e\+38\); use --real double$"):
        generate(over, real="float")
    assert generate(over, real="double").real == "double"


def test_a_float_build_of_a_static_gain_has_no_empty_table_to_check():
    assert "typedef float gs_t_real;" in generate(COUNTED["static"][0], real="float").header


def test_the_files_are_written_where_asked_creating_the_folders(tmp_path):
    src = generate(COUNTED["pi"][0])
    assert sorted(src.files) == ["gs_t.c", "gs_t.h", "main_example.c"] and (src.name, src.real) == ("gs_t", "double")
    out = tmp_path / "a" / "b"
    written = src.write(out)
    assert [p.name for p in written] == list(src.files) and all(p.read_text() == src.files[p.name] for p in written)
    assert src.write(out) == written  # again into the same folder: overwritten
    assert src.files["gs_t.h"] == src.header and src.files["gs_t.c"] == src.source
    assert src.files["main_example.c"] == src.example
    assert all(text.isascii() for text in src.files.values())  # portable C: the same bytes in any encoding


def test_the_text_states_the_period_u_max_order_cost_and_fault_policy():
    f = COUNTED["pi"][0]
    policy = FaultPolicy(z_limit=5.0, cmd_limit=2.5, safe_output=0.5, input_fault_limit=7)
    src = generate_c(f, name="gs_t", provenance=Provenance(controller="pi", config_hash="0" * 64), faults=policy)
    for filename, text in (("gs_t.h", src.header), ("gs_t.c", src.source)):
        assert text.startswith(f"/*\n * {filename}: fixed-gain controller generated by gimbalstab ")
        assert " * controller : pi\n" in text and " * period T   : 0.0025000000000000001 s\n" in text
        assert " * u_max      : 1 V\n" in text and " * order n    : 1\n" in text and " * real       : double\n" in text
        assert " * cost/step  : 9 flops (5 multiplications, 4 additions), 6 comparisons, 3 finiteness tests\n" in text
        assert (" * faults     : |z| <= 5 V, |cmd| <= 2.5 V, safe output 0.5 V, also after 7 rejected samples "
                "in a row\n") in text
    h, c = src.header, src.source
    assert " */\n#ifndef GS_T_H\n" in h  # without an interface, nothing between the provenance and the guard
    assert "#define GS_T_ORDER 1 " in h and "#define GS_T_PERIOD 0.0025000000000000001 " in h
    assert "#define GS_T_INPUT_FAULT_LIMIT 7u " in h and "(|z| <= 5 V, |cmd| <= 2.5 V)" in h and "value (0.5 V)" in h
    assert "U_MAX = 1.0;" in c and "Z_LIMIT = 5.0;" in c and "CMD_LIMIT = 2.5;" in c and "U_SAFE = 0.5;" in c
    assert src.cost == step_cost(f)
    with pytest.raises(ConfigError, match=r"^safe_output: must lie within the saturation \[-1, 1\] V, found 1\.5$"):
        generate_c(f, name="gs_t", provenance=Provenance(controller="pi", config_hash="0" * 64),
                   faults=FaultPolicy(safe_output=1.5))


def test_the_default_fault_policy_is_the_python_controllers():
    h = generate(COUNTED["pi"][0]).header
    p = FaultPolicy()
    assert f"|z| <= {p.z_limit:g} V, |cmd| <= {p.cmd_limit:g} V, safe output {p.safe_output:g} V, also after " \
           f"{p.input_fault_limit} rejected samples in a row\n" in h


@pytest.mark.parametrize("case", sorted(COUNTED))
def test_the_step_declares_what_it_uses(case):
    f = COUNTED[case][0]
    src = generate(f).source
    p = plan_step(f)
    assert "    gs_t_real u_lin, u;\n" in src
    assert ("    gs_t_real du;\n" in src) == p.uses_excess == ("\n    du = u - u_lin;\n" in src)
    assert (f"    gs_t_real xn[{p.order}];\n    int i;\n" in src) == (p.order > 0)
    assert (f"    for (i = 0; i < {p.order}; ++i) {{\n        s->x[i] = xn[i];\n    }}" in src) == (p.order > 0)
    for i in range(p.order):
        assert re.search(rf"\n    xn\[{i}\] = [^;]+;\n", src)


@pytest.mark.parametrize(("case", "size"), [("pi", 1), ("no_antiwindup", 2), ("static", 1)])
def test_the_state_array_holds_the_order_and_at_least_one(case, size):
    # x[n] in the state struct (C99 has no zero-length array): the struct the caller allocates
    assert f"    gs_t_real x[{size}];" in generate(COUNTED[case][0]).header


def test_tables_carry_their_meaning():
    src = generate(_good()).source
    for name, comment in (("A_c", "state to next state"), ("B_c", "[z, cmd] to next state"), ("C_c", "state to u_lin"),
                          ("D_c", "[z, cmd] to u_lin"), ("E_c", "saturation excess u - u_lin to next state")):
        assert f"/* {name}: {comment} */\nstatic const gs_t_real {name}[" in src
    assert "};\n\n/* B_c: " in src and "};\n\n/* E_c: " in src  # one table after another, each a declaration
    assert "static const gs_t_real C_c[2] = {1.0f, 1.0f};" in generate(_good(), real="float").source


def test_a_folder_that_cannot_be_made_is_an_error_naming_out_and_why(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ConfigError, match=r"^out: cannot write the C files to .*file/sub: Not a directory$"):
        generate(_good()).write(blocker / "sub")


# --- the innovation monitor's share of the text ---------------------------------------------------------------


def _monitor(H_c=(0.0, -1.5), H_d=(1.0, -10.0)) -> InnovationMonitor:
    # a 3-sample window at tail probability 1e-6, variance margin 50: weight 1 / (50 x 2.5e-3) = 8
    return InnovationMonitor(H_c=np.array(H_c), H_d=np.array(H_d), variance=2.5e-3, weight=8.0, window=3,
                             false_alarm=1e-6, threshold=float(chi2.isf(1e-6, 3)), reset_after=5, estimator_order=1)


def _monitored(m: InnovationMonitor, real: str = "double"):
    return generate_c(_good(), name="gs_t", real=real, monitor=m,
                      provenance=Provenance(controller="test", config_hash="0" * 64))


def test_no_monitor_adds_nothing():
    parts = monitor_parts(None, form=_good(), common={"name": "gs_t", "NAME": "GS_T"}, real="double")
    assert parts == MonitorParts()
    base = step_cost(_good())
    assert parts.cost(base) == base


def test_the_monitor_text_holds_its_settings_tables_and_innovation():
    m = _monitor()
    src = _monitored(m)
    h, c = src.header, src.source
    assert "#define GS_T_WINDOW 3u " in h and "#define GS_T_RESET_AFTER 5u " in h and "gs_t_real chi[GS_T_WINDOW];" in h
    assert "/* H_c: state to innovation */\nstatic const gs_t_real H_c[2] = {0.0, -1.5};\n" in c
    assert "/* H_d: [z, cmd] to innovation */\nstatic const gs_t_real H_d[2] = {1.0, -10.0};\n" in c
    assert "static const gs_t_real WEIGHT = 8.0; /* 1 / (m S), 1/V^2; S = C P C' + R_d = 0.0025 V^2 */" in c
    assert f"static const gs_t_real GATE = {c_literal(m.threshold)}; /* chi-square(W) quantile of tail probability 1e-06 */" in c
    assert "    nu = (H_c[1] * s->x[1]) + (H_d[0] * z + H_d[1] * cmd);\n" in c
    assert "for (j = 0u; j < 1u; ++j) {\n            s->x[j] = 0;" in c  # the estimator's one state
    assert "    s->n_outages = 0ul;\n    s->n_violations = 0ul;\n    s->n_reinits = 0ul;\n}\n" in c  # in init
    assert "    s->outage = 0u;\n    gs_t_clear_window(s);\n}\n" in c  # in reset
    assert "static const gs_t_real H_c[2] = {0.0, -1.5};\n/* H_d: " in c  # one table after the other
    assert "    gs_t_real nu, q;\n    unsigned int j;\n" in c
    summary = (f"; innovation monitor: window 3, gate {m.threshold:.6g}, re-initialises after 5 consecutive "
               "violations")
    assert summary in h and summary in c
    assert "clear the fault bits, clear the innovation monitor's window (the counters are kept)" in h
    assert ("Each accepted sample's innovation enters the monitor's window of GS_T_WINDOW; a window\n"
            " * whose sum passes the gate raises GS_T_FAULT_INNOVATION, and GS_T_RESET_AFTER such\n"
            " * samples in a row re-initialise the estimator's states.") in h


def test_the_monitor_costs_its_terms_the_square_and_the_window():
    # nu: 3 terms (3 products, 2 adds); d = nu * nu * WEIGHT (2 products); q: W = 3 adds; the gate: 1 comparison
    base, src = step_cost(_good()), _monitored(_monitor())
    assert src.cost.multiplications == base.multiplications + 3 + 2
    assert src.cost.additions == base.additions + 2 + 3 and src.cost.comparisons == base.comparisons + 1
    assert src.cost.finiteness_tests == base.finiteness_tests
    assert f" * cost/step  : {src.cost.summary()}\n" in src.header


def test_a_monitor_on_the_inputs_alone_has_no_state_table():
    c = _monitored(_monitor(H_c=(0.0, 0.0), H_d=(1.0, 0.0))).source
    assert "static const gs_t_real H_c" not in c and "    nu = H_d[0] * z;\n" in c
    cost, base = _monitored(_monitor(H_c=(0.0, 0.0), H_d=(1.0, 0.0))).cost, step_cost(_good())
    assert (cost.multiplications - base.multiplications, cost.additions - base.additions) == (1 + 2, 0 + 3)
    c = _monitored(_monitor(H_c=(2.0, 0.0), H_d=(0.0, 0.0))).source
    assert "static const gs_t_real H_d" not in c and "    nu = H_c[0] * s->x[0];\n" in c


def test_a_float_monitor_has_float_constants():
    c = _monitored(_monitor(), real="float").source
    assert "WEIGHT = 8.0f;" in c and f"GATE = {c_literal(_monitor().threshold, real='float')};" in c
    assert "H_d[2] = {1.0f, -10.0f};" in c


@pytest.mark.parametrize(("real", "suffix"), [("double", ""), ("float", "f")])
def test_integer_gains_are_emitted_as_floating_constants(real, suffix):
    ints = FixedGainForm(A_c=np.eye(1, dtype=int), B_c=np.array([[1, 0]]), C_c=np.array([2]), D_c=np.array([3, 0]),
                         E_c=np.array([0]), saturation=10, period=0.0025)
    c = generate(ints, real=real).source
    assert f"static const gs_t_real C_c[1] = {{2.0{suffix}}};" in c and f"D_c[2] = {{3.0{suffix}, 0.0{suffix}}};" in c
    assert "/* E_c: " in c and "all zero: left out */" in c
