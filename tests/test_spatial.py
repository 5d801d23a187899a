"""The uniform grid (issue 13): every obstacle binned once with its cell's maxima, and the
neighbour query equals brute force (the near set's use of it: tests/test_near.py)."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.kernels import spatial
from quadcbf.kernels.layout import Obstacle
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
