"""The planning layer (issue 10): the grid search against a brute-force Dijkstra over all
cells, shortcut paths against a dense independent collision check, the time laws'
continuity by finite differences, and flights with the planner (goal, no collision,
fallback counted)."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from oracle.geometry import boundary
from oracle.geometry import min_gap
from quadcbf.errors import QuadcbfError
from quadcbf.planning import Blend
from quadcbf.planning import Grid
from quadcbf.planning import Hold
from quadcbf.planning import Polyline
from quadcbf.planning import SmoothPath
from quadcbf.planning import World
from quadcbf.planning import grid_path
from quadcbf.planning import path_length
from quadcbf.planning import shortcut
from quadcbf.planning.planner import PlannedReference
from quadcbf.planning.planner import PlannerOptions
from quadcbf.planning.planner import shortest_static_path
from quadcbf.runner import run
from quadcbf.scenarios import validate
from quadcbf.world import Obstacle
from quadcbf.world import ObstacleField
from quadcbf.world import Static
from quadcbf.world.obstacles import Disc
from quadcbf.world.obstacles import Ellipse


def _gap(shape: Disc | Ellipse, centre: np.ndarray, p: np.ndarray) -> float:
    """Independent gap: disc by its formula; ellipse by its densely sampled boundary and an
    inside test."""
    if isinstance(shape, Disc):
        return float(np.linalg.norm(p - centre) - shape.radius)
    pts = boundary(shape) + centre
    d = float(np.min(np.linalg.norm(pts - p, axis=1)))
    c, s = math.cos(shape.angle), math.sin(shape.angle)
    q = np.array([[c, s], [-s, c]]) @ (p - centre)
    inside = (q[0] / shape.semi_axes[0]) ** 2 + (q[1] / shape.semi_axes[1]) ** 2 <= 1.0
    return -d if inside else d


def _free(world: World, p: np.ndarray, clearance: float) -> bool:
    y0, y1, z0, z1 = world.arena
    wall = min(p[0] - y0, y1 - p[0], p[1] - z0, z1 - p[1])
    obs = min((_gap(s, c, p) for s, c in zip(world.shapes, world.centres, strict=True)),
              default=np.inf)
    return min(wall, obs) >= clearance


def _brute_dijkstra(free: np.ndarray, goal: tuple[int, int], h: float) -> np.ndarray:
    """Textbook Dijkstra over every cell, 8 moves, no corner cutting."""
    nz, ny = free.shape
    dist = np.full((nz, ny), np.inf)
    dist[goal] = 0.0
    heap = [(0.0, goal)]
    while heap:
        d, (i, j) = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di, dj) == (0, 0) or not (0 <= a < nz and 0 <= b < ny) or not free[a, b]:
                    continue
                if di and dj and not (free[i + di, j] and free[i, j + dj]):
                    continue
                nd = d + h * math.hypot(di, dj)
                if nd < dist[a, b]:
                    dist[a, b] = nd
                    heapq.heappush(heap, (nd, (a, b)))
    return dist


def _random_world(seed: int) -> World:
    rng = np.random.default_rng(seed)
    shapes: list[Disc | Ellipse] = []
    for k in range(4):
        if k % 2:
            shapes.append(Ellipse((rng.uniform(0.3, 0.9), rng.uniform(0.15, 0.4)),
                                  rng.uniform(0, math.pi)))
        else:
            shapes.append(Disc(rng.uniform(0.2, 0.6)))
    return World(tuple(shapes), rng.uniform(0.5, 4.5, size=(4, 2)), (0.0, 5.0, 0.0, 4.0))


@pytest.mark.parametrize("seed", range(6))
def test_grid_search_matches_brute_force_dijkstra(seed: int) -> None:
    world = _random_world(seed)
    h, clearance = 0.25, 0.15
    grid = Grid(world, h, clearance)
    free = np.array([_free(world, p, clearance) for p in grid.centres]).reshape(grid.nz, grid.ny)
    # the free cells agree with the independent geometry (away from a sampling sliver)
    slack = np.abs(grid.gap - clearance) > 1e-3
    assert np.array_equal(grid.free[slack], free[slack])
    goal = np.array([4.6, 3.6])
    field = grid.cost_to_go(goal)
    assert field is not None
    gi, gj = grid.index(goal)
    if not grid.free[gi, gj]:
        pytest.skip("goal cell blocked in this map")
    expected = _brute_dijkstra(grid.free, (gi, gj), h)
    np.testing.assert_allclose(field[0].reshape(grid.nz, grid.ny), expected, rtol=1e-12)
    # the extracted path is a chain of legal moves of exactly the optimal cost
    start = np.array([0.4, 0.4])
    path = grid_path(grid, field, start, goal)
    si, sj = grid.index(start)
    if not np.isfinite(expected[si, sj]):
        assert path is None
        return
    assert path is not None
    cells = path[1:-1]
    assert path_length(cells) == pytest.approx(expected[si, sj], abs=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_shortcut_path_is_free_and_not_longer(seed: int) -> None:
    world = _random_world(seed)
    clearance, h = 0.15, 0.1
    grid = Grid(world, h, clearance)
    start, goal = np.array([0.4, 0.4]), np.array([4.6, 3.6])
    field = grid.cost_to_go(goal)
    assert field is not None
    path = grid_path(grid, field, start, goal)
    if path is None:
        pytest.skip("no path in this map")
    short = shortcut(world, path, clearance, h / 3)
    assert np.array_equal(short[0], start) and np.array_equal(short[-1], goal)
    assert path_length(short) <= path_length(path) + 1e-9
    # every interior leg keeps the clearance, by the independent geometry, densely sampled
    # (the sampled check may miss a dip of at most the chord sagitta between samples)
    for a, b in itertools.pairwise(short):
        for s in np.linspace(0.0, 1.0, 60):
            assert _free(world, a + s * (b - a), clearance - 2e-3)


def test_shortest_path_around_one_disc_matches_tangent_construction() -> None:
    # the exact shortest path around a disc: two tangent segments and an arc
    r, c = 1.0, np.array([5.0, 5.0])
    start, goal = np.array([1.0, 5.0]), np.array([9.0, 5.0])
    d = 4.0
    exact = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
    path = shortest_static_path((Disc(r),), c[None], (0.0, 10.0, 0.0, 10.0), start, goal, 0.0)
    assert path is not None
    assert exact <= path_length(path) + 1e-6 <= exact * 1.01


def _finite_difference_check(ref: object, times: np.ndarray) -> None:
    dt = 1e-5
    for t in times:
        p0, v0, a0 = ref.state(t - dt)  # type: ignore[attr-defined]
        p1, v1, a1 = ref.state(t + dt)  # type: ignore[attr-defined]
        _, v, a = ref.state(t)  # type: ignore[attr-defined]
        np.testing.assert_allclose((p1 - p0) / (2 * dt), v, atol=1e-6)
        np.testing.assert_allclose((v1 - v0) / (2 * dt), a, atol=1e-4)
        # continuity: no jump of p, v, a over 2 dt
        assert np.linalg.norm(p1 - p0) < 1e-3 and np.linalg.norm(v1 - v0) < 1e-3
        assert np.linalg.norm(a1 - a0) < 1e-2


def test_polyline_and_blend_are_continuous() -> None:
    line = Polyline(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 3.0], [4.0, 4.0]]), 0.5, 1.0, 1.0)
    times = np.concatenate([line.starts, np.linspace(0.3, line.t_end + 1, 37)])
    _finite_difference_check(line, times)
    assert np.allclose(line.state(line.t_end + 5)[0], [4.0, 4.0])
    other = Polyline(np.array([[0.5, 0.5], [5.0, 0.0]]), 2.0, 1.0, 1.0)
    blend = Blend(line, other, 2.0, 0.7)
    _finite_difference_check(blend, np.linspace(1.9, 2.8, 31))
    assert np.allclose(blend.state(3.0)[0], other.state(3.0)[0])
    _finite_difference_check(Blend(Hold(np.zeros(2)), line, 0.0, 1.0), np.linspace(0, 2, 11))


WALL = {  # a wall of discs across the arena with one gap near the top
    "name": "wall_gap",
    "start": [1.0, 5.0],
    "goal": [9.0, 5.0],
    "duration": 30.0,
    "obstacles": [{"radius": 0.45, "position": [5.0, z]} for z in
                  (0.4, 1.2, 2.0, 2.8, 3.6, 4.4, 5.2, 6.0, 6.8, 7.6)],
}


def test_wall_with_one_gap_planner_reaches_goal_without_collision() -> None:
    reactive = run(validate({**WALL, "planner": {"kind": "none"}}))
    planned = run(validate({**WALL, "planner": {"kind": "grid_astar"}}))
    m = planned.metrics
    assert planned.engine == "python" and reactive.engine == "compiled"
    assert m["outcome"] == "goal_reached" and not m["collision"]
    assert min_gap(planned.scenario, planned.log) > 0.0
    assert m["planner_replans"] >= 1 and m["planner_failures"] == 0
    assert reactive.metrics["outcome"] != "goal_reached"  # the reactive controller stalls
    assert m["path_length_ratio"] < 1.15


def test_no_path_falls_back_to_setpoint_and_is_counted() -> None:
    ring = [{"radius": 0.3, "position": [7.0 + 1.0 * math.cos(a), 7.0 + 1.0 * math.sin(a)]}
            for a in np.linspace(0, 2 * math.pi, 13)[:-1]]
    s = validate({"goal": [7.0, 7.0], "duration": 3.0, "obstacles": ring,
                  "planner": {"kind": "grid_astar"}})
    field = ObstacleField([Obstacle(Disc(0.3), Static(np.array(o["position"]))) for o in ring])
    ref = PlannedReference(np.array(s.start), np.array(s.goal), field,
                           (0.0, 10.0, 0.0, 10.0), 0.1, 0.05, PlannerOptions())
    p, v, a = ref.state(0.0)
    assert ref.stats.failures == 1 and ref.stats.replans == 0
    p, v, a = ref.state(5.0)
    assert np.allclose(p, s.goal) and not v.any() and not a.any()
    m = run(s).metrics
    assert m["planner_failures"] >= 1 and not m["collision"]


def test_default_plans_where_the_world_is_known_and_none_is_the_reactive_controller() -> None:
    s = validate(WALL)
    assert s.planner.kind == "auto" and s.planner_kind == "grid_astar"
    assert s.planner.governor  # the governor is on by default
    short = run(validate({**WALL, "duration": 1.0}))
    assert short.engine == "python" and short.metrics["planner_kind"] == "grid_astar"
    assert short.scenario.planner.kind == "grid_astar"  # resolved in the run's record
    reactive = run(validate({**WALL, "duration": 1.0, "planner": {"kind": "none"}}))
    assert reactive.engine == "compiled" and reactive.metrics["planner_replans"] is None
    # auto flies no planner where it would read what the controller cannot see, or
    # where the user asked for a reference of their own
    for extra in ({"sensing": {"position_noise_m": 0.01}}, {"plant": {"mass_error": 0.1}},
                  {"reference": {"kind": "line"}},
                  {"random_obstacles": {"kind": "sparse", "count": 101, "radius": [0.05, 0.1]}}):
        assert validate({**WALL, **extra}).planner_kind == "none", extra
    many = {"random_obstacles": {"kind": "sparse", "count": 90, "radius": [0.05, 0.1]}}
    assert validate({**WALL, **many}).planner_kind == "grid_astar"  # 100 obstacles in all
    with pytest.raises(QuadcbfError, match=r"reference\.kind"):
        validate({**WALL, "reference": {"kind": "line"}, "planner": {"kind": "grid_astar"}})


CROSSED = {  # one mover sweeping across the start-goal line, one static disc before it
    "start": [1.0, 5.0], "goal": [9.0, 5.0], "duration": 30.0,
    "obstacles": [
        {"radius": 0.5, "motion": {"kind": "sinusoid", "center": [5.0, 5.0],
                                   "amplitude": [0.0, 3.0], "omega": [0.0, 0.6]}},
        {"radius": 0.5, "position": [3.0, 5.0]},
    ],
}


@pytest.mark.parametrize("rule", ["keep", "latest"])
def test_moving_obstacle_conflict_is_replanned_without_collision(rule: str) -> None:
    s = validate({**CROSSED, "planner": {"kind": "grid_astar", "tracking": "time_law",
                                         "conflict_rule": rule, "horizon": 4.0}})
    r = run(s)
    m = r.metrics
    assert m["outcome"] == "goal_reached" and not m["collision"]
    assert min_gap(r.scenario, r.log) > 0.0
    # the mover was seen coming: a conflict replan (after the initial plan), none unresolved
    kinds = [p["kind"] for p in m["planner_plans"]]
    assert kinds[0] == "initial" and "conflict" in kinds[1:], kinds
    assert m["planner_conflicts_unresolved"] == 0
    assert m["planner_checks"] > 10


def _reference(options: PlannerOptions, obstacles: list[Obstacle]) -> PlannedReference:
    return PlannedReference(np.array([1.0, 5.0]), np.array([9.0, 5.0]),
                            ObstacleField(obstacles), (0.0, 10.0, 0.0, 10.0), 0.1, 0.05,
                            options)


def test_keep_rule_lets_the_plan_stand_when_nothing_clears_and_counts_it() -> None:
    from quadcbf.world.motion import Sinusoid

    # a mover parked on the only way (a corridor of two walls), sweeping slowly in place:
    # no other way, no wait of at most 3 s clears it
    walls = [Obstacle(Disc(0.45), Static(np.array([5.0, z]))) for z in
             (0.4, 1.2, 2.0, 2.8, 3.6, 6.4, 7.2, 8.0, 8.8, 9.6)]
    mover = Obstacle(Disc(0.5), Sinusoid(np.array([5.0, 5.0]), np.array([0.0, 0.05]),
                                         np.array([0.0, 0.3]), np.zeros(2)))
    ref = _reference(PlannerOptions(tracking="time_law", horizon=4.0), [*walls, mover])
    ref.observe(0.0, np.array([1.0, 0.0, 5.0, 0.0, 0.0, 0.0]))
    before = ref.plan
    assert before is not None
    t = 3.0  # the plan now runs into the mover within the horizon
    state = np.array([*ref.state(t)[0][:1], 0.5, ref.state(t)[0][1], 0.0, 0.0, 0.0])
    ref.next_check = t
    ref.observe(t, state)
    assert ref.plan is before  # the plan stands
    assert ref.stats.conflicts_unresolved == 1
    assert ref.stats.events[-1]["kind"] == "kept"
    # the first version's rule checks a wait over the horizon from now only, so a wait
    # "clears" a mover that is still there when it ends: it replaces the plan by a wait
    old = _reference(PlannerOptions(tracking="time_law", horizon=4.0, conflict_rule="latest"),
                     [*walls, mover])
    old.observe(0.0, np.array([1.0, 0.0, 5.0, 0.0, 0.0, 0.0]))
    first = old.plan
    old.next_check = t
    old.observe(t, state)
    assert old.plan is not first and old.plan is not None and old.plan.t0 >= t + 0.5


def test_a_replan_of_a_moving_vehicle_starts_at_its_speed() -> None:
    ref = _reference(PlannerOptions(tracking="time_law"), [])
    ref.observe(0.0, np.array([1.0, 0.0, 5.0, 0.0, 0.0, 0.0]))
    ref.last_velocity = np.array([0.6, 0.0])  # along the way, 0.6 m/s
    ref._replan(2.0, np.array([3.0, 5.0]), "conflict")
    plan = ref.plan
    assert isinstance(plan, SmoothPath)
    assert plan.start_speed == pytest.approx(0.6)
    np.testing.assert_allclose(plan.state(plan.t0)[1], [0.6, 0.0], rtol=1e-3)
    rest = _reference(PlannerOptions(tracking="time_law", replan_from="rest"), [])
    rest.observe(0.0, np.array([1.0, 0.0, 5.0, 0.0, 0.0, 0.0]))
    rest.last_velocity = np.array([0.6, 0.0])
    rest._replan(2.0, np.array([3.0, 5.0]), "conflict")
    assert isinstance(rest.plan, SmoothPath) and rest.plan.start_speed == 0.0


def _continuous(path: SmoothPath, times: np.ndarray, speed: float, accel: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(p, v, a)`` at ``times`` (1 ms apart), checked: no jumps, v ≈ dp/dt, a ≈ dv/dt."""
    states = [path.state(float(t)) for t in times]
    p = np.array([s[0] for s in states])
    v = np.array([s[1] for s in states])
    a = np.array([s[2] for s in states])
    # no jumps between samples 1 ms apart (a jump would show as a step >> a·dt)
    assert np.abs(np.diff(p, axis=0)).max() < 2 * speed * 1e-3
    assert np.abs(np.diff(v, axis=0)).max() < 3 * accel * 1e-3
    assert np.abs(np.diff(a, axis=0)).max() < 0.05
    np.testing.assert_allclose(np.diff(p, axis=0) / 1e-3, 0.5 * (v[1:] + v[:-1]), atol=0.02)
    np.testing.assert_allclose(np.diff(v, axis=0) / 1e-3, 0.5 * (a[1:] + a[:-1]), atol=0.1)
    return p, v, a


