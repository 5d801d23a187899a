"""Rotated-ellipse obstacles end to end: the built-in ``ellipses`` scenario (static and
moving ellipses) flown in both engines, judged on the true ellipse geometry by brute force,
and the counterfactual that shows what the exact barrier buys over a bounding disc."""

from __future__ import annotations

import numpy as np
import pytest

from oracle.geometry import CHORD_ERROR
from oracle.geometry import min_gap
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios import validate

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)


@pytest.fixture(scope="module")
def flights() -> dict[str, object]:
    scenario = load_scenario("ellipses", [REACTIVE])
    return {engine: run(scenario, engine=engine) for engine in ("python", "compiled")}


def test_the_scenario_has_static_and_moving_ellipses() -> None:
    scenario = load_scenario("ellipses", [REACTIVE])
    kinds = {(o.shape.kind if o.shape else "disc", o.motion is None) for o in scenario.obstacles}
    assert ("ellipse", True) in kinds and ("ellipse", False) in kinds


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_ellipses_flown_collision_free_on_the_true_geometry(flights: dict, engine: str) -> None:
    result = flights[engine]
    assert result.engine == engine
    assert result.metrics["outcome"] == "goal_reached"
    gap = min_gap(resolve(load_scenario("ellipses", [REACTIVE])), result.log)
    assert gap > 0.0
    # the metrics measure the same true geometry (exact foot points; the brute force
    # overestimates by at most its chord error)
    assert gap - CHORD_ERROR <= result.metrics["min_clearance_m"] <= gap + 1e-12
    assert result.metrics["position_relaxed"] == 0 and result.metrics["position_emergency"] == 0


def test_both_engines_fly_the_same_ellipse_flight(flights: dict) -> None:
    a, b = flights["python"].log, flights["compiled"].log
    for name in ("y", "z", "phi", "u1", "u2", "h_obstacle", "obs_y", "obs_z"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_the_exact_barrier_is_tighter_than_bounding_discs() -> None:
    """Counterfactual: every ellipse replaced by its bounding disc (what a disc-only toolkit
    would fly). Judged on the true ellipses, that flight keeps far more room from the long
    'bar' than safety needs, and its path is longer and slower."""
    from quadcbf.results.metrics import clearances
    from quadcbf.runner import geometry_of

    exact = run(load_scenario("ellipses", [REACTIVE]), engine="compiled")
    data = load_scenario("ellipses", [REACTIVE]).model_dump(mode="json")
    for ob in data["obstacles"]:
        ob["radius"] = max(ob["shape"]["semi_axes"])
        del ob["shape"]
    disc = run(validate(data), engine="compiled")
    assert disc.metrics["outcome"] == "goal_reached"
    truth = geometry_of(resolve(load_scenario("ellipses", [REACTIVE])))
    bar_exact = clearances(exact.log, truth)[:, 0].min()
    bar_disc = clearances(disc.log, truth)[:, 0].min()
    assert 0.0 < bar_exact < bar_disc - 0.2
    assert disc.metrics["path_length_m"] > exact.metrics["path_length_m"] + 0.5
    assert disc.metrics["time_to_goal"] > exact.metrics["time_to_goal"] + 0.5
