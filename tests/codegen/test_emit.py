"""The generated text: round-trip gains, provenance, names, the operation count, and edge forms."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gimbalstab import __version__
from gimbalstab.codegen import CSources, Provenance, c_literal, check_c_name, generate_c, step_cost
from gimbalstab.controllers import FaultPolicy, FixedGainController
from gimbalstab.design import FixedGainForm
from gimbalstab.errors import ConfigError
from tests.codegen._sil import STRICT, build_shared, compile_c

PROVENANCE = Provenance(controller="lqg", config_hash="ab" * 32)


def generate(form: FixedGainForm, *, name: str = "gs_lqg", real: str = "double") -> CSources:
    return generate_c(form, name=name, real=real, provenance=PROVENANCE)


def c_table(source: str, name: str) -> np.ndarray:
    """Parse ``static const T name[..] = {...};`` back into floats."""
    m = re.search(rf"static const \w+ {name}((?:\[\d+\])+) = (\{{.*?\}});", source, re.S)
    if m is None:
        raise AssertionError(f"{name} not found")
    shape = tuple(int(d) for d in re.findall(r"\d+", m.group(1)))
    numbers = re.findall(r"[-+0-9.eE]+", m.group(2))
    return np.array([float(v) for v in numbers]).reshape(shape)


def test_gains_round_trip_exactly(lqg_form: FixedGainForm) -> None:
    src = generate(lqg_form).source
    for name in ("A_c", "B_c", "C_c", "D_c", "E_c"):
        np.testing.assert_array_equal(c_table(src, name), getattr(lqg_form, name))
    assert f"U_MAX = {c_literal(lqg_form.saturation)};" in src


@pytest.mark.parametrize("value", [0.1, -1.0 / 3.0, 1e-300, 5e-324, 1.7976931348623157e308, 10.0, -0.0, 2.5e-3])
def test_c_literal_round_trips(value: float) -> None:
    text = c_literal(value)
    assert float(text) == value and any(c in text for c in ".e")


def test_c_literal_refuses_a_type_it_does_not_know() -> None:
    with pytest.raises(ValueError, match=r"^real must be 'double' or 'float', found 'single'$"):
        c_literal(1.0, real="single")


@pytest.mark.parametrize("real", ["double", "float"])
def test_every_limit_of_the_fault_policy_is_a_literal_of_the_build_type(lqg_form: FixedGainForm, real: str) -> None:
    """A double literal in the float build would be converted by the compiler (a -Wconversion warning, and a
    limit that is not the float the build compares with)."""
    policy = FaultPolicy(z_limit=9.1, cmd_limit=2.3, safe_output=0.7)
    src = generate_c(lqg_form, name="gs_lqg", provenance=PROVENANCE, real=real, faults=policy).source
    for name, value in (("U_MAX", lqg_form.saturation), ("Z_LIMIT", 9.1), ("CMD_LIMIT", 2.3), ("U_SAFE", 0.7)):
        (literal,) = re.findall(rf"static const gs_lqg_real {name} = ([^;]+);", src)
        assert literal == c_literal(value, real=real), (name, literal)
        assert literal.endswith("f") is (real == "float"), (name, literal)


def test_provenance_in_both_files(lqg_form: FixedGainForm) -> None:
    src = generate(lqg_form, real="float")
    for text in (src.header, src.source):
        assert f"gimbalstab {__version__}" in text
        assert "config     : sha256 " + "ab" * 32 in text
        assert "period T   : 0.0025000000000000001 s" in text
        assert "u_max      : 10 V" in text
        assert "real       : float" in text
        assert "90 flops" in text
    assert "typedef float gs_lqg_real;" in src.header


def test_no_dynamic_memory_and_no_libm(lqg_form: FixedGainForm) -> None:
    src = generate(lqg_form)
    for text in (src.header, src.source):
        includes = re.findall(r"#include\s+(\S+)", text)
        assert set(includes) <= {"<math.h>", '"gs_lqg.h"'}
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        called = set(re.findall(r"\b([A-Za-z_]\w*)\s*\(", code)) - {"if", "for", "while", "sizeof", "return"}
        assert called <= {"isfinite", "gs_lqg_init", "gs_lqg_reset", "gs_lqg_restart", "gs_lqg_step"}, called


def test_operation_count_of_a_dense_form() -> None:
    n = 3
    rng = np.random.default_rng(0)
    form = FixedGainForm(
        A_c=rng.uniform(0.1, 1, (n, n)), B_c=rng.uniform(0.1, 1, (n, 2)), C_c=rng.uniform(0.1, 1, n),
        D_c=rng.uniform(0.1, 1, 2), E_c=rng.uniform(0.1, 1, n), saturation=1.0, period=1e-3,
    )
    cost = step_cost(form)
    # u_lin: n + 2 products, n + 1 sums; du: 1; each state: n + 3 products, n + 2 sums.
    assert cost.multiplications == (n + 2) + n * (n + 3)
    assert cost.additions == (n + 1) + 1 + n * (n + 2)
    assert cost.flops == 43 and cost.comparisons == 6 and cost.finiteness_tests == 3


def test_operation_count_follows_the_sparsity(lqg_form: FixedGainForm) -> None:
    nnz = sum(int(np.count_nonzero(getattr(lqg_form, k))) for k in ("A_c", "B_c", "C_c", "D_c", "E_c"))
    cost = step_cost(lqg_form)
    # The brassboard LQG's zeros are its structure. A_c (6 x 6): the friction column cancels outside the
    # friction row (eq. 16: u cancels T_f where both enter, so 5 zeros), the gyro's second state reaches
    # neither the gimbal nor the friction (4), the friction row sees only x4 and itself (3): 24 terms.
    # B_c is full (12), C_c lacks g5 = 0 (5), D_c (2), E_c: u does not drive the friction (5).
    assert cost.multiplications == nnz == 24 + 12 + 5 + 2 + 5
    A = lqg_form.A_c != 0
    assert not A[:5, 5].any() and A[5, 5] and not A[[0, 1, 2, 5], 4].any() and A[5].tolist() == [0, 0, 0, 1, 0, 1]
    src = generate(lqg_form).source
    step = src[src.index("_step(gs_lqg_state"):]
    assert step.count(" * ") == cost.multiplications
    assert step.count(" + ") + step.count(" - u_lin") == cost.additions


@pytest.mark.parametrize("name", ["1abc", "a-b", "a b", "", "_hidden", "int", "float", "static", "bool", "main_example"])
def test_bad_names_are_refused(lqg_form: FixedGainForm, name: str) -> None:
    with pytest.raises(ConfigError, match=r"C identifier|C keyword|reserves|overwrite"):
        generate(lqg_form, name=name)


def test_good_names_pass() -> None:
    assert check_c_name("Gimbal_2") == "Gimbal_2"


def test_unknown_real_type_is_refused(lqg_form: FixedGainForm) -> None:
    with pytest.raises(ConfigError, match=r"real: must be one of double, float, found 'half'"):
        generate(lqg_form, real="half")


def test_malformed_form_is_refused(lqg_form: FixedGainForm) -> None:
    bad = FixedGainForm(
        A_c=lqg_form.A_c, B_c=lqg_form.B_c[:, :1], C_c=lqg_form.C_c, D_c=lqg_form.D_c, E_c=lqg_form.E_c,
        saturation=10.0, period=0.0025,
    )
    with pytest.raises(ConfigError, match=r"form\.B_c: B_c must have shape \(6, 2\), found \(6, 1\)"):
        generate(bad)
    nan = FixedGainForm(
        A_c=lqg_form.A_c, B_c=lqg_form.B_c, C_c=lqg_form.C_c * np.nan, D_c=lqg_form.D_c, E_c=lqg_form.E_c,
        saturation=10.0, period=0.0025,
    )
    with pytest.raises(ConfigError, match=r"form\.C_c: C_c must hold finite real numbers"):
        generate(nan)


def test_unwritable_directory_is_a_config_error(lqg_form: FixedGainForm, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ConfigError, match=r"cannot write the C files to .*file/sub"):
        generate(lqg_form).write(blocker / "sub")


def sparse_forms() -> dict[str, FixedGainForm]:
    pi = FixedGainForm(  # a PI with anti-windup, the command unused: zero columns and entries
        A_c=np.eye(1), B_c=np.array([[0.05, 0.0]]), C_c=np.ones(1), D_c=np.array([2.0, 0.0]),
        E_c=np.array([0.1]), saturation=1.0, period=0.0025,
    )
    no_antiwindup = FixedGainForm(
        A_c=np.array([[0.9, 0.0], [0.1, 0.5]]), B_c=np.array([[1.0, 0.0], [0.0, 0.0]]),
        C_c=np.array([0.0, 3.0]), D_c=np.zeros(2), E_c=np.zeros(2), saturation=1.0, period=0.0025,
    )
    static_gain = FixedGainForm(
        A_c=np.zeros((0, 0)), B_c=np.zeros((0, 2)), C_c=np.zeros(0), D_c=np.array([4.0, -1.0]),
        E_c=np.zeros(0), saturation=1.0, period=0.0025,
    )
    return {"pi": pi, "no_antiwindup": no_antiwindup, "static_gain": static_gain}


@pytest.mark.parametrize("kind", sorted(sparse_forms()))
def test_sparse_and_degenerate_forms_compile_and_agree(kind: str, tmp_path: Path) -> None:
    form = sparse_forms()[kind]
    built = build_shared(form, tmp_path, name=f"gs_{kind}", real="double")  # -Werror: no unused tables
    rng = np.random.default_rng(3)
    z, cmd = rng.normal(0.0, 0.5, 300), rng.normal(0.0, 0.5, 300)
    c, py = built.controller(), FixedGainController(form)
    u_c = np.array([c.step(float(a), float(b)) for a, b in zip(z, cmd)])
    u_py = np.array([py.step(float(a), float(b)) for a, b in zip(z, cmd)])
    assert np.any(np.abs(u_py) == 1.0)
    np.testing.assert_allclose(u_c, u_py, rtol=1e-12, atol=1e-12)


def test_example_compiles_and_shows_the_call_sequence(lqg_form: FixedGainForm, tmp_path: Path) -> None:
    for real in ("double", "float"):
        d = tmp_path / real
        generate(lqg_form, real=real).write(d)
        compile_c([*STRICT, "-O2", "main_example.c", "gs_lqg.c", "-o", "main_example"], cwd=d)
        out = subprocess.run([str(d / "main_example")], capture_output=True, text=True, timeout=60, check=True).stdout
        assert out.count("u = ") == 10
        # the build line it documents needs no library (the self-tuning LQG's adds -lm for its sqrt)
        assert " *   cc -std=c99 -Wall -Wextra -pedantic -O2 main_example.c gs_lqg.c -o main_example && ./main_example\n" \
            in (d / "main_example.c").read_text(encoding="utf-8")
        assert "fault 0x1 at sample 5 (1 so far): reset" in out


@pytest.mark.parametrize("header", ["math", "stdio", "stdlib", "string", "stdint", "limits", "time", "Math"])
def test_names_that_shadow_a_standard_header_are_refused(header: str) -> None:
    with pytest.raises(ConfigError, match=rf"^name: '{header}' would write {header}\.h, which shadows the C standard header"):
        check_c_name(header)


def test_names_that_only_contain_a_header_name_pass() -> None:
    for name in ("gs_math", "mathematics", "stdio2", "my_string"):
        assert check_c_name(name) == name


def test_a_float_build_holds_the_gains_rounded_to_float(lqg_form: FixedGainForm) -> None:
    src = generate(lqg_form, real="float").source
    for name in ("A_c", "B_c", "C_c", "D_c", "E_c"):
        table = c_table(src, name)
        # Each literal (9 significant digits) names exactly the float nearest the double gain.
        np.testing.assert_array_equal(table.astype(np.float32), getattr(lqg_form, name).astype(np.float32))
    assert re.search(r"static const gs_lqg_real A_c\[6\]\[6\] = \{\n    \{[-0-9.e+]+f, ", src)
    assert "U_MAX = 10.0f;" in src


def test_a_gain_beyond_the_float_range_is_refused_for_a_float_build(lqg_form: FixedGainForm) -> None:
    big = FixedGainForm(
        A_c=lqg_form.A_c, B_c=lqg_form.B_c * 1e39, C_c=lqg_form.C_c, D_c=lqg_form.D_c, E_c=lqg_form.E_c,
        saturation=lqg_form.saturation, period=lqg_form.period,
    )
    with pytest.raises(ConfigError, match=r"^real: B_c holds .*beyond the float range .*use --real double$"):
        generate(big, real="float")
    assert "B_c" in generate(big, real="double").source


def test_a_name_too_long_for_c99_external_identifiers_is_refused() -> None:
    assert check_c_name("a" * 25) == "a" * 25  # a..a_reset: 31 characters
    with pytest.raises(ConfigError, match=r"^name: 'aaaaaaaaaaaaaaaa'\.\.\. is 26 characters long; at most 25 \(C99"):
        check_c_name("a" * 26)
