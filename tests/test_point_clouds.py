"""Point clouds (issue 13): the lidar's ranges against brute-force ray marching on the true
geometry (``barriers.shape_gap``), its seeded noise, and occupancy maps from a PNG."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadcbf.kernels.barriers import shape_gap
from quadcbf.kernels.layout import Obstacle
from quadcbf.world.lidar import Lidar
from quadcbf.world.lidar import ray_ranges
from quadcbf.world.obstacles import ObstacleSnapshot
from quadcbf.world.occupancy import occupied_points
from quadcbf.world.occupancy import read_grid
from quadcbf.world.occupancy import snapshot
from quadcbf.world.occupancy import write_png


def scene() -> np.ndarray:
    discs = ObstacleSnapshot(np.array([[3.0, 0.5], [-2.0, -2.0], [0.0, 4.0]]), np.zeros((3, 2)),
                             np.zeros((3, 2)), radius=np.array([0.5, 1.0, 0.3])).table
    ellipse = ObstacleSnapshot(np.array([[-3.0, 2.5]]), np.zeros((1, 2)), np.zeros((1, 2)),
                               semi_axes=np.array([[1.2, 0.4]]), angle=np.array([0.6])).table
    return np.vstack([discs, ellipse])


def marched(origin: tuple[float, float], d: np.ndarray, table: np.ndarray, limit: float) -> float:
    """The first step along the ray at which a point is inside a shape (brute force)."""
    for s in np.arange(0.0, limit, 1e-3):
        py, pz = origin[0] + s * d[0], origin[1] + s * d[1]
        if any(shape_gap(py, pz, table, j, 0.0) <= 0.0 for j in range(table.shape[0])):
            return float(s)
    return math.inf


def test_lidar_ranges_equal_brute_force_ray_marching() -> None:
    table = scene()
    lidar = Lidar(beams=72, max_range=10.0)
    origin = (0.2, -0.1)
    directions = lidar.directions()
    ranges = ray_ranges(origin, directions, table)
    hits = 0
    for d, r in zip(directions, ranges, strict=True):
        ref = marched(origin, d, table, 10.0)
        if math.isinf(ref):
            assert math.isinf(r) or r > 9.99
        else:
            assert abs(r - ref) <= 1.5e-3
            hits += 1
    assert hits > 10


def test_lidar_points_lie_on_the_surfaces_walls_included_and_noise_is_seeded() -> None:
    table = scene()
    arena = (-5.0, 5.0, -5.0, 6.0)
    lidar = Lidar(beams=180, max_range=20.0)
    points = lidar.scan((0.2, -0.1), table, arena=arena)
    assert points.shape == (180, 2)  # inside an arena every beam hits something
    for p in points:
        gap = min([shape_gap(p[0], p[1], table, j, 0.0) for j in range(table.shape[0])]
                  + [p[0] - arena[0], arena[1] - p[0], p[1] - arena[2], arena[3] - p[1]])
        assert abs(gap) < 1e-6
    noisy = [Lidar(beams=180, noise=0.02, seed=4).scan((0.2, -0.1), table, arena=arena)
             for _ in range(2)]
    np.testing.assert_array_equal(noisy[0], noisy[1])
    assert 0.005 < np.abs(noisy[0] - points).max() < 0.2
    limited = Lidar(beams=180, max_range=2.0).scan((0.2, -0.1), table, arena=arena)
    assert 0 < len(limited) < 180
    assert np.all(np.hypot(limited[:, 0] - 0.2, limited[:, 1] + 0.1) <= 2.0 + 1e-12)
    snap = lidar.snapshot(points)
    assert snap.count == 180
    assert Lidar(rate=10.0).due(0.1, 0.0) and not Lidar(rate=10.0).due(0.05, 0.0)
    with pytest.raises(ValueError):
        Lidar(beams=0)


def test_occupancy_png_round_trip_and_boundary_points(tmp_path: Path) -> None:
    grid = np.zeros((6, 8), dtype=bool)
    grid[1:4, 2:5] = True  # a 3 × 3 block: 8 boundary pixels, 1 inside
    grid[5, 7] = True
    path = tmp_path / "map.png"
    write_png(grid, path)
    np.testing.assert_array_equal(read_grid(path), grid)
    everything = occupied_points(grid, 0.5, origin=(1.0, 2.0), boundary_only=False)
    assert everything.shape == (10, 2)
    boundary = occupied_points(grid, 0.5, origin=(1.0, 2.0))
    assert boundary.shape == (9, 2)
    # pixel (row 5, col 7) is the bottom-right one: centre (1 + 7.5 * 0.5, 2 + 0.5 * 0.5)
    assert [4.75, 2.25] in boundary.tolist()
    # brute force: every occupied pixel centre is covered by its own disc
    snap = snapshot(everything, 0.5)
    assert np.allclose(snap.table[:, Obstacle.SIZE_A], 0.5 / math.sqrt(2.0))


@pytest.mark.parametrize(("name", "at_least"), [("forest", 2000), ("corridor_map", 200)])
def test_the_map_built_ins_reach_the_goal_without_touching_anything(
    name: str, at_least: int
) -> None:
    from quadcbf.runner import run
    from quadcbf.scenarios import load_scenario
    from quadcbf.scenarios import resolve

    scenario = resolve(load_scenario(name))
    assert len(scenario.obstacles) >= at_least
    metrics = run(scenario, engine="compiled").metrics
    assert metrics["outcome"] == "goal_reached"
    assert not metrics["collision"] and metrics["min_clearance_all_m"] > 0.0


def test_a_map_block_resolves_to_the_png_boundary_points(tmp_path: Path) -> None:
    from quadcbf.scenarios import load_scenario
    from quadcbf.scenarios import resolve

    grid = np.zeros((20, 20), dtype=bool)
    grid[8:12, 12:16] = True
    write_png(grid, tmp_path / "m.png")
    scenario = resolve(load_scenario("dense6", [
        "obstacles=[]", f"map.image={tmp_path / 'm.png'}", "map.resolution=0.5",
    ]))
    expected = occupied_points(grid, 0.5)
    got = np.array([o.position for o in scenario.obstacles])
    np.testing.assert_array_equal(got, expected)
