"""Registers the shared scenario, model and design fixtures (see tests/_fixtures.py)."""

from tests._fixtures import design, model, scenario  # noqa: F401