def _smooth_checks(path: SmoothPath, speed: float, accel: float) -> None:
    """Continuity (dense samples), v ≈ dp/dt, a ≈ dv/dt, and the limits."""
    p, v, a = _continuous(path, np.arange(path.t0 - 0.1, path.t_end + 0.1, 1e-3), speed, accel)
    assert np.linalg.norm(v, axis=1).max() <= speed * 1.01
    assert np.linalg.norm(a, axis=1).max() <= accel * np.sqrt(2) * 1.05
    assert np.allclose(p[0], path.points[0]) and np.allclose(p[-1], path.points[-1])
    assert not v[0].any() and not v[-1].any()


def test_smooth_path_keeps_speed_through_corners_and_is_continuous() -> None:
    pts = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [6.0, 4.0]])
    path = SmoothPath(pts, 0.5, 1.0, 1.0)
    _smooth_checks(path, 1.0, 1.0)
    stop = Polyline(pts, 0.5, 1.0, 1.0)
    # the stop law is at rest at each corner, the smooth law is not, and it is faster
    for corner in pts[1:-1]:
        k = int(np.argmin(np.linalg.norm(path.sample(np.linspace(0.5, path.t_end, 4000))
                                         - corner, axis=1)))
        t = np.linspace(0.5, path.t_end, 4000)[k]
        assert np.linalg.norm(path.state(float(t))[1]) > 0.4
    assert path.t_end < stop.t_end - 1.5
    # lateral acceleration at the corner within the budget: v²κ ≤ accel
    curv = np.linalg.norm(path.kap, axis=1)
    assert curv.max() > 0.5  # the corners are blended, not straight


