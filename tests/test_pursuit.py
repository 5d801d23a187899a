"""Pursuit of the planned path (``planner.tracking: pursuit``, issue 10): the samples along
a polyline; the carrot against a brute-force search (every sample ahead, each segment
checked point by point with an independent gap); the progress that never runs backwards;
and flights: a field with no static obstacle flies the reactive controller's flight, and
the carrot never lies behind a static obstacle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oracle.geometry import min_gap
from quadcbf.planning import Grid
from quadcbf.planning import World
from quadcbf.planning import grid_path
from quadcbf.planning import shortcut
from quadcbf.planning.pursuit import Pursuit
from quadcbf.planning.pursuit import samples_along
from quadcbf.runner import run
from quadcbf.scenarios import validate
from quadcbf.world.obstacles import Disc


def _gap_to_world(world: World, p: np.ndarray) -> float:
    """Independent gap: discs by their formula, the sides by coordinates."""
    y0, y1, z0, z1 = world.arena
    wall = min(p[0] - y0, y1 - p[0], p[1] - z0, z1 - p[1])
    discs = [float(np.hypot(*(p - c))) - s.radius
             for s, c in zip(world.shapes, world.centres, strict=True)]
    return min([wall, *discs])


def _segment_sees(world: World, a: np.ndarray, b: np.ndarray, clearance: float,
                  step: float) -> bool:
    n = max(2, math.ceil(float(np.hypot(*(b - a))) / step) + 1)
    return all(_gap_to_world(world, a + s * (b - a)) >= clearance
               for s in np.linspace(0.0, 1.0, n))


def _disc_world(seed: int) -> World:
    rng = np.random.default_rng(seed)
    n = 6
    return World(tuple(Disc(float(r)) for r in rng.uniform(0.3, 0.6, n)),
                 rng.uniform(1.5, 8.5, size=(n, 2)), (0.0, 10.0, 0.0, 10.0))


def test_samples_along_keep_the_vertices_and_the_spacing() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.3], [1.0, 2.3 + 1e-3]])
    q = samples_along(pts, 0.25)
    for v in pts:  # every vertex is a sample
        assert np.min(np.hypot(*(q - v).T)) < 1e-12
    assert np.array_equal(q[-1], pts[-1]) and np.array_equal(q[0], pts[0])
    steps = np.hypot(*np.diff(q, axis=0).T)
    assert steps.max() <= 0.25 + 1e-12 and steps.min() > 0
    # along the polyline, in order: the arc length of the samples adds up to the length
    assert steps.sum() == pytest.approx(np.hypot(*np.diff(pts, axis=0).T).sum(), abs=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_carrot_is_the_farthest_sample_in_sight_brute_force(seed: int) -> None:
    world = _disc_world(seed)
    clearance, h = 0.35, 0.1
    grid = Grid(world, h, clearance)
    start, goal = np.array([0.6, 0.6]), np.array([9.4, 9.4])
    cost = grid.cost_to_go(goal)
    assert cost is not None
    path = grid_path(grid, cost, start, goal)
    if path is None:
        pytest.skip("no path in this map")
    plan = shortcut(world, path, clearance, h / 3, grid)
    rng = np.random.default_rng(100 + seed)
    sight, step = 0.25, h / 3
    exact, fast = Pursuit(0.25, 8, sight, step), Pursuit(0.25, 8, sight, step)
    exact.follow(plan)
    fast.follow(plan)
    q = exact.samples
    progress = 0
    for k in range(0, len(q), 3):  # a vehicle near the path, moving along it
        p = q[k] + rng.normal(0.0, 0.1, 2)
        carrot = exact.update(p, world, None)
        assert np.array_equal(fast.update(p, world, grid), carrot)  # the grid's bounds agree
        # brute force: progress = nearest of the 8 samples from the last progress on
        ahead = range(progress, min(progress + 8, len(q)))
        progress = min(ahead, key=lambda j: (float(np.hypot(*(q[j] - p))), j))
        seen = [j for j in range(progress, len(q)) if _segment_sees(world, p, q[j], sight, step)]
        expected = q[seen[-1]] if seen else q[min(progress + 1, len(q) - 1)]
        assert np.array_equal(carrot, expected)
        assert exact.progress == progress


def test_progress_never_runs_backwards() -> None:
    # a path that comes back near itself: the vehicle at its start must not jump to its end
    loop = np.array([[1.0, 1.0], [5.0, 1.0], [5.0, 3.0], [1.2, 3.0], [1.2, 1.4]])
    world = World((), np.zeros((0, 2)), (0.0, 10.0, 0.0, 10.0))
    pursuit = Pursuit(0.25, 8, 0.0, 0.05)
    pursuit.follow(loop)
    pursuit.update(np.array([1.0, 1.0]), world, None)
    assert pursuit.progress == 0
    # everything is in sight here, so the carrot is the end; progress stays at the start
    np.testing.assert_array_equal(pursuit.carrot, loop[-1])
    pursuit.update(np.array([1.2, 1.3]), world, None)  # next to the end: still local
    assert pursuit.progress <= 8


def test_bad_planner_options_are_refused_by_name() -> None:
    from quadcbf.errors import QuadcbfError
    from quadcbf.planning import PlannedReference
    from quadcbf.planning import PlannerOptions
    from quadcbf.world import ObstacleField

    for field, bad in (("tracking", "pursiut"), ("conflict_rule", "never"),
                       ("replan_from", "standstill"), ("time_law", "fast")):
        with pytest.raises(QuadcbfError, match=rf"^planner\.{field}: must be one of"):
            PlannedReference(np.array([1.0, 1.0]), np.array([9.0, 9.0]), ObstacleField([]),
                             (0.0, 10.0, 0.0, 10.0), 0.1, 0.05, PlannerOptions(**{field: bad}))
    with pytest.raises(QuadcbfError, match=r"planner\.tracking"):
        validate({**MOVERS_ONLY, "planner": {"kind": "grid_astar", "tracking": "pursiut"}})


def test_the_planners_compiled_loops_are_compiled_on_import() -> None:
    # the planner's timeout is wall-clock: a compilation inside the first replan of a fresh
    # process would count as planning and could turn it into a set-point fallback
    from quadcbf.planning import grid

    for loop in (grid._stamp, grid._grid_sight):
        assert len(loop.signatures) == 1  # compiled when the module was imported


def test_bad_pursuit_settings_are_refused() -> None:
    for args in ((0.0, 8, 0.1, 0.05), (0.25, 0, 0.1, 0.05), (0.25, 8, -1.0, 0.05),
                 (0.25, 8, 0.1, float("nan"))):
        with pytest.raises(ValueError, match="Pursuit"):
            Pursuit(*args)


MOVERS_ONLY = {
    "start": [1.0, 1.0], "goal": [9.0, 9.0], "duration": 20.0, "seed": 4,
    "random_obstacles": {"kind": "dynamic", "count": 8, "radius": [0.3, 0.5],
                         "speed": [0.3, 0.8], "clearance": 0.6},
}


def test_a_field_without_static_obstacles_flies_the_reactive_flight() -> None:
    # the final approach off (its own flights: tests/test_final_approach.py)
    plain_carrot = {"goal_lead": 0.0, "goal_gain": 0.0}
    planned = run(validate({**MOVERS_ONLY, "planner": plain_carrot}), engine="python")
    reactive = run(validate({**MOVERS_ONLY, "planner": {"kind": "none"}}), engine="python")
    assert planned.metrics["planner_kind"] == "grid_astar"
    assert reactive.metrics["planner_kind"] == "none"
    for column in ("y", "z", "phi", "u1", "u2"):
        assert np.array_equal(np.asarray(planned.log[column]), np.asarray(reactive.log[column]))


def test_pursuit_flight_reaches_goal_in_a_dense_field_with_its_carrot_in_sight() -> None:
    s = validate({
        "start": [1.0, 1.0], "goal": [9.0, 9.0], "duration": 30.0, "seed": 2,
        "random_obstacles": {"kind": "dense", "count": 12, "radius": [0.3, 0.5]},
        "controller": {"position": {"cbf": {"alpha": 1.0, "beta": 2.5}}},  # lenient
    })
    r = run(s)
    m = r.metrics
    assert m["outcome"] == "goal_reached" and not m["collision"]
    assert min_gap(r.scenario, r.log) > 0.0  # on the true geometry
    assert m["planner_governor_delay_s"] is None  # pursuit runs no governor
    assert m["path_length_ratio"] < 1.3
    # the log's reference is the carrot: always a sample of the (one) plan before the
    # final approach (within 2 m of the goal: tests/test_final_approach.py)
    assert len(m["planner_plans"]) == 1
    q = samples_along(np.asarray(m["planner_path"]), 0.25)
    ref = np.column_stack([r.log["ref_y"], r.log["ref_z"]])
    p = np.column_stack([r.log["y"], r.log["z"]])
    before = np.hypot(*(p - np.asarray(s.goal)).T) > 2.1
    distance = np.min(np.hypot(*(ref[:, None, :] - q[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert before.sum() > 0.8 * len(before)
    assert distance[before].max() < 1e-3  # (the plan's vertices are stored to 0.1 mm)
    assert np.hypot(*(ref[-1] - np.asarray(s.goal))) < 0.2  # shaped about the goal
    assert len(np.unique(ref[before], axis=0)) > 5  # and it moved along the plan


def test_the_log_holds_the_reference_of_every_kind() -> None:
    setpoint = run(validate({**MOVERS_ONLY, "duration": 2.0, "planner": {"kind": "none"}}))
    assert np.all(setpoint.log["ref_y"] == 9.0) and np.all(setpoint.log["ref_z"] == 9.0)
    line = run(validate({**MOVERS_ONLY, "duration": 2.0, "reference": {"kind": "line"}}))
    ref = np.column_stack([line.log["ref_y"], line.log["ref_z"]])
    from quadcbf.controllers.reference import StraightLine

    law = StraightLine(np.array([1.0, 1.0]), np.array([9.0, 9.0]), 1.0)
    t = np.asarray(line.log["t"])
    position_updates = np.asarray(line.log["position_updated"]) != 0
    expected = np.array([law.state(float(tk))[0] for tk in t[position_updates]])
    np.testing.assert_allclose(ref[position_updates], expected, atol=1e-12)
