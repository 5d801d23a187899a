"""The near set (issue 13, ``kernels/near.py``): its radius is the exact threshold of the
far-obstacle bound, every obstacle outside it has a row selection leaves out and any answer
within ``accel_guess`` meets (checked on the rows of the whole table), the grid and the
scan find exactly the brute-force set, and a step or a whole flight with it equals the step
or flight without it bit for bit, including the steps it must hand back to the whole
table (counted)."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers.hierarchical import Command
from quadcbf.kernels import near
from quadcbf.kernels.barriers import barrier_rows
from quadcbf.kernels.barriers import collision_clearance
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import NearSet
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import State
from quadcbf.kernels.motion import law_bounds
from quadcbf.kernels.motion import obstacle_states
from quadcbf.runner import run
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import build
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)
#: memory slots that differ by design between a near-set step and a whole-table one
NEAR_SLOTS = [Memory.NEAR_COUNT, Memory.NEAR_RADIUS, Memory.NEAR_BOUND]


def random_table(rng: np.random.Generator, n: int, spread: float = 20.0,
                 moving: bool = True) -> np.ndarray:
    position = rng.uniform(-spread, spread, (n, 2))
    scale = 0.5 if moving else 0.0
    velocity = rng.normal(0.0, 1.0, (n, 2)) * scale
    acceleration = rng.normal(0.0, 1.0, (n, 2)) * scale
    radius = rng.uniform(0.05, 0.4, n)
    return ObstacleSnapshot(position, velocity, acceleration, radius=radius).table


def controller(scenario: Scenario, near_set: NearSet = NearSet.ALL_VALUES,
               selection: bool = True) -> HierarchicalController:
    settings = scenario.controller.model_copy(update={
        "position": scenario.controller.position.model_copy(update={"selection": selection}),
    })
    ctrl = HierarchicalController(settings, scenario.vehicle, make_reference(scenario),
                                  make_arena(scenario), scenario.rates)
    ctrl.flags[Flag.NEAR_SET] = near_set
    return ctrl


def far_bound_holds(d: float, bound: float, speed: float, accel: float, vehicle: float,
                    params: np.ndarray, moving: bool, guess: float) -> bool:
    """The far bound of ``kernels/near.py``'s docstring, written out directly at centre
    distance ``d``: the gap beyond the horizon's reach and ``c/|G|`` below ``-guess``, each
    by ``FAR_MARGIN`` (relative)."""
    mu = near.FAR_MARGIN
    T = params[Param.SELECTION_HORIZON]
    R = bound + params[Param.INFLATION]
    w = vehicle + (speed if moving else 0.0)
    a_obs = accel if moving else 0.0
    reach = w * T + 0.5 * (params[Param.ACCEL_BOUND] + a_obs) * T**2
    pull = guess + a_obs + params[Param.CBF_BETA] * w
    push = params[Param.CBF_ALPHA] * (d**2 - R**2) / (2 * d)
    return bool(d > R and d - R > reach * (1 + mu) + mu and push > pull * (1 + mu) + mu)


def test_the_radius_is_the_far_bound_threshold() -> None:
    """The far bound holds at the radius and fails just inside it (not over-conservative)."""
    scenario = resolve(load_scenario("dynamic15", [REACTIVE]))
    params = controller(scenario).params.copy()
    rng = np.random.default_rng(0)
    tight = 0
    for _ in range(400):
        params[Param.CBF_ALPHA] = rng.uniform(0.2, 10.0)
        params[Param.CBF_BETA] = rng.uniform(0.0, 8.0)
        params[Param.SELECTION_HORIZON] = rng.uniform(0.05, 2.0)
        params[Param.INFLATION] = rng.uniform(0.0, 0.3)
        bound, speed, accel = rng.uniform(0.01, 1.0), rng.uniform(0, 3), rng.uniform(0, 3)
        vehicle, guess = rng.uniform(0, 5), rng.uniform(0.5, 20)
        moving = bool(rng.integers(2))
        d = near.far_radius(params, vehicle, bound, speed, accel, moving, guess)
        assert far_bound_holds(d, bound, speed, accel, vehicle, params, moving, guess)
        for farther in (1.01, 2.0, 10.0):
            assert far_bound_holds(d * farther, bound, speed, accel, vehicle, params, moving, guess)
        tight += not far_bound_holds(d * (1 - 1e-5), bound, speed, accel, vehicle, params, moving,
                                   guess)
    assert tight == 400
    params[Param.CBF_ALPHA] = 0.0
    assert near.far_radius(params, 1.0, 0.2, 0.0, 0.0, True, 5.0) == np.inf


@pytest.mark.parametrize("moving", [True, False])
def test_every_obstacle_outside_the_near_set_is_left_out_and_met(moving: bool) -> None:
    """On the whole table's own rows: outside the near set, selection keeps no row and every
    row has ``c < -|G| accel_guess`` (met by any ``|a| <= accel_guess``); the set is the
    brute-force one, through the grid as through the scan."""
    scenario = resolve(load_scenario("dynamic15", [REACTIVE]))
    ctrl = controller(scenario)
    rng = np.random.default_rng(1 if moving else 2)
    n = 3000
    table = random_table(rng, n, spread=40.0, moving=moving)
    ctrl.ensure_capacity(n)
    r = ctrl.regions
    G, c, h = np.zeros((n + 4, 2)), np.zeros(n + 4), np.zeros(n + 4)
    keep = np.zeros(n + 4, dtype=np.int64)
    outside = 0
    for trial in range(40):
        x = np.array([rng.uniform(-30, 30), rng.normal(0, 2), rng.uniform(-30, 30),
                      rng.normal(0, 2), 0.0, 0.0])
        guess = float(rng.uniform(0.5, 18.0))
        grid = not moving and trial % 2 == 0
        if grid:
            assert near.build_grid(table, r, 0.0, 0.0, 0.0)
        else:
            near.clear_grid(r)
        count, radius, bound = near.find(0.0, x, table, ctrl.params, ctrl.flags, guess, r)
        centre = table[:, [Obstacle.CENTRE_Y, Obstacle.CENTRE_Z]]
        brute = np.flatnonzero(
            (centre[:, 0] - x[State.Y]) ** 2 + (centre[:, 1] - x[State.Z]) ** 2 <= radius ** 2
        )
        assert bound == table[:, Obstacle.BOUND].max()
        if count < 0:  # most of the table is near: the whole table is used
            assert brute.size > near.NEAR_MAX_FRACTION * n
            continue
        assert r.near_index[:count].tolist() == brute.tolist()  # in table order
        k = barrier_rows(x, table, ctrl.params, ctrl.flags, guess, G, c, h, keep)
        far = np.setdiff1d(np.arange(n), brute)
        assert np.all(keep[far] == 0)
        assert np.all(c[far] < -np.hypot(G[far, 0], G[far, 1]) * guess)
        assert k == n + 4
        outside += far.size
    near.clear_grid(r)
    assert outside > 10 * n  # most obstacles were outside, most of the time


def test_heap_sort_sorts() -> None:
    rng = np.random.default_rng(3)
    for count in (0, 1, 2, 7, 100, 1000):
        a = rng.permutation(5000)[:count].astype(np.int64)
        tail = rng.integers(0, 9, 5)
        buffer = np.concatenate([a, tail])
        near.heap_sort(buffer, count)
        assert buffer[:count].tolist() == sorted(a.tolist())
        assert buffer[count:].tolist() == tail.tolist()  # nothing past count touched


def test_the_near_clearance_is_the_whole_pass() -> None:
    rng = np.random.default_rng(4)
    table = random_table(rng, 2000, spread=25.0)
    arena = np.array([-30.0, 30.0, -30.0, 30.0])
    index = np.zeros(2000, dtype=np.int64)
    settled = 0
    for _ in range(300):
        x = np.array([rng.uniform(-31, 31), 0.0, rng.uniform(-31, 31), 0.0, 0.0, 0.0])
        radius = float(rng.uniform(0.5, 8.0))
        count = near.scan(x[State.Y], x[State.Z], table, radius, index)
        bound = float(table[:, Obstacle.BOUND].max())
        got = near.clearance(x, table, 0.1, arena, index, count, radius, bound)
        assert got == collision_clearance(x, table, 0.1, arena)
        settled += count > 0 and got[2] < radius - bound - 0.1
    assert settled > 100  # the near set settled most of them itself


def assert_same_step(cmd: Command, ref: Command) -> None:
    """The two steps' memory (but the near set's slots and the solve times) and barrier
    values are equal bit for bit."""
    mask = np.ones(cmd.memory.size, bool)
    mask[[*NEAR_SLOTS, Memory.POS_SOLVE_TIME, Memory.ATT_SOLVE_TIME]] = False
    np.testing.assert_array_equal(cmd.memory[mask], ref.memory[mask])
    np.testing.assert_array_equal(cmd.values, ref.values)


def recorded(count: int, duration: float = 1.0) -> tuple[Scenario, np.ndarray]:
    scenario = resolve(load_scenario("dynamic15", [REACTIVE,
        f"random_obstacles.count={count}", "random_obstacles.radius=[0.02, 0.05]",
        "random_obstacles.clearance=0.3", f"duration={duration}", "arena.y_min=-40",
        "arena.y_max=50", "arena.z_min=-40", "arena.z_max=50",
    ]))
    log = run(scenario, engine="compiled").log
    columns = [log[c] for c in ("t", "y", "vy", "z", "vz", "phi", "omega")]
    return scenario, np.array(columns).T


@pytest.mark.parametrize("count", [400, 10_000])
def test_the_near_step_equals_the_whole_table_step_and_the_full_qp(count: int) -> None:
    """On recorded states, position-layer steps: the near-set step's memory, barrier values
    and active set equal the whole-table step's bit for bit, and its answer the full QP's
    (selection off) to 1e-9."""
    scenario, states = recorded(count)
    field = build(scenario).obstacles
    on, off = controller(scenario), controller(scenario, NearSet.OFF)
    full = controller(scenario, NearSet.OFF, selection=False)
    used = 0
    steps = range(0, states.shape[0], 20 if count < 1000 else 40)
    for k in steps:
        t, x = float(states[k, 0]), states[k, 1:].copy()
        snap = field.at(t)
        cmd, ref = on.step(t, x, snap, part="full"), off.step(t, x, snap, part="full")
        assert_same_step(cmd, ref)
        assert cmd.position.active == ref.position.active
        np.testing.assert_allclose(cmd.a, full.step(t, x, snap, part="position").a, rtol=0,
                                   atol=1e-9)
        used += on.memory[Memory.NEAR_COUNT] >= 0
    assert used >= len(steps) // 2, f"the near set ran in {used} of {len(steps)} steps"
    assert on.memory[Memory.ROW_COUNT] == count + 4


def test_a_step_the_proof_does_not_cover_runs_on_the_whole_table() -> None:
    """An ``accel_guess`` below the answer: a far row could bind, so the step is run again
    on the whole table from the memory it started with (and equals the whole-table step)."""
    scenario, states = recorded(3000, duration=0.3)
    field = build(scenario).obstacles
    on, off = controller(scenario), controller(scenario, NearSet.OFF)
    handed_back = 0
    for k in range(0, states.shape[0], 20):
        t, x = float(states[k, 0]), states[k, 1:].copy()
        snap = field.at(t)
        for ctrl in (on, off):
            ctrl.reset()
            ctrl.memory[Memory.ACCEL_GUESS] = 1e-3
        cmd, ref = on.step(t, x, snap, part="full"), off.step(t, x, snap, part="full")
        assert_same_step(cmd, ref)
        handed_back += on.memory[Memory.NEAR_COUNT] < 0
    assert handed_back >= 5


@pytest.mark.parametrize("moving", [True, False])
def test_a_flight_with_the_near_set_is_the_flight_without_it(moving: bool) -> None:
    """Compiled flights among 400 obstacles (moving: the scan; static: the grid, built once):
    the logs are equal column for column (but the near set's size), the metrics equal, and
    the near set ran in most steps (counted from the log)."""
    overrides = [REACTIVE, "random_obstacles.count=400", "random_obstacles.radius=[0.03, 0.08]",
                 "random_obstacles.clearance=0.3", "duration=4", "arena.y_min=-15",
                 "arena.y_max=25", "arena.z_min=-15", "arena.z_max=25"]
    if not moving:
        overrides.append("random_obstacles.kind=sparse")
    with_set = resolve(load_scenario("dynamic15", overrides))
    without = resolve(load_scenario("dynamic15",
                                    [*overrides, "controller.position.near_set=false"]))
    a = run(with_set, engine="compiled")
    b = run(without, engine="compiled")
    assert a.log["obs_y"].shape[1] == 400  # every per-obstacle column kept: ALL_VALUES
    for name in a.log.columns:
        if name in ("step_time", "solve_time_p", "solve_time_o", "near_rows"):
            continue
        np.testing.assert_array_equal(a.log[name], b.log[name], err_msg=name)
    assert np.all(b.log["near_rows"] == -1)
    used = np.count_nonzero(a.log["near_rows"] >= 0)
    assert used > 0.5 * len(a.log), f"the near set ran in {used} of {len(a.log)} steps"
    assert np.all(a.log["near_rows"] < 400)
    timing = {k for k in a.metrics if "solve" in k or "step_time" in k or "period" in k}
    assert {k: v for k, v in a.metrics.items() if k not in timing} == {
        k: v for k, v in b.metrics.items() if k not in timing
    }


def many_movers(count: int) -> Scenario:
    """``dynamic15`` with ``count`` random movers (every motion law of the generators)."""
    return resolve(load_scenario("dynamic15", [REACTIVE, f"random_obstacles.count={count}",
                                               "arena.y_min=-30", "arena.y_max=40",
                                               "arena.z_min=-30", "arena.z_max=40"]))


def test_the_motion_bounds_hold_at_every_time() -> None:
    """``law_bounds``: at many times, no obstacle's speed or acceleration (as the motion
    laws write them) exceeds the bounds, and no obstacle moves farther than ``v̄ τ`` in
    ``τ`` seconds; the bounds are reached to 2 % (not loose)."""
    field = build(many_movers(600)).obstacles
    speed, accel = law_bounds(field.law, field.parameters)
    rng = np.random.default_rng(5)
    now, later = field.base.copy(), field.base.copy()
    top_speed = top_accel = 0.0
    for _ in range(300):
        t, tau = float(rng.uniform(0, 60)), float(rng.uniform(0, 3))
        obstacle_states(t, field.law, field.parameters, field.wp_pts, field.wp_len,
                        field.wp_cum, now)
        obstacle_states(t + tau, field.law, field.parameters, field.wp_pts, field.wp_len,
                        field.wp_cum, later)
        top_speed = max(top_speed, float(np.hypot(now[:, 2], now[:, 3]).max()))
        top_accel = max(top_accel, float(np.hypot(now[:, 4], now[:, 5]).max()))
        moved = np.hypot(later[:, 0] - now[:, 0], later[:, 1] - now[:, 1])
        assert np.all(moved <= speed * tau + 1e-12)
    assert top_speed <= speed and top_accel <= accel
    assert top_speed > 0.98 * speed and top_accel > 0.98 * accel


def test_the_grid_of_movers_finds_the_near_set_as_they_drift() -> None:
    """A grid binned at ``t0`` with the motion laws' bounds: at later times ``find`` through
    it gives the brute-force near set of the obstacles' true states (in table order), and
    ``candidates`` holds every obstacle now within the reach; rebinning falls due once the
    drift reaches ``REBIN_CELLS`` cells."""
    scenario = many_movers(2000)
    field = build(scenario).obstacles
    ctrl = controller(scenario, NearSet.NEAR_VALUES)
    n = field.base.shape[0]
    ctrl.ensure_capacity(n)
    r = ctrl.regions
    speed, accel = law_bounds(field.law, field.parameters)
    table = field.base.copy()
    t0 = 3.0
    obstacle_states(t0, field.law, field.parameters, field.wp_pts, field.wp_len, field.wp_cum,
                    table)
    assert near.build_grid(table, r, t0, speed, accel)
    rng = np.random.default_rng(6)
    out = np.zeros(n, dtype=np.int64)
    found = 0
    for _ in range(60):
        t = t0 + float(rng.uniform(0, 4))
        obstacle_states(t, field.law, field.parameters, field.wp_pts, field.wp_len,
                        field.wp_cum, table)
        x = np.array([rng.uniform(-30, 40), rng.normal(0, 1), rng.uniform(-30, 40),
                      rng.normal(0, 1), 0.0, 0.0])
        count, radius, _ = near.find(t, x, table, ctrl.params, ctrl.flags,
                                     float(rng.uniform(1, 15)), r)
        centre = table[:, [Obstacle.CENTRE_Y, Obstacle.CENTRE_Z]]
        distance = np.hypot(centre[:, 0] - x[State.Y], centre[:, 1] - x[State.Z])
        if count >= 0:
            assert r.near_index[:count].tolist() == np.flatnonzero(distance <= radius).tolist()
            found += count
        reach = float(rng.uniform(0, 20))
        k = near.candidates(x[State.Y], x[State.Z], reach, t, table, r, out)
        assert set(np.flatnonzero(distance <= reach)) <= set(out[:k].tolist())
        assert k < n  # not the whole table
        threshold = near.REBIN_CELLS * r.grid_real[near.GRID_CELL]
        if abs(speed * (t - t0) - threshold) > 1e-6:
            assert near.rebin_due(t, r) == (speed * (t - t0) > threshold)
    near.clear_grid(r)
    assert found > 100


def test_a_flight_among_many_movers_evaluated_lazily_is_the_exact_flight() -> None:
    """2 000 movers for 2.5 s (the log keeps no per-obstacle column, so a tick evaluates
    only the movers binned near the vehicle): the log equals the flight with the near set
    off, column for column."""
    overrides = [REACTIVE, "random_obstacles.count=2000", "random_obstacles.radius=[0.02, 0.05]",
                 "random_obstacles.clearance=0.3", "duration=2.5", "arena.y_min=-40",
                 "arena.y_max=50", "arena.z_min=-40", "arena.z_max=50"]
    a = run(resolve(load_scenario("dynamic15", overrides)), engine="compiled")
    b = run(resolve(load_scenario("dynamic15",
                                  [*overrides, "controller.position.near_set=false"])),
            engine="compiled")
    assert a.log["obs_y"].shape[1] == 0  # no per-obstacle column: NEAR_VALUES, lazy
    for name in a.log.columns:
        if name not in ("step_time", "solve_time_p", "solve_time_o", "near_rows"):
            np.testing.assert_array_equal(a.log[name], b.log[name], err_msg=name)
    assert np.count_nonzero(a.log["near_rows"] >= 0) > 0.9 * len(a.log)
