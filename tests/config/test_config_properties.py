"""Property: any TOML override tree gives a valid scenario or one line that names a key; never another exception.

The trees mix the schema's own tables and keys (so that validation reaches the physical
ranges and the checks across tables) with unknown ones, and values of every TOML type:
the preset's value scaled, the extremes of a float, NaN, infinities, strings, arrays and
tables where a value belongs. Half go through a TOML file, the other half as ``overrides``.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path
from typing import Any

from hypothesis import given
from hypothesis import strategies as st

from gimbalstab.config import load_scenario, preset_path
from gimbalstab.config.dump import dumps_toml
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario

PRESET: dict[str, Any] = tomllib.loads(preset_path().read_text(encoding="utf-8"))
SCALES = [-1.0, 0.0, 1e-9, 0.5, 1.0, 1.0, 2.0, 1e9]
WILD = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0, -1, 2**63 - 1, True, "", "x", "nan"]


def scalars() -> st.SearchStrategy[Any]:
    return st.one_of(
        st.sampled_from(WILD),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(2**63), 2**63 - 1),
        st.text(max_size=6),
        st.lists(st.floats(-10.0, 10.0), max_size=3),
    )


@st.composite
def value_for(draw: st.DrawFn, preset: Any) -> Any:
    """Something near the preset's value (scaled, or another of its type), or anything at all."""
    if draw(st.booleans()):
        return draw(scalars())
    if isinstance(preset, bool):
        return draw(st.booleans())
    if isinstance(preset, (int, float)):
        scaled = preset * draw(st.sampled_from(SCALES))
        return int(scaled) if isinstance(preset, int) and abs(scaled) < 2**63 else float(scaled)
    if isinstance(preset, str):
        return draw(st.sampled_from([preset, preset.upper(), "bogus"]))
    if isinstance(preset, list) and preset and isinstance(preset[0], dict):  # an array of tables
        return draw(st.lists(table_for(preset[0]), max_size=3))
    if isinstance(preset, list):
        return draw(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4))
    return draw(scalars())


@st.composite
def table_for(draw: st.DrawFn, preset: dict[str, Any]) -> dict[str, Any]:
    """A sub-tree of ``preset``'s table: some of its keys (sub-tables recursed into), maybe an unknown one."""
    keys = draw(st.lists(st.sampled_from(sorted(preset)), max_size=4, unique=True)) if preset else []
    out: dict[str, Any] = {}
    for key in keys:
        child = preset[key]
        if isinstance(child, dict) and draw(st.integers(0, 4)):
            out[key] = draw(table_for(child))
        else:
            out[key] = draw(value_for(child))
    if draw(st.integers(0, 5)) == 0:
        out[draw(st.sampled_from(["bogus", "Inertia", "modes "]))] = draw(scalars())
    return out


@st.composite
def trees(draw: st.DrawFn) -> dict[str, Any]:
    tables = draw(st.lists(st.sampled_from(sorted(PRESET)), min_size=1, max_size=3, unique=True))
    tree = {name: draw(table_for(PRESET[name])) for name in tables}
    if draw(st.integers(0, 6)) == 0:
        tree["unknown_table"] = {"x": 1.0}
    if draw(st.integers(0, 6)) == 0:
        tree[draw(st.sampled_from(tables))] = draw(scalars())  # a value where a table belongs
    return tree


def _check(load: Any) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConfigWarning)
            scenario = load()
    except ConfigError as exc:
        message = str(exc)
        assert message and "\n" not in message and "Traceback" not in message, message
        return
    assert isinstance(scenario, Scenario)


@given(tree=trees())
def test_an_override_tree_gives_a_scenario_or_one_line(tree: dict[str, Any]) -> None:
    _check(lambda: load_scenario(overrides=tree))


@given(tree=trees())
def test_a_toml_file_gives_a_scenario_or_one_line(tree: dict[str, Any], tmp_path_factory) -> None:
    try:
        text = dumps_toml(tree)
    except ConfigError:
        return  # not representable as TOML (e.g. a list of mixed tables and values): nothing to load
    path: Path = tmp_path_factory.mktemp("tree") / "config.toml"
    path.write_text(text, encoding="utf-8")
    _check(lambda: load_scenario(path))


@given(text=st.text(max_size=80))
def test_any_text_as_a_config_gives_a_scenario_or_one_line(text: str, tmp_path_factory) -> None:
    path: Path = tmp_path_factory.mktemp("text") / "config.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _check(lambda: load_scenario(path))
