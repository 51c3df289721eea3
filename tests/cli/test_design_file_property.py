"""A design file with one number edited to an absurd value: refused with one line, or run to finite outputs.

Each example takes the design file `gimbalstab design --out` writes for the brassboard, sets one of
its numbers (a gain, the saturation, the period, a monitor setting, a recorded margin) to NaN, an
infinity, a huge, a tiny or a negative value, and runs a command on it. The command must either
refuse it with exactly one line and exit 2, or exit 0 with finite outputs and a control within the
saturation. 200 examples per command at full size (GIMBALSTAB_TEST_SIZE=full); in `make test` 20
for simulate and codegen and 4 for the others.
"""

from __future__ import annotations

import json
import math
import re
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gimbalstab.config.dump import dumps_toml
from tests._helpers import error_lines, run_cli as run
from tests.conftest import sized

EXAMPLES = {"simulate": sized(20, 200), "codegen": sized(20, 200), "compare": sized(4, 200), "study": sized(4, 200),
            "report": sized(4, 200), "sweep": sized(4, 200)}
ABSURD = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, -1e-300, 0.0, 5e-324]),
    st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12),
)


@pytest.fixture(scope="module")
def design(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    path = tmp_path_factory.mktemp("design") / "design.toml"
    from gimbalstab.cli import main

    try:
        main(["design", "--out", str(path)])
    except SystemExit as exc:
        assert not exc.code
    return tomllib.loads(path.read_text(encoding="utf-8"))


def _numbers(doc: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """The paths of every number in a parsed TOML document (a list's items by index)."""
    if isinstance(doc, dict):
        return [p for k, v in doc.items() for p in _numbers(v, (*path, k))]
    if isinstance(doc, list):
        return [p for i, v in enumerate(doc) for p in _numbers(v, (*path, i))]
    return [path] if isinstance(doc, (int, float)) and not isinstance(doc, bool) else []


def _edited(doc: dict[str, Any], path: tuple[Any, ...], value: float) -> dict[str, Any]:
    out = json.loads(json.dumps(doc))  # a deep copy (the document holds no NaN: it was written strictly)
    node = out
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return out


def _refused_or_ran(argv: list[str], capsys: Any, *, key: str = "--design") -> tuple[int, str]:
    code, out, err = run(argv, capsys)
    lines = error_lines(err)
    assert "Traceback" not in err, err
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith(f"gimbalstab: error: {key}: "), err
    else:
        assert code == 0 and lines == [], err
    return code, out


def _strict_json(path: Path) -> Any:
    def refuse(name: str) -> None:
        raise AssertionError(f"{path.name} holds {name}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


def _finite_within(metrics: dict[str, Any], u_max: float, where: Any) -> None:
    for name in ("los_rate_rms", "los_rate_peak", "control_rms"):
        assert math.isfinite(metrics[name]), (where, metrics)
    assert metrics["control_rms"] <= u_max * (1 + 1e-12), (where, metrics)


SWEEP = """samples = 2
duration = 0.6
controllers = ["lqg"]
design = "design.toml"
[parameters."gimbal.inertia"]
distribution = "uniform"
low = 5.0
high = 6.0
"""

COMMANDS = ("simulate", "codegen", "compare", "study", "report", "sweep")


@pytest.mark.slow
@pytest.mark.parametrize("command", COMMANDS)
def test_one_absurd_number_in_a_design_file_is_refused_or_runs_finite(design: dict[str, Any], capsys: Any,
                                                                      command: str) -> None:
    paths = _numbers(design)
    assert len(paths) > 60  # the gains, the monitor, the margins and the record
    codes: list[int] = []

    @settings(max_examples=EXAMPLES[command], deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(index=st.integers(min_value=0, max_value=len(paths) - 1), value=ABSURD)
    def check(index: int, value: float) -> None:
        doc = _edited(design, paths[index], value)
        with tempfile.TemporaryDirectory() as tmp:
            file, out = Path(tmp) / "design.toml", Path(tmp) / "out"
            file.write_text(dumps_toml(doc), encoding="utf-8")
            if command == "simulate":
                code, _ = _refused_or_ran(["simulate", "--design", str(file), "--duration", "0.6", "--out", str(out)],
                                          capsys)
                codes.append(code)
                if code == 0:
                    _finite_within(_strict_json(out / "metrics.json"), doc["controller"]["saturation"],
                                   (paths[index], value))
            elif command == "codegen":
                code, _ = _refused_or_ran(["codegen", "--design", str(file), "--out", str(out)], capsys)
                codes.append(code)
                if code == 0:
                    source = (out / "gs_lqg.c").read_text(encoding="utf-8")
                    assert not re.search(r"\b(nan|inf|NAN|INFINITY)\b", source), (paths[index], value)
            elif command == "compare":
                code, _ = _refused_or_ran(["compare", "--design", str(file), "--duration", "0.6", "--no-html", "--out", str(out)],
                                          capsys)
                codes.append(code)
                if code == 0:
                    summary = _strict_json(out / "compare.json")
                    assert math.isfinite(summary["lqg"]["metrics"]["los_rate_rms"]), (paths[index], value)
            elif command == "study":
                code, _ = _refused_or_ran(["study", "friction", "--design", str(file), "--duration", "0.6", "--laws",
                                           "coulomb_viscous", "--no-html", "--out", str(out)], capsys)
                codes.append(code)
                if code == 0:
                    (law,) = _strict_json(out / "study.json")["laws"]
                    _finite_within(law["lqg"], doc["controller"]["saturation"], (paths[index], value))
            elif command == "report":
                code, _ = _refused_or_ran(["report", "--design", str(file), "--out", str(out)], capsys)
                codes.append(code)
                if code == 0:
                    page = _strict_json(out / "design.json")
                    assert page["margins"]["stable"] is True, (paths[index], value, page["margins"])
                    assert math.isfinite(page["margins"]["phase_margin_deg"]), (paths[index], value)
            else:
                (Path(tmp) / "spec.toml").write_text(SWEEP, encoding="utf-8")
                code, _ = _refused_or_ran(["sweep", str(Path(tmp) / "spec.toml"), "--serial", "--out", str(out)], capsys,
                                          key="design")
                codes.append(code)
                if code == 0:
                    (summary,) = _strict_json(out / "summary.json")
                    assert summary["runs"] == 2 and summary["failed_fraction"] == 0.0, (paths[index], value, summary)

    check()
    if EXAMPLES[command] >= 20:  # both ways were taken: edits that are refused, and edits that run
        assert {0, 2} <= set(codes), codes
