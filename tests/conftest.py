"""Shared fixtures: built-in flights are flown once per test session and reused."""

from __future__ import annotations

import os
from functools import cache

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

from quadcbf.runner import RunResult
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario


@cache
def flown(name: str, *overrides: str) -> RunResult:
    """The flight of a built-in scenario with overrides, cached for the session."""
    return run(load_scenario(name, list(overrides)))
