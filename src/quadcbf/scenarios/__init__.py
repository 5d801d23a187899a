"""Scenarios: the validated schema, the built-in presets, seeded random fields, and the
construction of a flight from them.

The names below are imported on first use (:mod:`quadcbf._lazy`): reading and validating a
scenario (:mod:`.loader`, :mod:`.schema`) does not import the flight's construction
(:mod:`.builder`: the controllers, the planner, their compiled kernels and scipy)."""

from typing import TYPE_CHECKING

from quadcbf._lazy import lazy_exports

if TYPE_CHECKING:
    from quadcbf.scenarios.builder import Setup
    from quadcbf.scenarios.builder import build
    from quadcbf.scenarios.generators import generate
    from quadcbf.scenarios.generators import resolve
    from quadcbf.scenarios.loader import builtin_names
    from quadcbf.scenarios.loader import load_scenario
    from quadcbf.scenarios.loader import validate
    from quadcbf.scenarios.schema import ObstacleSpec
    from quadcbf.scenarios.schema import RandomField
    from quadcbf.scenarios.schema import Scenario

__getattr__, __dir__ = lazy_exports(__name__, {
    "ObstacleSpec": "quadcbf.scenarios.schema",
    "RandomField": "quadcbf.scenarios.schema",
    "Scenario": "quadcbf.scenarios.schema",
    "Setup": "quadcbf.scenarios.builder",
    "build": "quadcbf.scenarios.builder",
    "builtin_names": "quadcbf.scenarios.loader",
    "generate": "quadcbf.scenarios.generators",
    "load_scenario": "quadcbf.scenarios.loader",
    "resolve": "quadcbf.scenarios.generators",
    "validate": "quadcbf.scenarios.loader",
})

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
