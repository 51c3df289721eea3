"""An input outage: ``input_fault_limit`` rejected samples in a row send the output to the safe
value, and the next accepted sample restarts from x_c = 0 (docs/faults.md, "Input outages").

The oracle is a one-state integrator written out by hand: x <- x + 0.01 z, u = x + 2 z.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.controllers import FAULT_INPUT, FaultPolicy, FixedGainController
from gimbalstab.controllers.fixed_gain import FAULT_OUTAGE
from gimbalstab.design import FixedGainForm
from gimbalstab.errors import ConfigError

FORM = FixedGainForm(A_c=np.eye(1), B_c=np.array([[0.01, 0.0]]), C_c=np.ones(1), D_c=np.array([2.0, 0.0]),
                     E_c=np.zeros(1), saturation=10.0, period=0.0025)


def steps(ctrl: FixedGainController, zs: list[float]) -> list[float]:
    return [ctrl.step(z, 0.0) for z in zs]


def test_a_short_run_of_rejections_holds_the_output_and_the_state() -> None:
    ctrl = FixedGainController(FORM, faults=FaultPolicy(input_fault_limit=3, safe_output=-0.5))
    u = steps(ctrl, [1.0, 1.0, np.nan, 20.0, 1.0])
    # x: 0 -> 0.01 -> 0.02, held over the two rejections, -> 0.03
    assert u == pytest.approx([2.0, 2.01, 2.01, 2.01, 2.02], abs=1e-15)
    assert ctrl.fault == FAULT_INPUT and ctrl.n_outages == 0 and ctrl.outage == 0


def test_the_limit_gives_the_safe_output_and_the_next_good_sample_restarts() -> None:
    ctrl = FixedGainController(FORM, faults=FaultPolicy(input_fault_limit=3, safe_output=-0.5))
    u = steps(ctrl, [1.0, 1.0, np.nan, np.nan, np.nan, np.nan, 1.0, 1.0])
    # held twice, then safe from the 3rd rejection on; then x restarts from 0: u = 2 z, then 0.01 + 2 z
    assert u == pytest.approx([2.0, 2.01, 2.01, 2.01, -0.5, -0.5, 2.0, 2.01], abs=1e-15)
    assert ctrl.fault == FAULT_INPUT | FAULT_OUTAGE and ctrl.n_outages == 1 and ctrl.n_faults == 4
    assert ctrl.outage == 0


def test_the_outage_count_saturates_and_survives_reset() -> None:
    ctrl = FixedGainController(FORM, faults=FaultPolicy(input_fault_limit=2))
    steps(ctrl, [1.0] + [np.inf] * 1000)
    assert ctrl.outage == 2 and ctrl.n_outages == 1 and ctrl.n_faults == 1000
    ctrl.reset()
    assert ctrl.outage == 0 and ctrl.fault == 0 and ctrl.n_outages == 1
    assert steps(ctrl, [1.0]) == [2.0]


@pytest.mark.parametrize("bad", [0, -1, 65536, 2.5, True, "4"])
def test_a_bad_limit_names_its_key(bad: object) -> None:
    with pytest.raises(ConfigError, match=r"^input_fault_limit: must be an integer number of samples from 1 to 65535"):
        FaultPolicy(input_fault_limit=bad)  # type: ignore[arg-type]
