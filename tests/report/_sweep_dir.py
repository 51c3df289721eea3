"""Sweep directories with their page, written by ``gimbalstab sweep``, and readers of the page's figures.

Runs are 0.6 s (0.1 s of statistics after the 0.5 s discard), about 40 ms each; the modal
frequency reaches down to 116 Hz, where the nominal LQG is unstable, so some runs are.
"""

from __future__ import annotations

import base64
import json
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.errors import ConfigWarning

SPEC = """
samples = {samples}
seed = 7
duration = 0.6
controllers = {controllers}
metrics = ["los_rate_rms", "los_rate_peak", "control_rms", "saturation_fraction"]

[parameters."gimbal.modes[0].frequency_hz"]
distribution = "uniform"
low = 116.0
high = 190.0

[parameters."friction.coulomb_torque"]
distribution = "tolerance"
percent = 10.0
"""
PARAMETERS = ("friction.coulomb_torque", "gimbal.modes[0].frequency_hz")  # in key order, as the spec sorts them


def make_sweep_dir(folder: Path, *, samples: int, controllers: tuple[str, ...] = ("lqg",)) -> Path:
    """Run the sweep serially with its page; returns its output directory (``folder / "out"``)."""
    from gimbalstab.cli import main

    spec = folder / "spec.toml"
    spec.write_text(SPEC.format(samples=samples, controllers=json.dumps(list(controllers))), encoding="utf-8")
    out = folder / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        main(["sweep", str(spec), "--out", str(out), "--serial"])
    return out


def figure_data(page: str, div_id: str) -> list[dict[str, Any]]:
    """The traces of one figure of a page, as plotly's ``newPlot`` call receives them."""
    found = re.search(r'Plotly\.newPlot\(\s*"' + re.escape(div_id) + r'",\s*', page)
    if found is None:
        raise AssertionError(f"the page draws no figure {div_id!r}")
    data, _ = json.JSONDecoder().raw_decode(page, found.end())
    return data


def array(value: Any) -> np.ndarray:
    """A trace's array: a base64 typed array (``{"dtype", "bdata"}``) or a plain list."""
    if isinstance(value, dict):
        return np.frombuffer(base64.b64decode(value["bdata"]), dtype=np.dtype(value["dtype"]))
    return np.asarray(value)


def table_rows(page: str, table_id: str) -> list[list[str]]:
    """The body rows of a page's table, cell texts."""
    body = page[page.index(f'<table id="{table_id}">'):]
    body = body[:body.index("</table>")]
    return [re.findall(r"<td[^>]*>(.*?)</td>", row) for row in re.findall(r"<tr>(.*?)</tr>", body, re.S)[1:]]
