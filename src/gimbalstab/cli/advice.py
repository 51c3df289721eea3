"""A design that has no solution, told to a user: the keys involved and what to change.

The design layer explains a failed Riccati equation in control terms (which state, which
eigenvalue); a user needs to know which of their configuration keys put the plant there.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from gimbalstab.config import preset_path, scenario_to_dict
from gimbalstab.config.loader import read_toml
from gimbalstab.design import LQGDesign, design_scenario
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.params import Scenario

# What puts each state of the design model out of reach: the keys that set it (patterns,
# so that a mode's keys match however the [gimbal] table spells them) and the advice.
_CAUSES: dict[str, tuple[tuple[str, ...], str]] = {
    "friction": (
        (r"gimbal\.inertia$", r"sampling\.period$"),
        "the gyro cannot see the friction torque change the LOS rate within one sample (the change "
        "scales as sampling.period / gimbal.inertia), so the Kalman filter cannot estimate it; "
        "use a smaller gimbal.inertia or a longer sampling.period",
    ),
    "mode": (
        (r"gimbal\.mode.*damping$", r"gimbal\.mode.*frequency_hz$", r"sampling\.period$"),
        "the structural mode is undamped or nearly so: its poles sit on the unit circle, where "
        "the Kalman filter cannot place them; give the mode its measured damping ratio "
        "(the brassboard's is 0.01)",
    ),
}
_GENERIC = "the plant lies outside what the paper's LQG can be designed for; move the keys back towards the preset"
_STATE = re.compile(r"mostly in state '([a-z_0-9]+)'")


def _flat(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a.b": value}`` of nested tables; an array of tables as ``a.b[0].c``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        where = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out |= _flat(value, where)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):
                out |= _flat(item, f"{where}[{i}]")
        else:
            out[where] = value
    return out


def _number(value: Any) -> float | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if value in ("inf", "-inf"):  # how scenario_to_dict writes an infinity
        return float(value)
    return None


def _same(a: Any, b: Any) -> bool:
    x, y = _number(a), _number(b)
    if x is not None and y is not None:
        return x == y or math.isclose(x, y, rel_tol=1e-12, abs_tol=0.0)
    return bool(a == b)


def _show(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else repr(value)


def changed_keys(scenario: Scenario) -> dict[str, tuple[Any, Any]]:
    """The TOML keys whose value differs from the brassboard preset: ``{key: (value, preset value)}``."""
    preset = _flat(read_toml(preset_path()))
    mine = _flat(scenario_to_dict(scenario))
    return {k: (v, preset[k]) for k, v in mine.items() if k in preset and not _same(v, preset[k])}


def explain_design_error(scenario: Scenario, exc: DesignError) -> ConfigError:
    """The one-line error a user gets for a design with no solution.

    It names the keys that set the state at fault (from the design's diagnosis) and
    that differ from the preset, their values, and what to change.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> import warnings; warnings.simplefilter("ignore")
    >>> s = load_scenario(overrides={"gimbal": {"inertia": 1e12}})
    >>> exc = DesignError("Kalman filter: ... mostly in state 'friction', lies on or outside the unit circle")
    >>> str(explain_design_error(s, exc)).split(":")[0]
    'gimbal.inertia'
    """
    if isinstance(exc, ConfigError):  # a weight out of its valid range (WeightRangeError) names its key
        return _weight_out_of_range(scenario, exc)
    match = _STATE.search(str(exc))
    state = match.group(1) if match else ""
    involved, advice = _CAUSES.get("mode" if state.startswith("mode") else state, ((), _GENERIC))
    changed = changed_keys(scenario)
    named = [k for k in changed if any(re.match(pattern, k) for pattern in involved)] or list(changed)
    values = ", ".join(f"{k} = {_show(changed[k][0])} (preset {_show(changed[k][1])})" for k in named if k in changed)
    what = str(exc).split(":", 1)[0]  # "Kalman filter", "LQR on the rigid body and modes", ...
    return ConfigError(
        f"the paper's LQG cannot be designed for this plant ({what} has no stabilising solution)"
        + (f" with {values}" if values else "")
        + f": {advice}",
        key=", ".join(named) or None,
    )


#: The keys that move a design weight's valid range: the design model's and the other weights
#: (not actuator.saturation, which the design does not see, nor disturbances or run settings).
_RANGE_KEYS = ("gimbal.", "gyro.", "actuator.amplifier_gain", "actuator.torque_constant", "actuator.electrical_pole_hz",
               "sampling.period", "sampling.delay", "estimator.", "regulator.")


def _weight_out_of_range(scenario: Scenario, exc: ConfigError) -> ConfigError:
    """A design weight outside its valid range: as it is when the user set the weight; when the weight is
    the preset's, the keys that moved its range are named, with the weight's message."""
    changed = changed_keys(scenario)
    weights = [k.strip() for k in (exc.key or "").split(",")]
    movers = [k for k in changed if k.startswith(_RANGE_KEYS) and k not in weights]
    if any(k in changed for k in weights) or not movers:
        return exc
    values = ", ".join(f"{k} = {_show(changed[k][0])} (preset {_show(changed[k][1])})" for k in movers)
    return ConfigError(f"with {values}, the preset's design weights leave their valid range for this plant: "
                       f"{exc.key}: {exc.message}; set them for this plant", key=", ".join(movers))


@contextmanager
def design_advice(scenario: Scenario) -> Iterator[None]:
    """Turn a :class:`~gimbalstab.errors.DesignError` raised in the block into :func:`explain_design_error`."""
    try:
        yield
    except DesignError as exc:
        raise explain_design_error(scenario, exc) from None


def designed(scenario: Scenario) -> LQGDesign:
    """The paper's LQG for ``scenario``; a design with no solution is a :func:`explain_design_error`.

    Commands whose library call designs the LQG inside call this first, so that an
    impossible plant is refused before any run starts (the design takes milliseconds).
    """
    with design_advice(scenario):
        return design_scenario(scenario)
