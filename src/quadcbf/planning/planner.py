"""The planning layer: a reference that plans around the static obstacles and the predicted
paths of the moving ones, replans at its own rate, and escapes deadlocks.

:class:`PlannedReference` has ``goal`` and ``state(t)``, like every reference the
position CLF tracks (the controller writes it into its memory every step,
``ReferenceKind.EXTERNAL``). :meth:`PlannedReference.observe` gives it the vehicle's
position; :class:`~quadcbf.planning.hook.PlanningController` calls it before each control
step. The CBF-QP stays the safety filter: nothing here touches a barrier.

**Tracking.** ``tracking: pursuit`` (the default) hands the CLF a set-point: the farthest
point of the plan in sight (:mod:`quadcbf.planning.pursuit`); the moving obstacles are the
barriers' business, and no space-time check runs. ``tracking: time_law`` hands it the plan
flown in time (below).

Every ``1 / replan_hz`` seconds the planner *checks* its plan:

- **space-time check** (``time_law`` only): the plan's ``p_ref`` over the next ``horizon``
  seconds against the moving obstacles' predicted centres (their motion laws are known:
  ``ObstacleField.at(t)``); a conflict is a predicted gap below the vehicle radius + safety
  margin + ``mover_inflation``;
- **progress** (the deadlock measure): ``D(p)``, the grid cost-to-go from the vehicle's cell
  to the goal on the static field. The vehicle *stalls* when ``D`` has not fallen by
  ``stall_progress`` metres below its best value for ``stall_window`` seconds (away from
  the goal).

On a conflict (``conflict_rule: keep``, :meth:`PlannedReference._resolve_conflict`) the
plan is replaced only by a candidate that clears the movers: a different static path, a
way round the movers' predicted discs over the next 2 s (at most 1.25× the static path's
length), or the current way after a wait of 0.5, 1, 2 or 3 s (each checked over its wait
plus the horizon); else the plan stands and the barriers meet the mover. A new plan of a
moving vehicle starts at its speed (``replan_from: motion``). ``conflict_rule: latest``
is the first version: the static path started now or after a wait, then the way round,
the first free of conflicts over the horizon, else the one whose first conflict comes
latest. On a stall it *escapes*: the
disc of radius ``escape_radius`` around the plan point one metre ahead of the vehicle is
made taboo for ``escape_time`` seconds, and it replans around the taboo discs and the
movers (a different way round). A search that finds no path, or that takes longer than
``timeout`` seconds, falls back to the set-point reference (the goal), logged and counted.
Every new plan is blended into the old one over ``blend`` seconds, so ``p_ref``,
``v_ref``, ``a_ref`` stay continuous.

With ``governor`` on, the plans are laid out in the reference's own time ``τ``
(:mod:`quadcbf.planning.governor`), which runs slower than the flight's time ``t`` while
the vehicle lags: plans start, blends run and waits last in ``τ``; the space-time check
predicts ``p_ref`` at ``τ + k·0.1`` against the movers at ``t + k·0.1`` (the reference
at full rate from now on); the progress (``D``), the stall window, the check rate and the
taboo discs stay in flight time. Off, ``τ = t`` and nothing changes.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from dataclasses import field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.planning.governor import Governor
from quadcbf.planning.grid import Grid
from quadcbf.planning.grid import World
from quadcbf.planning.grid import grid_path
from quadcbf.planning.grid import path_length
from quadcbf.planning.grid import shortcut
from quadcbf.planning.pursuit import Pursuit
from quadcbf.planning.pursuit import final_approach
from quadcbf.planning.trajectory import Blend
from quadcbf.planning.trajectory import Hold
from quadcbf.planning.trajectory import Polyline
from quadcbf.planning.trajectory import SmoothPath
from quadcbf.planning.trajectory import State
from quadcbf.planning.trajectory import TimedPath
from quadcbf.world.geometry import gaps
from quadcbf.world.obstacles import Disc
from quadcbf.world.obstacles import Ellipse
from quadcbf.world.obstacles import ObstacleField

Array = NDArray[np.float64]
Plan = Polyline | SmoothPath
_WAITS = (0.5, 1.0, 2.0, 3.0)


#: ``conflict_rule: keep``: a way round the movers is a candidate only up to this many
#: times the static path's length (a longer one is a detour the barriers do better)
_DETOUR = 1.25


def _without_sides(world: World) -> World:
    """``world``'s shapes in an arena too large to matter (the open-space test of the
    pursuit looks at the obstacles, not at the sides)."""
    return World(world.shapes, world.centres, (-1e9, 1e9, -1e9, 1e9))


def _same_way(points: Array, plan_points: Array) -> bool:
    """Whether a new path from the vehicle keeps the plan's way (the same vertices after
    the first, which is where the vehicle was when each was made)."""
    return bool(len(points) == len(plan_points)
                and np.allclose(points[1:], plan_points[1:], atol=1e-6))


#: The keys of :meth:`PlannedReference.metrics` (a flight without a planner reports each as
#: ``None``, so every campaign table has the same columns).
PLANNER_METRIC_KEYS = (
    "planner_checks", "planner_replans", "planner_failures", "planner_deadlock_escapes",
    "planner_conflicts_unresolved", "planner_time_p50_ms", "planner_time_max_ms",
    "planner_path", "planner_plans", "planner_path_length_m", "planner_governor_delay_s",
    "planner_governor_max_error_m",
)


@dataclass(frozen=True)
class PlannerOptions:
    """The planner's settings (the scenario's ``planner:`` block, see the schema)."""

    resolution: float = 0.1
    inflation: float = 0.2
    replan_hz: float = 2.0
    speed: float = 0.8
    accel: float = 1.0
    horizon: float = 1.0
    mover_inflation: float = 0.2
    stall_window: float = 6.0
    stall_progress: float = 0.2
    escape_radius: float = 0.6
    escape_time: float = 6.0
    blend: float = 0.5
    timeout: float = 0.5
    time_law: str = "smooth"  # smooth (through the corners) | stop (at rest at each vertex)
    corner: float = 1.0  # m, longest corner blend (smooth)
    smooth: float = 0.4  # s, window of the speed profile's average (smooth)
    tracking: str = "pursuit"  # pursuit (the farthest plan point in sight) | time_law
    pursuit_hz: float = 20.0  # how often the pursuit's set-point is updated
    pursuit_lookahead: float = 2.0  # m along the plan, unless in sight through open space
    pursuit_open: float = 1.0  # m beyond the safe distance: open space around a sight line
    goal_lead: float = 1.5  # s: the final approach's set-point leads by the velocity
    goal_gain: float = 1.0  # the final approach's set-point lies past the goal by gain·(g - p)
    goal_approach: float = 2.0  # m from the goal: where the final approach starts
    governor: bool = True  # the reference's time slows down while the vehicle lags
    governor_error_m: float = 0.3  # m, tracking error where the reference starts to slow
    governor_stop_m: float = 1.0  # m, tracking error where the reference waits
    conflict_rule: str = "keep"  # keep (the plan stands unless a new way clears) | latest
    replan_from: str = "motion"  # motion (a replan starts at the vehicle's speed) | rest


@dataclass
class PlannerStats:
    """What the planner did in one flight (metrics: ``planner_*``)."""

    checks: int = 0
    replans: int = 0
    failures: int = 0
    escapes: int = 0
    conflicts_unresolved: int = 0
    plan_times: list[float] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)


def shortest_static_path(
    shapes: tuple[Disc | Ellipse, ...],
    centres: Array,
    arena: tuple[float, float, float, float],
    start: Array,
    goal: Array,
    clearance: float,
    resolution: float = 0.05,
) -> Array | None:
    """The shortest path keeping ``clearance`` of the static shapes and the sides (fine
    grid + true-geometry shortcutting); ``None``: none at this resolution."""
    world = World(tuple(shapes), np.asarray(centres, float).reshape(-1, 2), arena)
    grid = Grid(world, resolution, clearance)
    f = grid.cost_to_go(np.asarray(goal, float))
    if f is None:
        return None
    path = grid_path(grid, f, np.asarray(start, float), np.asarray(goal, float))
    if path is None:
        return None
    return shortcut(world, path, clearance, resolution / 4, grid)


class PlannedReference:
    """The planning layer as a reference (``goal``, ``state(t)``) over a known world."""

    def __init__(
        self,
        start: Array,
        goal: Array,
        obstacles: ObstacleField,
        arena: tuple[float, float, float, float],
        vehicle_radius: float,
        safety_margin: float,
        options: PlannerOptions | None = None,
    ) -> None:
        self.start = np.asarray(start, dtype=float).copy()
        self.goal = np.asarray(goal, dtype=float).copy()
        self.field = obstacles
        self.options = options or PlannerOptions()
        o = self.options
        for name, value, allowed in (("tracking", o.tracking, ("pursuit", "time_law")),
                                     ("conflict_rule", o.conflict_rule, ("keep", "latest")),
                                     ("replan_from", o.replan_from, ("motion", "rest")),
                                     ("time_law", o.time_law, ("smooth", "stop"))):
            if value not in allowed:
                raise QuadcbfError(f"planner.{name}: must be one of {', '.join(allowed)}, "
                                   f"got {value!r}")
        for name in ("goal_lead", "goal_gain", "goal_approach"):
            number = getattr(o, name)
            if not (np.isfinite(number) and number >= 0.0):
                raise QuadcbfError(f"planner.{name}: must be a finite number >= 0, got {number!r}")
        self.safe = vehicle_radius + safety_margin
        snap0 = obstacles.at(0.0)
        statics = [j for j, ob in enumerate(obstacles.obstacles) if ob.is_static]
        self.movers = [j for j, ob in enumerate(obstacles.obstacles) if not ob.is_static]
        self.mover_shapes = tuple(obstacles.obstacles[j].geometry for j in self.movers)
        self.mover_bounds = np.array([s.bound for s in self.mover_shapes])
        self.world = World(
            tuple(obstacles.obstacles[j].geometry for j in statics),
            snap0.position[statics].reshape(-1, 2),
            arena,
        )
        self.shapes_only = _without_sides(self.world)
        self.clearance = self.safe + o.inflation
        self.grid = Grid(self.world, o.resolution, self.clearance)
        self.cost = self.grid.cost_to_go(self.goal)
        self.stats = PlannerStats()
        self.pursuit = (
            Pursuit(0.25, 8, self.safe + 0.5 * o.inflation, o.resolution / 3,
                    o.pursuit_lookahead, self.safe + o.pursuit_open)
            if o.tracking == "pursuit" else None
        )
        self.governor = (
            Governor(o.governor_error_m, o.governor_stop_m)
            if o.governor and self.pursuit is None else None
        )
        self.reset()

    # -- the reference ------------------------------------------------------------------
    def reset(self) -> None:
        """Start a new flight: forget the plan and the statistics."""
        self.stats = PlannerStats()
        self.current: TimedPath | None = None
        self.plan: Plan | None = None
        self.next_check = -np.inf
        self.best_progress = np.inf
        self.t_progress = 0.0
        self.taboo: list[tuple[Array, float]] = []  # (centre, until)
        self.last_position = self.start.copy()
        self.last_velocity = np.zeros(2)
        self.next_carrot = -np.inf
        if self.governor is not None:
            self.governor.reset(0.0)

    def state(self, t: float) -> tuple[Array, Array, Array]:
        """``(p_ref, v_ref, a_ref)`` at ``t`` (plans from the start if not yet done); with
        the governor, the plan at the reference's time ``τ(t)``, chain rule applied."""
        if self.current is None:
            self._replan(float(t), self.last_position, "initial")
        if self.pursuit is not None:
            if self.next_carrot == -np.inf:  # not yet observed: aim from the start
                self._pursue(float(t), self.last_position)
            o = self.options
            set_point = final_approach(self.pursuit.carrot, self.goal, self.last_position,
                                       self.last_velocity, o.goal_gain, o.goal_lead,
                                       o.goal_approach)
            return set_point, np.zeros(2), np.zeros(2)
        if self.governor is not None:
            return self.governor.state(float(t), self._law)
        return self._law(float(t))

    def _law(self, clock: float) -> State:
        """The current plan (or blend) at its own time ``clock``: ``(P, P', P'')``."""
        assert self.current is not None
        if isinstance(self.current, Blend) and clock >= self.current.t_end:
            self.current = self.current.new
        return self.current.state(clock)

    def _clock(self, t: float) -> float:
        """The reference's own time at flight time ``t`` (``t`` without the governor)."""
        return t if self.governor is None else self.governor.clock(t)[0]

    def observe(self, t: float, state: Array) -> None:
        """The vehicle's state at ``t``: checks the plan when a check is due, then (with
        the governor) advances the reference's clock and sets its rate from the lag."""
        p = np.array([state[0], state[2]], dtype=float)
        self.last_position = p
        self.last_velocity = np.array([state[1], state[3]], dtype=float)
        self._check(t, p)
        if self.pursuit is not None and t + 1e-9 >= self.next_carrot:
            self._pursue(t, p)
        if self.governor is not None:
            self.governor.observe(t, p, self.last_velocity, self._law)

    def _check(self, t: float, p: Array) -> None:
        """The periodic check: progress (stall → escape), then conflicts (→ replan)."""
        if t + 1e-9 < self.next_check:
            return
        self.next_check = t + 1.0 / self.options.replan_hz
        self.stats.checks += 1
        if self.current is None:
            self._replan(t, p, "initial")
            return
        progress = self.progress(p)
        if progress < self.best_progress - self.options.stall_progress:
            self.best_progress, self.t_progress = progress, t
        near_goal = np.linalg.norm(p - self.goal) < 2.0 * self.safe
        if not near_goal and t - self.t_progress > self.options.stall_window:
            self._escape(t, p)
            return
        if self.plan is not None and self.movers and self.pursuit is None:
            first = self._first_conflict(self.plan, t)
            if first < np.inf:
                if self.options.conflict_rule == "keep":
                    self._resolve_conflict(t, p)
                else:
                    self._replan(t, p, "conflict")

    def progress(self, p: Array) -> float:
        """``D(p)``: grid cost-to-go from ``p``'s cell to the goal on the static field
        (``inf`` if the cell is cut off)."""
        if self.cost is None:
            return float(np.linalg.norm(p - self.goal))
        cell = self.grid.nearest_free(p)
        return float(self.cost[0][cell]) if cell is not None else float("inf")

    # -- planning -----------------------------------------------------------------------
    def _predicted(self, t: float, span: float | None = None) -> tuple[Array, Array, Array]:
        """Times over ``span`` s (default: the horizon) and the movers' predicted centres
        (T×M each axis)."""
        times = t + np.arange(0.0, (self.options.horizon if span is None else span) + 1e-9, 0.1)
        cy = np.zeros((len(times), len(self.movers)))
        cz = np.zeros_like(cy)
        for k, tk in enumerate(times):
            pos = self.field.at(float(tk)).position[self.movers]
            cy[k], cz[k] = pos[:, 0], pos[:, 1]
        return times, cy, cz

    def _resolve_conflict(self, t: float, p: Array) -> None:
        """A conflict under ``conflict_rule: keep``: the first candidate that clears the
        movers replaces the plan: a static path other than the current one, a way round
        the movers' predicted discs, then the current way after a wait of 0.5, 1, 2 or
        3 s, each checked over its wait plus ``horizon``. The current way re-timed from
        now is not a candidate (a restart only slows the vehicle: what the barriers do
        anyway). If none clears, the plan stands, the barriers meet the mover, and the
        conflict is counted as unresolved."""
        assert self.plan is not None
        started = time.perf_counter()
        now = self._clock(t)
        pred = self._predicted(t, self.options.horizon + _WAITS[-1])

        def clears(plan: Plan, wait: float = 0.0) -> bool:
            return self._first_conflict(plan, t, pred, self.options.horizon + wait) == np.inf

        chosen: Plan | None = None
        static = self._search(None, p)
        if static is not None and not _same_way(static, self.plan.points):
            first = self._timed(static, now)
            chosen = first if clears(first) else None
        if chosen is None:  # (the candidates are built only when they are needed)
            around = self._search(self._mover_world(t, []), p)
            if (around is not None and not _same_way(around, self.plan.points)
                    and (static is None
                         or path_length(around) <= _DETOUR * path_length(static))):
                way = self._timed(around, now)
                chosen = way if clears(way) else None
        if chosen is None and static is not None:
            waiting = self._timed(static, now, at_rest=True)
            chosen = next((later for w in _WAITS
                           if clears(later := self._later(waiting, now + w), w)), None)
        elapsed = time.perf_counter() - started
        self.stats.plan_times.append(elapsed)
        if elapsed > self.options.timeout:  # as any replan: the set-point, counted
            self._fail(t, "conflict", f"timeout ({elapsed:.3f} s)")
        elif chosen is None:
            self.stats.conflicts_unresolved += 1
            self.stats.events.append({"t": t, "kind": "kept", "reason": "conflict"})
        else:
            self._adopt(t, "conflict", chosen)

    def _fail(self, t: float, reason: str, why: str) -> None:
        """A failed replan: the set-point reference (the goal), logged and counted."""
        self.stats.failures += 1
        self.stats.events.append({"t": t, "kind": "failure", "reason": reason, "why": why})
        self._switch(t, Hold(self.goal), None)

    def _adopt(self, t: float, reason: str, chosen: Plan) -> None:
        """Fly ``chosen`` from ``t`` on, logged and counted as a replan for ``reason``."""
        self.stats.replans += 1
        self.stats.events.append({
            "t": t, "kind": reason, "start_time": chosen.t0,
            "path": chosen.points.round(4).tolist(),
        })
        self._switch(t, chosen, chosen)

    def _first_conflict(self, path: TimedPath, t: float, pred: Any = None,
                        window: float | None = None) -> float:
        """Time of the plan's first predicted conflict with a mover within ``window``
        seconds (default ``horizon``; ``inf``: none)."""
        if not self.movers:
            return float("inf")
        times, cy, cz = pred if pred is not None else self._predicted(t)
        # the plan's own clock: τ + k·0.1 with the governor (the reference at full rate)
        clock = times if self.governor is None else times + (self._clock(t) - t)
        sample = getattr(path, "sample", None)
        p = sample(clock) if sample is not None else np.array(
            [path.state(float(tk))[0] for tk in clock])
        g = gaps(self.mover_shapes, cy, cz, p[:, 0], p[:, 1], self.safe)
        bad = np.flatnonzero(g.min(axis=1) < self.options.mover_inflation)
        bad = bad[times[bad] > t + 0.2]  # the first instants are the CBF's business
        if window is not None:
            bad = bad[times[bad] <= t + window + 1e-9]
        return float(times[bad[0]]) if bad.size else float("inf")

    def _search(self, extra: tuple[World, Array, Array] | None, p: Array) -> Array | None:
        """A shortcut path from ``p`` to the goal (``None``: no path); ``extra``: ``None``
        for the static field (cost-to-go reused), else ``(world, centres, radii)``: the
        static field plus discs, whose grid is the static one with the discs stamped in
        (:meth:`Grid.with_discs`) and searched anew."""
        if extra is None:
            grid, cost = self.grid, self.cost
            base = self.world
        else:
            base, centres, radii = extra
            grid = self.grid.with_discs(base, centres, radii)
            cost = grid.cost_to_go(self.goal)
        if cost is None:
            return None
        path = grid_path(grid, cost, p, self.goal)
        if path is None:
            return None
        return shortcut(base, path, self.clearance, self.options.resolution / 3, grid)

    def _mover_world(self, t: float, extra: list[Array]) -> tuple[World, Array, Array]:
        """The static field plus the movers' predicted discs over the next 2 s and the
        ``extra`` (taboo) discs: ``(world, disc centres, disc radii)``."""
        centres, radii = [], []
        for tk in np.arange(0.0, 2.01, 0.5):
            centres.append(self.field.at(t + float(tk)).position[self.movers])
            radii.append(self.mover_bounds + self.options.mover_inflation)
        for c in extra:
            centres.append(np.asarray(c, float).reshape(1, 2))
            radii.append(np.array([self.options.escape_radius]))
        return self._with_discs(np.vstack(centres), np.concatenate(radii))

    def _with_discs(self, centres: Array, radii: Array) -> tuple[World, Array, Array]:
        world = World(
            self.world.shapes + tuple(Disc(float(r)) for r in radii),
            np.vstack([self.world.centres.reshape(-1, 2), centres]),
            self.world.arena,
        )
        return world, centres, radii

    def _replan(self, t: float, p: Array, reason: str, taboo: list[Array] | None = None) -> None:
        started = time.perf_counter()
        o = self.options
        now = self._clock(t)  # where the new plan starts on the reference's clock
        candidates: list[Plan] = []
        pred = self._predicted(t) if self.movers else None
        chosen: Plan | None = None
        best, best_at = None, -np.inf
        if taboo is None:
            static = self._search(None, p)
            if static is not None:
                first = self._timed(static, now)
                if self._first_conflict(first, t, pred) == np.inf:
                    chosen = first
                candidates.append(first)
        if chosen is None and (self.movers or taboo):
            around = self._search(self._mover_world(t, taboo or []) if self.movers else
                                  self._taboo_world(taboo or []), p)
            if around is not None:
                candidates.append(self._timed(around, now))
            if taboo is None and candidates:
                candidates += [self._later(candidates[0], now + w) for w in _WAITS]
            for c in candidates:
                at = self._first_conflict(c, t, pred)
                if at == np.inf:
                    chosen = c
                    break
                if at > best_at:
                    best, best_at = c, at
            if chosen is None and best is not None:
                chosen = best
                self.stats.conflicts_unresolved += 1
        if chosen is None and taboo is not None:
            static = self._search(None, p)  # no way round the taboo: the static path
            chosen = self._timed(static, now) if static is not None else None
        elapsed = time.perf_counter() - started
        self.stats.plan_times.append(elapsed)
        if chosen is None or elapsed > o.timeout:
            self._fail(t, reason, "no path" if chosen is None else f"timeout ({elapsed:.3f} s)")
            return
        self._adopt(t, reason, chosen)

    def _timed(self, points: Array, t0: float, at_rest: bool = False) -> Plan:
        """The time law over a shortcut path: through the corners (``smooth``, the blends
        checked against the static field at the safe distance + half the inflation) or at
        rest at every vertex (``stop``). A smooth path starts at the vehicle's speed along
        its first leg (``replan_from: motion``, unless ``at_rest``), else from rest."""
        o = self.options
        if o.time_law == "stop":
            return Polyline(points, t0, o.speed, o.accel)
        start_speed = 0.0
        if o.replan_from == "motion" and not at_rest and len(points) > 1:
            leg = np.asarray(points[1], float) - np.asarray(points[0], float)
            norm = float(np.hypot(leg[0], leg[1]))
            if norm > 1e-9:
                start_speed = max(0.0, float(self.last_velocity @ leg) / norm)
        return SmoothPath(points, t0, o.speed, o.accel, corner=o.corner, smooth=o.smooth,
                          world=self.world, clearance=self.safe + 0.5 * o.inflation,
                          start_speed=start_speed)

    def _later(self, plan: Plan, t0: float) -> Plan:
        """``plan`` started at ``t0`` instead, from rest (the same geometry and time law:
        the vehicle waits there for the gap)."""
        if isinstance(plan, SmoothPath) and plan.start_speed == 0.0:
            return plan.shifted(t0)
        return self._timed(plan.points, t0, at_rest=True)

    def _taboo_world(self, taboo: list[Array]) -> tuple[World, Array, Array]:
        c = np.asarray(taboo, float).reshape(-1, 2)
        return self._with_discs(c, np.full(len(c), self.options.escape_radius))

    def _switch(self, t: float, new: TimedPath, plan: Plan | None) -> None:
        if self.pursuit is not None and plan is not None:
            self.pursuit.follow(plan.points)
            self.next_carrot = -np.inf if self.current is None else t  # aim at once
        old = self.current if self.current is not None else Hold(self.last_position)
        now = self._clock(t)
        self.current = Blend(old, new, now, self.options.blend) if self.options.blend > 0 else new
        self.plan = plan
        self.best_progress = self.progress(self.last_position)
        self.t_progress = t

    def _escape(self, t: float, p: Array) -> None:
        """The escape rule: make the plan's next metre taboo and go another way round."""
        self.stats.escapes += 1
        self.taboo = [(c, until) for c, until in self.taboo if until > t]
        ahead = self._ahead(p, 1.0)
        if ahead is not None and np.linalg.norm(ahead - p) > self.options.escape_radius:
            self.taboo.append((ahead, t + self.options.escape_time))
        elif ahead is not None:
            # too close to the vehicle to block: block the point just beyond the disc
            d = (ahead - p) / max(float(np.linalg.norm(ahead - p)), 1e-9)
            self.taboo.append((p + d * (self.options.escape_radius + 0.3),
                               t + self.options.escape_time))
        self.stats.events.append({"t": t, "kind": "escape", "taboo": [
            c.round(3).tolist() for c, _ in self.taboo]})
        self._replan(t, p, "escape", [c for c, _ in self.taboo])

    def _pursue(self, t: float, p: Array) -> None:
        """Aim the pursuit from ``p`` (the set-point ``goal`` after a failure), against the
        static field and the taboo discs alive at ``t``."""
        assert self.pursuit is not None
        self.next_carrot = t + 1.0 / self.options.pursuit_hz
        if self.plan is None:
            self.pursuit.carrot = self.goal.copy()
            return
        taboo = [c for c, until in self.taboo if until > t]
        if taboo:  # the static grid does not know the taboo discs: exact checks
            world = self._taboo_world(taboo)[0]
            self.pursuit.update(p, world, None, _without_sides(world))
        else:
            self.pursuit.update(p, self.world, self.grid, self.shapes_only)

    def _ahead(self, p: Array, distance: float) -> Array | None:
        """The point ``distance`` metres along the current plan past its point nearest
        ``p`` (``None``: no plan)."""
        if self.plan is None:
            return None
        pts = self.plan.points
        dense = np.vstack([
            a + np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / 0.05)))[:, None] * (b - a)
            for a, b in itertools.pairwise(pts)
        ]) if len(pts) > 1 else pts
        k = int(np.argmin(np.linalg.norm(dense - p, axis=1)))
        run = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense[k:], axis=0), axis=1))])
        m = int(np.searchsorted(run, distance))
        return dense[min(k + m, len(dense) - 1)].copy()

    # -- reports ------------------------------------------------------------------------
    def metrics(self) -> dict[str, Any]:
        """The planner's counters (``planner_*`` metrics) and the last plan's vertices."""
        s, g = self.stats, self.governor
        times = np.array(s.plan_times) if s.plan_times else np.zeros(0)
        return {
            "planner_checks": s.checks,
            "planner_replans": s.replans,
            "planner_failures": s.failures,
            "planner_deadlock_escapes": s.escapes,
            "planner_conflicts_unresolved": s.conflicts_unresolved,
            "planner_time_p50_ms": float(np.median(times) * 1e3) if times.size else None,
            "planner_time_max_ms": float(times.max() * 1e3) if times.size else None,
            "planner_path": None if self.plan is None else self.plan.points.round(4).tolist(),
            "planner_plans": [
                {"t": e["t"], "kind": e["kind"], "path": e["path"]}
                for e in s.events if "path" in e
            ],
            "planner_path_length_m": None if self.plan is None else path_length(self.plan.points),
            "planner_governor_delay_s": None if g is None else g.delay,
            "planner_governor_max_error_m": None if g is None else g.max_error,
        }
