"""Configuration: TOML presets and user files, validated at the boundary into a Scenario."""

from gimbalstab.config.loader import load_scenario, preset_path, scenario_to_dict

__all__ = ["load_scenario", "preset_path", "scenario_to_dict"]