@pytest.mark.parametrize("start_speed", [0.3, 0.8, 2.0])
def test_smooth_path_started_in_motion_is_continuous_and_does_not_brake(start_speed: float) -> None:
    pts = np.array([[1.0, 1.0], [4.0, 2.0], [6.0, 5.0]])
    speed, accel = 0.8, 1.0
    path = SmoothPath(pts, 2.0, speed, accel, start_speed=start_speed)
    v0 = min(start_speed, speed)  # capped by the speed limit
    tangent = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
    # before and through t0: on the lead-in line at v0 along the first tangent, no jump
    times = np.arange(1.5, path.t_end + 0.1, 1e-3)
    p, v, a = _continuous(path, times, speed, accel)
    p_start, v_start, a_start = path.state(2.0)
    # (to the table's rescaling to the exact length, ~1e-4 relative)
    np.testing.assert_allclose(v_start, v0 * tangent, rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(a_start, 0.0, atol=1e-9)
    # it starts v0·smooth/2 behind the first vertex, on the first leg's line
    np.testing.assert_allclose(p_start, pts[0] - 0.5 * path.smooth * v0 * tangent, rtol=1e-3)
    # no braking at the start: the speed never drops below v0 before the final stop
    moving = np.linalg.norm(v, axis=1)
    first_half = (times >= 2.0) & (times <= 2.0 + 0.5 * (path.t_end - 2.0))
    assert moving[first_half].min() >= v0 * (1 - 1e-3)
    assert moving.max() <= speed * 1.01
    assert np.linalg.norm(a, axis=1).max() <= accel * np.sqrt(2) * 1.05
    assert np.allclose(p[-1], pts[-1]) and not v[-1].any()
    # sample() agrees with state() everywhere, lead-in included
    np.testing.assert_allclose(path.sample(times), p, atol=1e-12)
    # and from rest it is the path of before
    rest = SmoothPath(pts, 2.0, speed, accel)
    assert rest.start_speed == 0.0 and np.allclose(rest.state(1.0)[0], pts[0])


def test_bad_start_speed_is_refused() -> None:
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="start_speed"):
            SmoothPath(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.0, 1.0, 1.0, start_speed=bad)


