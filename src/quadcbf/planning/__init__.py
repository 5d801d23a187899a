"""A global planner on top of the CBF safety filter (issue 10): an inflated occupancy grid
of the static obstacles, graph search, shortcutting, a minimum-jerk time law along the
path or the pursuit of its farthest point in sight, space-time checks against the moving
obstacles' known motions, replanning and deadlock escape. See ``docs/planner.md``."""

from quadcbf.planning.grid import Grid
from quadcbf.planning.grid import World
from quadcbf.planning.grid import grid_path
from quadcbf.planning.grid import path_length
from quadcbf.planning.grid import shortcut
from quadcbf.planning.planner import PlannedReference
from quadcbf.planning.planner import PlannerOptions
from quadcbf.planning.planner import PlannerStats
from quadcbf.planning.planner import shortest_static_path
from quadcbf.planning.pursuit import Pursuit
from quadcbf.planning.pursuit import samples_along
from quadcbf.planning.trajectory import Blend
from quadcbf.planning.trajectory import Hold
from quadcbf.planning.trajectory import Polyline
from quadcbf.planning.trajectory import SmoothPath
from quadcbf.planning.trajectory import minimum_jerk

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
