"""The pursuit's final approach (``planner.goal_gain``, ``goal_lead``, ``goal_approach``,
issue 10): the set-point handed to the CLF against its formula, computed here from the
states the planner was shown; the carrot untouched away from the goal or with the goal out
of sight; and flights: identical to the plain carrot's until the vehicle first comes within
``goal_approach`` of the goal, and a lenient dense field that the plain carrot's
min-norm coasting overshoots (still 0.09 m out at 30 s) reaches the goal with it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from quadcbf.errors import QuadcbfError
from quadcbf.planning.planner import PlannedReference
from quadcbf.planning.planner import PlannerOptions
from quadcbf.planning.pursuit import final_approach
from quadcbf.runner import run
from quadcbf.scenarios import validate
from quadcbf.world import Obstacle
from quadcbf.world import ObstacleField
from quadcbf.world import Static
from quadcbf.world.obstacles import Disc

GOAL = np.array([9.0, 9.0])


def _reference(obstacles: list[Obstacle], **options: float) -> PlannedReference:
    return PlannedReference(np.array([1.0, 1.0]), GOAL, ObstacleField(obstacles),
                            (0.0, 10.0, 0.0, 10.0), 0.1, 0.05, PlannerOptions(**options))


def _walk(ref: PlannedReference, points: np.ndarray, speed: float
          ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Show the planner a point flying through ``points`` at ``speed`` (20 Hz); return
    ``(position, velocity, carrot, set_point)`` at each update."""
    out = []
    t = 0.0
    for a, b in itertools.pairwise(points):
        direction = (b - a) / np.linalg.norm(b - a)
        for s in np.arange(0.0, float(np.linalg.norm(b - a)), 0.05 * speed):
            p, v = a + s * direction, speed * direction
            ref.observe(t, np.array([p[0], v[0], p[1], v[1], 0.0, 0.0]))
            set_point = ref.state(t)[0]
            assert ref.pursuit is not None
            out.append((p, v, ref.pursuit.carrot.copy(), set_point))
            t += 0.05
    return out


def test_set_point_is_the_shaped_goal_only_on_the_final_approach() -> None:
    gain, lead, radius = 0.7, 1.3, 1.6
    ref = _reference([], goal_gain=gain, goal_lead=lead, goal_approach=radius)
    seen = _walk(ref, np.array([[1.0, 1.0], [9.0, 9.0]]), 0.6)
    inside = 0
    for p, v, carrot, set_point in seen:
        np.testing.assert_array_equal(carrot, GOAL)  # an empty field: the goal in sight
        if np.hypot(*(GOAL - p)) <= radius:
            inside += 1
            np.testing.assert_allclose(set_point, GOAL + gain * (GOAL - p) - lead * v,
                                       rtol=0, atol=1e-12)
        else:
            np.testing.assert_array_equal(set_point, GOAL)
    assert 20 < inside < len(seen) - 100


def test_a_hidden_goal_keeps_the_carrot_however_close() -> None:
    # a disc just short of the goal: the carrot is a plan sample until the goal is in sight
    ref = _reference([Obstacle(Disc(0.4), Static(np.array([8.2, 8.2])))])
    assert ref.plan is None
    ref.state(0.0)
    assert ref.plan is not None
    seen = _walk(ref, ref.plan.points, 0.5)
    hidden = [(p, c, s) for p, _, c, s in seen
              if not np.array_equal(c, GOAL) and np.hypot(*(GOAL - p)) <= 2.0]
    assert hidden  # close to the goal with the goal still out of sight
    for _, carrot, set_point in hidden:
        np.testing.assert_array_equal(set_point, carrot)
    shaped = [(p, s) for p, _, c, s in seen if np.array_equal(c, GOAL)
              and np.hypot(*(GOAL - p)) <= 2.0]
    assert shaped and all(not np.array_equal(s, GOAL) for _, s in shaped)


def test_zero_gain_and_lead_give_the_carrot_bit_for_bit() -> None:
    carrot = GOAL.copy()
    for p, v in (([8.5, 8.9], [0.3, 0.1]), ([9.0, 9.0], [0.0, 0.0])):
        out = final_approach(carrot, GOAL, np.array(p), np.array(v), 0.0, 0.0, 2.0)
        np.testing.assert_array_equal(out, GOAL)
    # at rest at the goal the shaped set-point is the goal: the goal stays the rest point
    np.testing.assert_array_equal(
        final_approach(carrot, GOAL, GOAL.copy(), np.zeros(2), 1.0, 1.5, 2.0), GOAL)


@pytest.mark.parametrize("name", ["goal_lead", "goal_gain", "goal_approach"])
def test_bad_final_approach_settings_are_refused_by_name(name: str) -> None:
    with pytest.raises(QuadcbfError, match=f"planner.{name}"):
        _reference([], **{name: float("nan")})
    with pytest.raises(ValueError, match=name):
        validate({"planner": {name: -1.0}})


OPEN = {"start": [1.0, 1.0], "goal": [6.0, 5.0], "duration": 15.0}


def test_flight_is_the_plain_carrots_until_the_final_approach() -> None:
    shaped = run(validate(OPEN), engine="python")
    plain = run(validate({**OPEN, "planner": {"goal_lead": 0.0, "goal_gain": 0.0}}),
                engine="python")
    y, z = np.asarray(plain.log["y"]), np.asarray(plain.log["z"])
    first_inside = int(np.argmax(np.hypot(y - 6.0, z - 5.0) <= 2.0))
    assert first_inside > 100
    for column in ("y", "z", "phi", "u1", "u2"):
        a, b = np.asarray(shaped.log[column]), np.asarray(plain.log[column])
        np.testing.assert_array_equal(a[:first_inside], b[:first_inside])
        assert not np.array_equal(a, b)  # and the final approach changed the rest
    assert shaped.metrics["outcome"] == plain.metrics["outcome"] == "goal_reached"


LENIENT_DENSE = {
    "start": [1.0, 1.0], "goal": [9.0, 9.0], "duration": 30.0, "seed": 105,
    "random_obstacles": {"kind": "dense", "count": 12, "radius": [0.3, 0.5]},
    "controller": {"position": {"cbf": {"alpha": 1.0, "beta": 2.5}}},
}


def test_final_approach_saves_a_lenient_flight_that_coasts_past_the_goal() -> None:
    plain = run(validate({**LENIENT_DENSE, "planner": {"goal_lead": 0.0, "goal_gain": 0.0}}))
    shaped = run(validate(LENIENT_DENSE))
    assert plain.metrics["outcome"] == "time_limit"  # the counterfactual: it overshoots
    y, z = np.asarray(plain.log["y"]), np.asarray(plain.log["z"])
    assert max(y.max(), z.max()) > 9.1  # past the goal, then creeping back
    assert shaped.metrics["outcome"] == "goal_reached" and not shaped.metrics["collision"]
