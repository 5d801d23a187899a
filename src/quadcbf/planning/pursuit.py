"""Pursuit of the planned path: the set-point the position CLF tracks is the farthest point
of the plan the vehicle can see.

The plan is a polyline ``P`` (the shortcut path, any-angle). Along it lie samples
``q_0 … q_N`` every ``spacing`` metres, ``q_N`` the goal. At each update, with the vehicle
at ``p``:

1. **progress** ``k``: the sample nearest ``p`` among the ``window`` samples from the last
   ``k`` on (``k`` never decreases, so a path that passes near itself is not skipped);
2. **carrot** ``c = q_j``, ``j`` the largest index ``≥ k`` whose straight segment from
   ``p`` keeps ``clearance`` of the obstacles (:func:`quadcbf.planning.grid.visible`);
   ``q_{k+1}`` if none does (the vehicle is inside the clearance band).

The reference handed to the CLF is the set-point ``(c, 0, 0)``: the paper's set-point
law, aimed at a point in sight instead of a goal behind obstacles. Where the goal is in
sight, ``c`` is the goal and the flight is the reactive controller's (in a field with no
static obstacle, from the first step). The segment to ``c`` keeps ``clearance`` of every
static shape, so the CLF never pulls the vehicle into one; moving obstacles are left to the
barriers, and a vehicle that stalls among them is handled by the planner's escape rule.
This is carrot chasing (pure pursuit with the look-ahead set by line of sight).

**Final approach** (:func:`final_approach`). Once the carrot is the goal ``g`` and the
vehicle (at ``p``, velocity ``v``) is within ``goal_approach`` (2 m) of it, the set-point
is shaped: ``c = g + k(g - p) - τv`` (``k = goal_gain`` = 1, ``τ = goal_lead`` = 1.5 s).
The CLF's error is then ``p - c = (1 + k)(p - g) + τv``: a stiffer position term and a
velocity lead, so it brakes before it coasts through the goal instead of after. Why: the
set-point CLF's min-norm answer lets the vehicle coast while ``V`` falls fast enough
(``a = 0``), so it crosses the goal region faster than ``goal_speed`` and creeps back; with
its slack cost saturated it is the critically damped ``a = -(e + 2ė)`` of time constant
1 s. The goal is still the only rest point (``p = g, v = 0`` gives ``c = g``), and the
barriers filter every command as before.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from quadcbf.planning.grid import Grid
from quadcbf.planning.grid import World
from quadcbf.planning.grid import visible

Array = NDArray[np.float64]


def samples_along(points: Array, spacing: float) -> Array:
    """Points along the polyline ``points`` (K×2) at most ``spacing`` apart, every vertex
    included, the last one last."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return pts.copy()
    pieces = []
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(float(np.linalg.norm(b - a)) / spacing)))
        pieces.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    pieces.append(pts[-1:])
    return np.vstack(pieces)


class Pursuit:
    """The carrot of one plan after another (see the module).

    ``spacing`` (m, > 0): the samples' spacing; ``window``: how many samples ahead of the
    last progress the nearest one is looked for; ``clearance`` (m): what a segment to the
    carrot keeps from the obstacles; ``step`` (m): the segment's check spacing.
    """

    def __init__(self, spacing: float, window: int, clearance: float, step: float,
                 lookahead: float = np.inf, open_clearance: float = np.inf) -> None:
        if not (np.isfinite(spacing) and spacing > 0 and window >= 1
                and np.isfinite(clearance) and clearance >= 0 and np.isfinite(step) and step > 0
                and lookahead > 0 and open_clearance >= clearance):
            raise ValueError(f"Pursuit: bad settings spacing={spacing}, window={window}, "
                             f"clearance={clearance}, step={step}, lookahead={lookahead}, "
                             f"open_clearance={open_clearance}")
        self.spacing, self.window = float(spacing), int(window)
        self.clearance, self.step = float(clearance), float(step)
        self.open_clearance = float(open_clearance)
        #: samples beyond the progress within the look-ahead
        self.reach = int(min(lookahead / spacing, 1e9))
        self.follow(np.zeros((1, 2)))

    def follow(self, points: Array) -> None:
        """Pursue a new plan (vertices ``points``), from its start."""
        self.samples = samples_along(points, self.spacing)
        self.progress = 0
        self.carrot = self.samples[-1].copy()

    def update(self, position: Array, world: World, grid: Grid | None,
               shapes: World | None = None) -> Array:
        """The carrot for the vehicle at ``position`` against ``world`` (with its ``grid``
        for the fast bounds, or ``None``: exact checks only); ``shapes``: the same shapes
        without the arena's sides, for the open-space test (``None``: no shape)."""
        q = self.samples
        ahead = q[self.progress:self.progress + self.window]
        k = self.progress = self.progress + int(np.argmin(np.linalg.norm(ahead - position,
                                                                          axis=1)))
        seen = visible(world, position, q[k:], self.clearance, self.step, grid)
        near = np.flatnonzero(seen[:self.reach + 1])
        j = k + int(near[-1]) if near.size else min(k + 1, len(q) - 1)
        far = np.flatnonzero(seen[self.reach + 1:]) + self.reach + 1
        if far.size and shapes is not None and shapes.shapes:
            far = far[visible(shapes, position, q[k + far], self.open_clearance, self.step)]
        if far.size:  # in sight through open space: farther than the look-ahead
            j = k + int(far[-1])
        self.carrot = q[j].copy()
        return self.carrot


def final_approach(carrot: Array, goal: Array, position: Array, velocity: Array,
                   gain: float, lead: float, radius: float) -> Array:
    """The set-point handed to the CLF for ``carrot``: ``carrot`` itself, except on the
    final approach (``carrot`` is ``goal`` and ``|goal - position| <= radius``), where it is
    ``goal + gain·(goal - position) - lead·velocity``. ``gain = lead = 0`` gives the
    carrot, bit for bit."""
    at_goal = bool(carrot[0] == goal[0] and carrot[1] == goal[1])
    if (at_goal and (gain > 0.0 or lead > 0.0)
            and float(np.linalg.norm(goal - position)) <= radius):
        return np.asarray(goal + gain * (goal - position) - lead * velocity, dtype=float)
    return np.array(carrot, dtype=float)
