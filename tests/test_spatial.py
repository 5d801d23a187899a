"""The uniform grid (issue 13): every obstacle binned once, and the neighbour query equals
brute force, also with its cells widened for obstacles that moved since they were binned
(the near set's use of it: tests/test_near.py)."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.kernels import spatial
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
    (y0, z0, cell, n_y, n_z), starts, order, cell_of = spatial.make(table)
    assert sorted(order.tolist()) == list(range(n))  # every obstacle binned once
    for q in range(n_y * n_z):  # each in the cell that says it holds it
        held = order[starts[q]:starts[q + 1]]
        assert all(cell_of[j] == q for j in held)
    out = np.zeros(n, dtype=np.int64)
    moved = table.copy()
    for _ in range(40):
        p = rng.uniform(-25.0, 25.0, 2)
        radius = float(rng.uniform(0.0, 15.0))
        count = spatial.within(p[0], p[1], radius, radius, table, y0, z0, cell, n_y, n_z,
                               starts, order, out)
        brute = np.flatnonzero(np.hypot(table[:, 0] - p[0], table[:, 1] - p[1]) <= radius)
        assert sorted(out[:count].tolist()) == brute.tolist()
        # every obstacle moved by at most `drift` since it was binned: the cells widened by
        # the drift still find exactly the ones now within the radius
        drift = float(rng.uniform(0.0, 6.0))
        step = rng.normal(0.0, 1.0, (n, 2))
        step *= rng.uniform(0.0, drift, (n, 1)) / np.maximum(np.hypot(*step.T), 1e-12)[:, None]
        moved[:, :2] = table[:, :2] + step
        count = spatial.within(p[0], p[1], radius, radius + drift, moved, y0, z0, cell, n_y,
                               n_z, starts, order, out)
        brute = np.flatnonzero(np.hypot(moved[:, 0] - p[0], moved[:, 1] - p[1]) <= radius)
        assert sorted(out[:count].tolist()) == brute.tolist()
        # an infinite radius: every obstacle binned in the cells within the reach
        count = spatial.within(p[0], p[1], np.inf, radius, moved, y0, z0, cell, n_y, n_z,
                               starts, order, out)
        cells = [q for q in range(n_y * n_z)
                 if spatial.nearest(p[0], p[1], q, y0, z0, cell, n_y, n_z) <= radius]
        assert sorted(out[:count].tolist()) == sorted(
            int(j) for q in cells for j in order[starts[q]:starts[q + 1]])
        # a cell's nearest distance never exceeds the distance to any obstacle it holds
        for q in range(n_y * n_z):
            held = order[starts[q]:starts[q + 1]]
            if held.size:
                d = np.hypot(table[held, 0] - p[0], table[held, 1] - p[1]).min()
                assert spatial.nearest(p[0], p[1], q, y0, z0, cell, n_y, n_z) <= d + 1e-12
