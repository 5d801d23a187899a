"""Scenarios: the validated schema, the built-in presets, seeded random fields, and the
construction of a flight from them."""

from quadcbf.scenarios.build import Setup
from quadcbf.scenarios.build import build
from quadcbf.scenarios.generators import generate
from quadcbf.scenarios.generators import resolve
from quadcbf.scenarios.loader import builtin_names
from quadcbf.scenarios.loader import load_scenario
from quadcbf.scenarios.loader import validate
from quadcbf.scenarios.schema import ObstacleSpec
from quadcbf.scenarios.schema import RandomField
from quadcbf.scenarios.schema import Scenario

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
