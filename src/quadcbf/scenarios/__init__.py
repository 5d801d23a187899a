"""Scenarios: the validated schema, the built-in presets, seeded random fields, and the
construction of a flight from them."""

from quadcbf.scenarios.build import Setup, build
from quadcbf.scenarios.generators import generate, resolve
from quadcbf.scenarios.loader import builtin_names, load_scenario, validate
from quadcbf.scenarios.schema import ObstacleSpec, RandomField, Scenario

__all__ = [
    "ObstacleSpec",
    "RandomField",
    "Scenario",
    "Setup",
    "build",
    "builtin_names",
    "generate",
    "load_scenario",
    "resolve",
    "validate",
]