def test_smooth_path_blends_are_checked_against_the_true_geometry() -> None:
    # a disc inside a corner: the blend cuts the inside of the corner, towards the disc
    disc, c = Disc(0.4), np.array([2.4, 2.4])
    world = World((disc,), c[None], (0.0, 10.0, 0.0, 10.0))
    pts = np.array([[0.8, 3.0], [3.0, 3.0], [3.0, 0.8]])  # legs 0.2 off the disc
    free = SmoothPath(pts, 0.0, 1.0, 1.0, corner=2.0)
    checked = SmoothPath(pts, 0.0, 1.0, 1.0, corner=2.0, world=world, clearance=0.15)
    assert world.clearance(free.p).min() < 0.1  # the unchecked blend cuts in
    assert world.clearance(checked.p).min() >= 0.15
    assert checked.t_end < Polyline(pts, 0.0, 1.0, 1.0).t_end  # still faster than stopping
    _smooth_checks(checked, 1.0, 1.0)


TRAPS = ("u_trap", "symmetric_trap", "gate")


@pytest.mark.parametrize("name", TRAPS)
def test_trap_builtins_reactive_stalls_planned_reaches_goal(name: str) -> None:
    from quadcbf.scenarios import load_scenario

    planned_s = load_scenario(name)
    assert planned_s.planner.kind == "grid_astar"  # the built-in flies the planner
    reactive = run(load_scenario(name, ["planner.kind=none"]))
    planned = run(planned_s)
    assert reactive.metrics["outcome"] == "time_limit" and not reactive.metrics["collision"]
    m = planned.metrics
    assert m["outcome"] == "goal_reached" and not m["collision"]
    assert min_gap(planned.scenario, planned.log) > 0.0
    assert m["planner_failures"] == 0


