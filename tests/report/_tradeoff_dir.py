"""A small trade-off directory with its page, written as ``gimbalstab tradeoff`` writes one.

The command at its default grids takes about a minute; these grids take seconds.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from gimbalstab.config.dump import scenario_to_toml
from gimbalstab.errors import ConfigWarning
from gimbalstab.report.tradeoff import write_tradeoff
from gimbalstab.report.tradeoff_html import write_tradeoff_data, write_tradeoff_report
from gimbalstab.tuning import TuningSpec
from gimbalstab.tuning.hinf_space import HinfSearchBox
from gimbalstab.tuning.lqg import LQGTuningSpec
from gimbalstab.tuning.lqg_space import LQGSearchBox
from gimbalstab.tuning.tradeoff import TradeoffSpec, tradeoff
from tests.conftest import quiet_scenario

SPEC = TradeoffSpec(
    delays=(0.0, 0.0025),
    gain_margins_db=(4.0, 8.0),
    lqg=LQGTuningSpec(control_weight_grid=(1e-5, 3e-5, 1e-4), process_noise_grid=(10.0, 50.0), input_noise_grid=(0.0,),
                      duration=1.0),
    pi=TuningSpec(kp_grid=(2.0, 4.0, 6.0), corner_grid_hz=(8.0, 12.0), radius_grid=(0.99,), duration=1.0),
    test_seeds=(101, 102),
    test_duration=1.0,
    refine=False,
    lqg_box=LQGSearchBox(control_weight=(1e-5, 1e-4), process_noise_psd=(10.0, 50.0), input_noise_psd=(0.0, 0.0),
                         mode_weight=(0.0, 0.0)),
    starts=8,
    restarts=2,
    hinf_box=HinfSearchBox(sensitivity_bandwidth_hz=(3.0, 20.0), disturbance_weight=(1.0, 30.0)),
    hinf_starts=8,
)
COMMAND = "gimbalstab tradeoff --gm 4,8 --delays 0,0.0025 --test-seeds 2 --test-duration 1.0 --no-refine"


def make_tradeoff_dir(out: Path) -> Path:
    """Run :data:`SPEC` on the brassboard and write its files and page into ``out``."""
    s = quiet_scenario()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # the tuner re-validates the near-Nyquist scenario
        points = tradeoff(s, SPEC)
    write_tradeoff(points, SPEC, s, out)
    seeds = {"lqg and hinf training": SPEC.lqg.training_seed, "pi-notch training": SPEC.pi.training_seed,
             "test": list(SPEC.test_seeds)}
    write_tradeoff_data(out, command=COMMAND, config_toml=scenario_to_toml(s), seeds=seeds)
    write_tradeoff_report(out)
    return out
