"""A lidar flight (issue 13): the controller sees the obstacles only through a 2-D lidar.

:class:`ScanningController` is one more sensing stage between the truth and the
hierarchical controller (as sensing → estimation is in a sensed flight, :mod:`quadcbf.sensed`).
The python engine's loop (:class:`quadcbf.simulator.Simulator`) gives it the true state and
the true obstacles at every control step. When a scan is due (``rate_hz``, the first at
``t = 0``) it casts the lidar (:class:`quadcbf.world.lidar.Lidar`) from the true position
against the true obstacle table and the arena's sides, and from then on hands the
controller the scan's hit points as static discs of ``point_radius_m``, held until the next
scan. The controller never sees the true table. The flight is measured on the true
geometry as every flight is (the loop's collision check, the metrics).

Log columns added: ``lidar_scan`` (a scan was taken at this tick), ``lidar_points`` (how
many discs the controller saw at this tick) and ``h_points_min`` (the smallest of the
controller's barrier values over them, NaN with none). ``h_obstacle``, the controller's
``h`` of each true obstacle, is NaN: the controller has no barrier on a true obstacle.
Metrics add ``lidar_scans``, ``lidar_points_mean``, ``lidar_points_max`` and
``lidar_closed_range_m`` (the range up to which neighbouring hits' discs overlap).

A beam hits at most once, so the controller's table has at most ``beams`` rows: its buffers
are sized for that once (``ensure_capacity(beams)``) and no scan reallocates them. The range
noise is drawn from a generator seeded by the scenario's seed and :data:`LIDAR_STREAM`, and
re-seeded by :meth:`ScanningController.reset`: the same scenario and seed fly the same flight
bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers.hierarchical import Command
from quadcbf.controllers.hierarchical import HierarchicalController
from quadcbf.kernels.layout import State
from quadcbf.results.log import RunLog
from quadcbf.scenarios.schema import Scenario
from quadcbf.scenarios.schema import SensorSpec
from quadcbf.simulator import SimulationResult
from quadcbf.simulator import Simulator
from quadcbf.world.lidar import Lidar
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

#: Stream tag of the scenario seed for the range noise (independent of the obstacle field,
#: which uses the bare seed, and of the sensing noise)
LIDAR_STREAM = 13

#: below this speed (m/s) ``heading: velocity`` keeps the last heading
HEADING_SPEED = 0.01


def make_lidar(spec: SensorSpec, seed: int) -> Lidar:
    """The lidar of a ``sensor:`` block, its noise seeded by ``(seed, LIDAR_STREAM)``."""
    return Lidar(fov=spec.fov_rad, beams=spec.beams, max_range=spec.max_range_m,
                 rate=spec.rate_hz, noise=spec.range_noise_m, point_radius=spec.point_radius_m,
                 seed=(seed, LIDAR_STREAM))


def scan_heading(spec: SensorSpec, state: Array, last: float) -> float:
    """Where the lidar looks (rad, from ``+y`` towards ``+z``): the fixed angle, or
    ``atan2(ż, ẏ)`` with ``heading: velocity`` (``last`` below :data:`HEADING_SPEED`)."""
    if not isinstance(spec.heading, str):
        return float(spec.heading)
    vy, vz = float(state[State.VY]), float(state[State.VZ])
    return math.atan2(vz, vy) if math.hypot(vy, vz) >= HEADING_SPEED else last


class ScanningController:
    """A controller that sees the scene through a lidar (module docstring): ``step`` takes
    the truth, scans when due and steps ``inner`` on the latest scan's discs."""

    def __init__(self, inner: HierarchicalController, spec: SensorSpec, seed: int,
                 arena: tuple[float, float, float, float], n_obstacles: int,
                 first_heading: float) -> None:
        self.inner = inner
        self.spec = spec
        self.seed = seed
        self.arena = arena
        self.n_obstacles = n_obstacles
        self.first_heading = first_heading
        inner.ensure_capacity(spec.beams)
        self.reset()

    def reset(self) -> None:
        """Start a new flight: the inner controller's, a re-seeded lidar, no scan yet."""
        self.inner.reset()
        self.lidar = make_lidar(self.spec, self.seed)
        self.view = self.lidar.snapshot(np.zeros((0, 2)))
        self.last_scan: float | None = None
        self.heading = self.first_heading
        self.scanned: list[bool] = []
        self.points: list[int] = []
        self.h_min: list[float] = []

    def step(self, t: float, state: Array, obstacles: ObstacleSnapshot) -> Command:
        """The inner controller's command at ``t`` on the latest scan (taken now if due,
        from the true ``state`` against the true ``obstacles``)."""
        due = self.lidar.due(t, self.last_scan)
        if due:
            self.heading = scan_heading(self.spec, state, self.heading)
            hits = self.lidar.scan((float(state[State.Y]), float(state[State.Z])),
                                   obstacles.table, self.heading, self.arena)
            self.view = self.lidar.snapshot(hits)
            self.last_scan = t
        cmd = self.inner.step(t, state, self.view)
        seen = self.view.count
        self.scanned.append(due)
        self.points.append(seen)
        self.h_min.append(float(cmd.values[:seen].min()) if seen else math.nan)
        values = np.full(self.n_obstacles + 4, np.nan)
        values[self.n_obstacles:] = cmd.values[seen : seen + 4]
        return cmd.with_values(values, self.n_obstacles)

    def add_columns(self, log: RunLog) -> None:
        """Add the per-tick scan columns to the flight's log (module docstring)."""
        rows = log.length
        log.columns["lidar_scan"] = np.array(self.scanned[:rows], dtype=np.bool_)
        log.columns["lidar_points"] = np.array(self.points[:rows], dtype=np.int32)
        log.columns["h_points_min"] = np.array(self.h_min[:rows], dtype=np.float64)


def fly_scanned(scenario: Scenario, simulator: Simulator,
                progress: Callable[[float], None] | None = None) -> SimulationResult:
    """Fly a resolved scenario with a ``sensor:`` block: ``simulator``'s flight (the python
    engine) with its controller behind a :class:`ScanningController`."""
    spec = scenario.sensor
    assert spec is not None
    inner = simulator.controller
    assert isinstance(inner, HierarchicalController)
    a = scenario.arena
    first = math.atan2(scenario.goal[1] - scenario.start[1], scenario.goal[0] - scenario.start[0])
    scanning = ScanningController(inner, spec, scenario.seed, (a.y_min, a.y_max, a.z_min, a.z_max),
                                  len(simulator.obstacles), first)
    flight = Simulator(simulator.plant, simulator.arena, simulator.obstacles, scanning,
                       simulator.rates, simulator.duration, simulator.goal,
                       simulator.stop_at_goal, simulator.obstacle_columns)
    result = flight.run(scenario.start_state(), progress)
    result.engine = "python"
    scanning.add_columns(result.log)
    return result


def scan_metrics(log: RunLog, spec: SensorSpec) -> dict[str, Any]:
    """The lidar's counters of a flight (module docstring)."""
    points = log["lidar_points"]
    return {
        "lidar_scans": int(np.count_nonzero(log["lidar_scan"])),
        "lidar_points_mean": float(points.mean()) if points.size else 0.0,
        "lidar_points_max": int(points.max()) if points.size else 0,
        "lidar_closed_range_m": spec.closed_range,
    }
