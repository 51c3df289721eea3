"""Configuration: TOML presets and user files, validated at the boundary into a Scenario."""

from gimbalstab.config.loader import load_faults, load_scenario, preset_path, scenario_to_dict
from gimbalstab.config.sweep_spec import load_sweep_spec

__all__ = ["load_faults", "load_scenario", "load_sweep_spec", "preset_path", "scenario_to_dict"]