@pytest.mark.parametrize("seed", range(4))
def test_stamped_discs_match_a_grid_built_from_scratch(seed: int) -> None:
    """``Grid.with_discs`` (the movers' discs stamped into the static grid) against the
    grid of the whole world computed from scratch: the same free cells and costs; and
    the grid's lower bound never exceeds the true gap (brute force on random points)."""
    world = _random_world(seed)
    clearance, h = 0.15, 0.1
    grid = Grid(world, h, clearance)
    rng = np.random.default_rng(100 + seed)
    centres = rng.uniform([0.0, 0.0], [5.0, 4.0], (6, 2))
    radii = rng.uniform(0.1, 0.5, 6)
    full_world = world
    for c, r in zip(centres, radii, strict=True):
        full_world = full_world.with_discs(c, float(r))
    stamped = grid.with_discs(full_world, centres, radii)
    scratch = Grid(full_world, h, clearance)
    np.testing.assert_array_equal(stamped.free, scratch.free)
    goal = np.array([4.6, 3.6])
    a, b = stamped.cost_to_go(goal), scratch.cost_to_go(goal)
    assert a is not None and b is not None
    np.testing.assert_array_equal(a[0], b[0])
    pts = rng.uniform([-0.2, -0.2], [5.2, 4.2], (4000, 2))
    true = full_world.clearance(pts)
    assert np.all(scratch.lower_bound(pts) <= true + 1e-12)  # a true lower bound
    assert np.all(grid.lower_bound(pts) <= world.clearance(pts) + 1e-12)
    # stamped: exact for the question asked of it (is the gap at least the clearance?)
    proven = stamped.lower_bound(pts) >= clearance
    for g in (scratch, stamped):  # the upper bound holds on both
        assert np.all(g.bounds(pts)[1] >= true - 1e-12)
    assert proven.any() and np.all(true[proven] >= clearance)
    # the grid-accelerated shortcut gives the same path as the true-geometry one
    path = grid_path(scratch, b, np.array([0.4, 0.4]), goal)
    if path is not None:
        np.testing.assert_array_equal(
            shortcut(full_world, path, clearance, h / 3),
            shortcut(full_world, path, clearance, h / 3, stamped),
        )


def test_flights_with_and_without_a_planner_have_the_same_planner_columns() -> None:
    from quadcbf.scenarios.loader import load_scenario

    planned = run(load_scenario("u_trap", ["duration=0.5"]), engine="python").metrics
    reactive = run(load_scenario("u_trap", ["duration=0.5", "planner.kind=none"]),
                   engine="python").metrics
    planned_keys = {k for k in planned if k.startswith("planner_")}
    reactive_keys = {k for k in reactive if k.startswith("planner_")}
    assert planned_keys == reactive_keys
    assert "planner_governor_delay_s" in reactive_keys
    assert all(reactive[k] is None for k in reactive_keys - {"planner_kind"})
    assert planned["planner_replans"] is not None
