"""Every built-in scenario flies to its goal without collision, judged on the true geometry;
the paper's qualitative claims (§III-A, §III-C) are checked on them."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import flown
from oracle.geometry import CHORD_ERROR
from oracle.geometry import min_gap as oracle_gap
from quadcbf.results.metrics import clearances
from quadcbf.runner import geometry_of
from quadcbf.scenarios import builtin_names, load_scenario, resolve

BUILTINS = builtin_names()


def true_min_gap(name: str, *overrides: str) -> float:
    """Minimum vehicle-to-obstacle gap recomputed from the scenario's own motion models
    (not from the log's obstacle columns, nor from the controller's barrier values)."""
    result = flown(name, *overrides)
    return oracle_gap(resolve(load_scenario(name, list(overrides))), result.log)


def test_the_paper_experiments_are_all_built_in() -> None:
    for name in (
        "lenient",
        "strict",
        "tuned",
        "dense6",
        "dense12",
        "crossing",
        "two_movers",
        "dynamic10",
        "dynamic15",
    ):
        assert name in BUILTINS


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_reaches_goal_without_collision(name: str) -> None:
    result = flown(name)
    m = result.metrics
    assert m["outcome"] == "goal_reached", m
    scenario = load_scenario(name)
    gap = true_min_gap(name)
    assert gap > 0.0, f"{name}: the vehicle touched an obstacle (gap {gap:.4f} m)"
    assert m["min_wall_clearance_m"] > 0.0
    assert not m["collision"]
    assert m["final_error_m"] <= scenario.goal_tolerance + 1e-9
    # the metrics' own clearance agrees with the independent recomputation
    # the brute force samples the ellipses' boundaries: exact to within its chord error
    shaped = any(o.shape is not None for o in scenario.obstacles)
    assert m["min_clearance_m"] == pytest.approx(gap, abs=CHORD_ERROR if shaped else 1e-9)
    assert m["position_emergency"] == 0 and m["attitude_emergency"] == 0


@pytest.mark.parametrize("name", ["dense6", "dense12", "dynamic10", "dynamic15"])
def test_fields_are_really_dense_or_dynamic(name: str) -> None:
    scenario = resolve(load_scenario(name))
    n = len(scenario.obstacles)
    assert n == {"dense6": 6, "dense12": 12, "dynamic10": 10, "dynamic15": 15}[name]
    # the obstacles matter: the flight comes within 0.5 m of some obstacle surface
    assert flown(name).metrics["min_clearance_m"] < 0.5


def test_strict_oscillates_more_than_lenient() -> None:
    """Paper §III-A: the strict setting shows more roll and moment oscillation."""
    lenient, strict = flown("lenient").metrics, flown("strict").metrics
    assert strict["roll_rate_rms"] > 1.5 * lenient["roll_rate_rms"]
    assert strict["u2_total_variation"] > lenient["u2_total_variation"]


def test_clearance_ordering_of_strict_and_lenient_follows_hocbf_theory() -> None:
    """Paper §III-A says strict keeps the larger clearance. For a hard high-order CBF the
    opposite holds: ``ḧ + βḣ + αh >= 0`` admits an approach rate ``ḣ >= -λ₁h`` with
    ``λ₁`` a root of ``s² + βs + α``, and the roots of (8, 7) (-1.44, -5.56) are faster than
    those of (1, 2.5) (-0.5, -2): strict lets the vehicle come closer before it deflects.
    We assert what the maths and our flights show, and document the divergence."""
    lenient, strict = flown("lenient").metrics, flown("strict").metrics
    assert lenient["min_clearance_m"] > strict["min_clearance_m"]
    # and strict is the more aggressive flight: it reaches the goal sooner
    assert strict["time_to_goal"] < lenient["time_to_goal"]


def test_time_invariant_cbf_does_worse_on_a_crossing_obstacle() -> None:
    """Paper §III-C: the time-varying CBF anticipates a moving obstacle; the time-invariant
    baseline (same constraint with ȯ = ö = 0) comes closer or hits it."""
    tv = flown("crossing")
    ti = flown("crossing", "controller.position.obstacle_barrier=time_invariant")
    assert tv.metrics["goal_reached"] and not tv.metrics["collision"]
    assert ti.metrics["min_clearance_m"] < tv.metrics["min_clearance_m"] - 0.2
    assert true_min_gap("crossing", "controller.position.obstacle_barrier=time_invariant") < (
        true_min_gap("crossing") - 0.2
    )


def test_nominal_controller_without_barriers_hits_the_obstacles() -> None:
    """The baseline without CBFs flies the straight line into the lenient field."""
    m = flown(
        "tuned",
        "controller.position.obstacle_barrier=none",
        "controller.attitude.obstacle_barrier=false",
    ).metrics
    assert m["collision"] and m["outcome"] == "collision"


def test_metrics_clearance_is_true_geometry() -> None:
    result = flown("two_movers")
    scenario = resolve(load_scenario("two_movers"))
    gaps = clearances(result.log, geometry_of(scenario))
    # barrier values are the controller's view: h = |d|² - (r + r_v + margin)²;
    # recompute the gap from h and compare, which ties the two together independently
    margin = scenario.controller.position.safety_margin
    r_v = scenario.vehicle.collision_radius
    radii = np.array([o.radius for o in scenario.obstacles])
    R = radii + r_v + margin
    dist = np.sqrt(result.log["h_obstacle"] + R[None, :] ** 2)
    np.testing.assert_allclose(dist - radii[None, :] - r_v, gaps, atol=1e-9)
