"""The spatial index (issue 13): the grid's neighbour query equals brute force, the indexed
barrier rows equal the unindexed ones row for row (same ``keep``), and the controller's
answer with the index equals the full QP's (selection off) on recorded states, up to 10⁴
obstacles."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.controllers import HierarchicalController
from quadcbf.kernels import spatial
from quadcbf.kernels.barriers import barrier_rows
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Obstacle
from quadcbf.runner import run
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import build
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.build import make_arena
from quadcbf.scenarios.build import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)


def random_table(rng: np.random.Generator, n: int, spread: float = 20.0) -> np.ndarray:
    position = rng.uniform(-spread, spread, (n, 2))
    velocity = rng.normal(0.0, 0.5, (n, 2))
    acceleration = rng.normal(0.0, 0.5, (n, 2))
    radius = rng.uniform(0.05, 0.4, n)
    return ObstacleSnapshot(position, velocity, acceleration, radius=radius).table


@pytest.mark.parametrize("n", [1, 7, 300, 5000])
def test_the_grid_finds_exactly_the_obstacles_brute_force_finds(n: int) -> None:
    rng = np.random.default_rng(n)
    table = random_table(rng, n)
    (y0, z0, cell, n_y, n_z), starts, order, cell_of, stats = spatial.make(table)
    assert sorted(order.tolist()) == list(range(n))  # every obstacle binned once
    for q in range(n_y * n_z):  # each in the cell that says it holds it, with its maxima
        held = order[starts[q]:starts[q + 1]]
        assert all(cell_of[j] == q for j in held)
        if held.size:
            assert stats[q, 0] == table[held, Obstacle.BOUND].max()
            o = table[held]
            # |.| as the rows compute it (sqrt of the sum of squares)
            speed = np.sqrt(o[:, Obstacle.VELOCITY_Y] ** 2 + o[:, Obstacle.VELOCITY_Z] ** 2)
            accel = np.sqrt(o[:, Obstacle.ACCEL_Y] ** 2 + o[:, Obstacle.ACCEL_Z] ** 2)
            assert stats[q, 1] == speed.max()
            assert stats[q, 2] == accel.max()
    out = np.zeros(n, dtype=np.int64)
    for _ in range(40):
        p = rng.uniform(-25.0, 25.0, 2)
        radius = float(rng.uniform(0.0, 15.0))
        count = spatial.within(p[0], p[1], radius, table, y0, z0, cell, n_y, n_z, starts,
                               order, out)
        brute = np.flatnonzero(np.hypot(table[:, 0] - p[0], table[:, 1] - p[1]) <= radius)
        assert sorted(out[:count].tolist()) == brute.tolist()
        # a cell's nearest distance never exceeds the distance to any obstacle it holds
        for q in range(n_y * n_z):
            held = order[starts[q]:starts[q + 1]]
            if held.size:
                d = np.hypot(table[held, 0] - p[0], table[held, 1] - p[1]).min()
                assert spatial.nearest(p[0], p[1], q, y0, z0, cell, n_y, n_z) <= d + 1e-12


def controller(scenario: Scenario, selection: bool, index: bool) -> HierarchicalController:
    settings = scenario.controller.model_copy(update={
        "position": scenario.controller.position.model_copy(update={"selection": selection}),
    })
    ctrl = HierarchicalController(settings, scenario.vehicle, make_reference(scenario),
                                  make_arena(scenario), scenario.rates)
    ctrl.flags[Flag.SPATIAL_INDEX] = 1 if index else 0
    return ctrl


def rows(ctrl: HierarchicalController, x: np.ndarray, table: np.ndarray, guess: float):  # type: ignore[no-untyped-def]
    n = table.shape[0] + 4
    G, c, h = np.zeros((n, 2)), np.zeros(n), np.zeros(n)
    keep = np.zeros(n, dtype=np.int64)
    k = barrier_rows(x, table, ctrl.params, ctrl.flags, guess, G, c, h, keep)
    return G[:k], c[:k], h[:k], keep[:k]


@pytest.mark.parametrize("n", [30, 2000])
def test_indexed_rows_equal_the_unindexed_rows_bit_for_bit(n: int) -> None:
    scenario = resolve(load_scenario("dynamic15", [REACTIVE]))
    plain = controller(scenario, True, False)
    indexed = controller(scenario, True, True)
    rng = np.random.default_rng(n)
    table = random_table(rng, n, spread=8.0)
    left_out = 0
    for _ in range(30):
        x = np.array([*rng.uniform(-6, 6, 1), *rng.normal(0, 1.5, 1), *rng.uniform(-6, 6, 1),
                      *rng.normal(0, 1.5, 1), 0.0, 0.0])
        guess = float(rng.uniform(0.5, 20.0))
        a, b = rows(plain, x, table, guess), rows(indexed, x, table, guess)
        for u, v in zip(a, b, strict=True):
            np.testing.assert_array_equal(u, v)
        left_out += int((a[3] == 0).sum())
    assert left_out > 0


@pytest.mark.parametrize("count", [100, 10_000])
def test_the_indexed_answer_equals_the_full_qp_on_recorded_states(count: int) -> None:
    scenario = resolve(load_scenario("dynamic15", [REACTIVE,
        f"random_obstacles.count={count}", "random_obstacles.radius=[0.02, 0.05]",
        "random_obstacles.clearance=0.3", "duration=1.0", "arena.y_min=-40", "arena.y_max=50",
        "arena.z_min=-40", "arena.z_max=50",
    ]))
    field = build(scenario).obstacles
    log = run(scenario, engine="compiled").log  # the recorded states
    indexed = controller(scenario, True, True)
    full = controller(scenario, False, False)
    columns = [log[c] for c in ("y", "vy", "z", "vz", "phi", "omega")]
    left_out = 0
    steps = np.flatnonzero(log["position_updated"])[:: 10 if count < 1000 else 25]
    for k in steps:
        t = float(log["t"][k])
        x = np.array([col[k] for col in columns])
        snap = field.at(t)
        cmd = indexed.step(t, x, snap, part="position")
        ref = full.step(t, x, snap, part="position")
        np.testing.assert_allclose(cmd.a, ref.a, rtol=0, atol=1e-9)
        assert cmd.position.status == ref.position.status
        assert cmd.position.rows_in_qp <= ref.position.rows_in_qp
        left_out = max(left_out, ref.position.rows_in_qp - cmd.position.rows_in_qp)
    assert left_out > 0, "the index left nothing out: nothing tested"
    assert indexed.memory[Memory.ROW_COUNT] == count + 4
    assert len(steps) >= 4
