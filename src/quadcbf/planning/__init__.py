"""A global planner on top of the CBF safety filter (issue 10): an inflated occupancy grid
of the static obstacles, graph search, shortcutting, a minimum-jerk time law along the
path or the pursuit of its farthest point in sight, space-time checks against the moving
obstacles' known motions, replanning and deadlock escape. See ``docs/planner.md``."""

from quadcbf.planning.grid import Grid, World, grid_path, path_length, shortcut
from quadcbf.planning.planner import (
    PlannedReference,
    PlannerOptions,
    PlannerStats,
    shortest_static_path,
)
from quadcbf.planning.pursuit import Pursuit, samples_along
from quadcbf.planning.trajectory import Blend, Hold, Polyline, SmoothPath, minimum_jerk

__all__ = [
    "Blend",
    "Grid",
    "Hold",
    "PlannedReference",
    "PlannerOptions",
    "PlannerStats",
    "Polyline",
    "Pursuit",
    "SmoothPath",
    "World",
    "grid_path",
    "minimum_jerk",
    "path_length",
    "samples_along",
    "shortcut",
    "shortest_static_path",
]
