"""The step log at scale (issue 13): the kernel's per-step clearance equals brute force on
the true geometry, and a log too large for per-obstacle columns keeps none while the metrics
stay exact from the kernel's clearance."""

from __future__ import annotations

import numpy as np

from quadcbf.results import log as log_module
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)


def test_the_logged_clearance_is_the_brute_force_minimum_gap() -> None:
    result = run(load_scenario("ellipses", [REACTIVE]), engine="compiled")
    log = result.log
    from quadcbf.results.metrics import clearances
    from quadcbf.runner import geometry_of

    gaps = clearances(log, geometry_of(result.scenario))
    assert gaps.shape[1] > 0
    np.testing.assert_allclose(log["clearance"], gaps.min(axis=1), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log["clearance_obstacle"], gaps.argmin(axis=1))


def test_a_huge_log_drops_the_obstacle_columns_and_keeps_exact_metrics(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    scenario = load_scenario("dynamic15", [REACTIVE, "duration=2"])
    full = run(scenario, engine="compiled")
    monkeypatch.setattr(log_module, "MAX_OBSTACLE_VALUES", 10)
    small = run(scenario, engine="compiled")
    assert full.log["obs_y"].shape[1] == 15 and small.log["obs_y"].shape[1] == 0
    np.testing.assert_array_equal(small.log["y"], full.log["y"])
    for key in ("min_clearance_m", "min_clearance_obstacle", "min_clearance_time", "collision"):
        assert small.metrics[key] == full.metrics[key], key
