"""The README's Python API block runs as it stands, and prints what the commands print."""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_python_block_runs_and_agrees_with_the_commands(tmp_path: Path) -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## The Python API"):]
    block = re.search(r"```python\n(.*?)```", section, re.S)
    assert block is not None
    code = block.group(1).replace('Path("examples/two_mode.toml")', f'Path({str(ROOT / "examples" / "two_mode.toml")!r})')
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), {})  # noqa: S102 - the README's own code
    finally:
        os.chdir(cwd)
    printed = out.getvalue()
    gm = float(re.search(r"GM ([+-][\d.]+) dB", printed).group(1))  # type: ignore[union-attr]
    rms = float(re.search(r"LOS rate ([\d.]+) mrad/s", printed).group(1))  # type: ignore[union-attr]
    ratio = float(re.search(r"([\d.]+)x below no control", printed).group(1))  # type: ignore[union-attr]
    assert 3.0 < gm < 3.8  # `gimbalstab reproduce --config examples/two_mode.toml`: +3.4 dB
    assert 0.7 < rms < 1.4 and ratio > 30  # the same run, 5 s instead of 20: 0.997 mrad/s, 71x over 20 s
    assert (tmp_path / "run1" / "signals.csv").exists()
    assert "gs_lqg_step" in (tmp_path / "gs_lqg.h").read_text(encoding="utf-8")


def test_run_metrics_needs_a_scenario_or_both_values() -> None:
    import numpy as np
    import pytest

    from gimbalstab.analysis import run_metrics
    from gimbalstab.sim import SimResult

    z = np.zeros(4)
    r = SimResult(np.arange(4) * 0.5, np.array([9.0, 1, -1, 1]), z, z, z, z, z, z, z)
    with pytest.raises(TypeError, match="scenario=, or both discard="):
        run_metrics(r, discard=0.5)
    assert run_metrics(r, discard=0.5, saturation=10.0).los_rate_rms == 1.0
