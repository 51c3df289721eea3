"""Small schedules shared by the self-tuning tests (a few designs, not the default sixteen)."""

from __future__ import annotations

import pytest

from gimbalstab.params import Scenario
from gimbalstab.selftune import SelfTuneSpec, design_schedule
from gimbalstab.selftune.schedule import GainSchedule


@pytest.fixture(scope="session")
def narrow_spec() -> SelfTuneSpec:
    """Five designs, 8 Hz apart, around the brassboard's 166 Hz."""
    return SelfTuneSpec(frequency_range_hz=(150.0, 182.0), grid_points=5)


@pytest.fixture(scope="session")
def narrow_schedule(brassboard: Scenario, narrow_spec: SelfTuneSpec) -> GainSchedule:
    return design_schedule(brassboard, narrow_spec)
