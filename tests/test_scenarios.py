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
from quadcbf.scenarios import builtin_names
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve

BUILTINS = builtin_names()
REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)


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
    lenient, strict = flown("lenient", REACTIVE).metrics, flown("strict", REACTIVE).metrics
    assert strict["roll_rate_rms"] > 1.5 * lenient["roll_rate_rms"]
    assert strict["u2_total_variation"] > lenient["u2_total_variation"]


def test_clearance_ordering_of_strict_and_lenient_follows_hocbf_theory() -> None:
    """Paper §III-A says strict keeps the larger clearance. For a hard high-order CBF the
    opposite holds: ``ḧ + βḣ + αh >= 0`` admits an approach rate ``ḣ >= -λ₁h`` with
    ``λ₁`` a root of ``s² + βs + α``, and the roots of (8, 7) (-1.44, -5.56) are faster than
    those of (1, 2.5) (-0.5, -2): strict lets the vehicle come closer before it deflects.
    We assert what the maths and our flights show, and document the divergence."""
    lenient, strict = flown("lenient", REACTIVE).metrics, flown("strict", REACTIVE).metrics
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
        REACTIVE,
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


# ----------------------------------------------------------------------------------------
# the scenario schema's ellipse obstacles
# (imported here, not at the top: this section is self-contained)

from quadcbf.errors import QuadcbfError  # noqa: E402
from quadcbf.scenarios import Scenario  # noqa: E402
from quadcbf.scenarios import validate  # noqa: E402


def _scenario(*obstacles: dict[str, object], **extra: object) -> Scenario:
    return validate({"start": [1.0, 1.0], "goal": [9.0, 9.0], "obstacles": list(obstacles),
                     **extra})


def _refusal(*obstacles: dict[str, object], **extra: object) -> str:
    with pytest.raises(QuadcbfError) as info:
        _scenario(*obstacles, **extra)
    return str(info.value)


ELLIPSE = {"kind": "ellipse", "semi_axes": [2.0, 0.3], "angle": 0.0}


def test_ellipse_obstacles_are_accepted_and_built() -> None:
    from quadcbf.kernels.layout import Obstacle as Col
    from quadcbf.kernels.layout import Shape
    from quadcbf.scenarios.builder import make_obstacles
    from quadcbf.world.obstacles import Disc
    from quadcbf.world.obstacles import Ellipse

    sc = _scenario(
        {"shape": {"kind": "ellipse", "semi_axes": [1.5, 0.4], "angle": 0.7}, "position": [5, 5]},
        {"shape": {"kind": "ellipse", "semi_axes": [0.3, 0.9]},
         "motion": {"kind": "constant_velocity", "position": [3, 7], "velocity": [0.5, 0]}},
        {"shape": {"kind": "disc", "radius": 0.6}, "position": [7, 3]},
        {"radius": 0.4, "position": [2, 5]},
    )
    assert [o.geometry() for o in sc.obstacles] == [
        Ellipse((1.5, 0.4), 0.7), Ellipse((0.3, 0.9), 0.0), Disc(0.6), Disc(0.4)
    ]
    assert [o.bounding_radius for o in sc.obstacles] == [1.5, 0.9, 0.6, 0.4]
    table = make_obstacles(sc).at(0.0).table
    np.testing.assert_array_equal(table[:, Col.SHAPE],
                                  [Shape.ELLIPSE, Shape.ELLIPSE, Shape.DISC, Shape.DISC])
    np.testing.assert_array_equal(table[:, Col.SIZE_A], [1.5, 0.3, 0.6, 0.4])
    np.testing.assert_array_equal(table[:2, Col.SIZE_B], [0.4, 0.9])
    np.testing.assert_array_equal(table[:2, Col.ANGLE], [0.7, 0.0])
    np.testing.assert_array_equal(table[:, Col.BOUND], [1.5, 0.9, 0.6, 0.4])
    np.testing.assert_array_equal(
        table[:, [Col.CENTRE_Y, Col.CENTRE_Z]], [[5, 5], [3, 7], [7, 3], [2, 5]]
    )


def test_an_obstacle_takes_exactly_one_of_radius_and_shape() -> None:
    message = "obstacles.0: give exactly one of 'radius' (a disc) or 'shape'"
    both = _refusal({"radius": 0.5, "shape": ELLIPSE, "position": [5, 5]})
    neither = _refusal({"position": [5, 5]})
    assert both == neither == message
    # a disc shape and a radius together is refused the same way
    assert _refusal({"radius": 0.5, "shape": {"kind": "disc", "radius": 0.5},
                     "position": [5, 5]}) == message


@pytest.mark.parametrize("axes", [[0.0, 0.5], [1.0, 0.0], [-1.0, 0.5], [1.0, -0.2]])
def test_non_positive_semi_axes_are_refused(axes: list[float]) -> None:
    text = _refusal({"shape": {"kind": "ellipse", "semi_axes": axes}, "position": [5, 5]})
    bad = 0 if axes[0] <= 0 else 1
    assert text.startswith(f"obstacles.0.shape.ellipse.semi_axes.{bad}:"), text
    assert "greater than 0" in text and "\n" not in text


def test_start_or_goal_inside_an_ellipse_is_refused_on_its_true_shape() -> None:
    # a flat ellipse along y centred at the start's height: its bounding disc (radius 2 m)
    # holds points well off its surface, which must be accepted
    flat = {"shape": ELLIPSE}
    text = _refusal({**flat, "position": [2.0, 1.2]})
    assert text.startswith("start: (1, 1) is inside obstacle 0"), text
    # 0.6 m above the ellipse's top (0.3 m), inside its bounding disc: accepted
    ok = _scenario({**flat, "position": [1.0, 1.9]})
    assert np.hypot(1.0 - 1.0, 1.0 - 1.9) < ok.obstacles[0].bounding_radius
    # the vehicle's own disc counts: 0.05 m off the surface with a 0.1 m vehicle is inside
    assert _refusal({**flat, "position": [1.0, 1.0 + 0.3 + 0.05]}).startswith("start:")
    # and so does the barriers' 0.05 m safety margin beyond it
    assert "safety margin" in _refusal({**flat, "position": [1.0, 1.0 + 0.3 + 0.13]})
    assert _scenario({**flat, "position": [1.0, 1.0 + 0.3 + 0.2]}).obstacles
    # turned by 90°: the long axis is along z
    turned = {"shape": {**ELLIPSE, "angle": np.pi / 2}}
    assert _refusal({**turned, "position": [1.0, 2.5]}).startswith("start:")
    assert _scenario({**turned, "position": [2.0, 2.5]}).obstacles  # 1 m to the side
    # the goal too, and a moving ellipse is judged where it is at t = 0
    assert _refusal({**flat, "position": [8.0, 9.0]}).startswith("goal: (9, 9) is inside")
    moving = {**flat, "motion": {"kind": "constant_velocity", "position": [2.5, 1.0],
                                 "velocity": [1.0, 0.0], "t0": 1.0}}  # at (1.5, 1) at t = 0
    assert _refusal(moving).startswith("start:")
    away = {**flat, "motion": {"kind": "constant_velocity", "position": [2.5, 1.0],
                               "velocity": [1.0, 0.0], "t0": -3.0}}  # at (5.5, 1) at t = 0
    assert _scenario(away).obstacles
