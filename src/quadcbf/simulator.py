"""The simulator: the only place where time advances (the ``python`` engine).

At each attitude-loop tick ``t_k = k / f_att`` it samples the true obstacles, asks the
controller for ``u`` (the controller runs its position layer at its own rate), applies the
rotor limits, logs the row, checks the stop conditions on the true geometry, and integrates
the plant over the tick with ``plant_substeps`` RK4 steps, ``u`` held constant. Every one
of these is a kernel of :mod:`quadcbf.kernels` (the compiled engine,
:func:`quadcbf.kernels.flight.fly`, runs the same sequence in one compiled loop); this loop
takes any controller with ``reset``/``step``, any motion model and any reference.

Stop conditions, in order: a non-finite state, a collision (the vehicle's disc of radius
``r_v`` overlaps an obstacle's true shape, or leaves the arena), the goal reached
(``|p - goal| <= tolerance`` and ``|v| <= speed tolerance``, if ``stop_at_goal``), the time
limit.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers.hierarchical import Command
from quadcbf.kernels.flight import FLYING
from quadcbf.kernels.flight import WHOLE_TABLE
from quadcbf.kernels.flight import goal_reached
from quadcbf.kernels.flight import settle
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import Outcome as OutcomeCode
from quadcbf.kernels.motion import finite_table
from quadcbf.kernels.plant import finite_state
from quadcbf.kernels.plant import integrate
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.results.log import RunLog
from quadcbf.settings import Rates
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleField
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

WALL_NAMES = ("wall_left", "wall_right", "ground", "ceiling")


class Outcome(StrEnum):
    """Why a simulation stopped (the names of :class:`quadcbf.kernels.layout.Outcome`)."""

    GOAL_REACHED = "goal_reached"
    COLLISION = "collision"
    TIME_LIMIT = "time_limit"
    NON_FINITE = "non_finite"

    @classmethod
    def of(cls, code: int) -> Outcome:
        """The outcome of a kernel's outcome code."""
        return cls[OutcomeCode(code).name]


def hit_name(kind: int, index: int) -> str:
    """``obstacle[j]``, a side of the arena, or ``""`` for no collision."""
    if kind == Hit.OBSTACLE:
        return f"obstacle[{index}]"
    if kind == Hit.WALL:
        return WALL_NAMES[index]
    return ""


def world_array(arena: Arena, radius: float, goal: GoalTest, stop_at_goal: bool) -> Array:
    """The world as :func:`quadcbf.kernels.flight.settle` takes it."""
    return np.array([
        arena.y_min, arena.y_max, arena.z_min, arena.z_max, radius, *goal.packed,
        1.0 if stop_at_goal else 0.0,
    ])


class Controller(Protocol):
    """What the simulator needs of a controller."""

    def reset(self) -> None:
        """Start a new flight."""
        ...

    def step(self, t: float, state: Array, obstacles: ObstacleSnapshot) -> Command:
        """The command at time ``t``."""
        ...


@dataclass(frozen=True)
class GoalTest:
    """The goal region: within ``tolerance`` m of ``position`` at under ``speed`` m/s."""

    position: Array
    tolerance: float = 0.05
    speed: float = 0.1

    @property
    def packed(self) -> Array:
        """``(y, z, tolerance², speed²)``, as the kernels take it."""
        return np.array(
            [self.position[0], self.position[1], self.tolerance**2, self.speed**2], dtype=float
        )

    def reached(self, state: Array) -> bool:
        """Whether ``state`` is inside the goal region."""
        return bool(goal_reached(np.asarray(state, dtype=float), self.packed))


@dataclass
class SimulationResult:
    """The log of a flight and why it stopped."""

    log: RunLog
    outcome: Outcome
    t_end: float
    collided_with: str = ""
    engine: str = "python"


@dataclass
class FlightTicks:
    """The ticks of a flight loop, ``(k, t = k·dt, the obstacles at t)``, for as long as the
    loop asks (it stops on its own outcome) or until the first tick at which the true state
    ``x`` (the loop's own array, read at each tick) or the obstacles are not finite: the
    first stop condition, so a loop that runs out of ticks stopped as
    :attr:`Outcome.NON_FINITE`. ``k`` is the last tick reached; ``progress`` hears the time
    about 100 times over the ``n_ticks`` of a flight."""

    n_ticks: int
    dt: float
    obstacles: ObstacleField
    x: Array
    progress: Callable[[float], None] | None
    k: int = 0

    def __iter__(self) -> Iterator[tuple[int, float, ObstacleSnapshot]]:
        every = max(self.n_ticks // 100, 1)
        for k in itertools.count():
            self.k = k
            if self.progress is not None and k % every == 0:
                self.progress(k * self.dt)
            t = k * self.dt
            snap = self.obstacles.at(t)
            if not (finite_state(self.x) and finite_table(snap.table)):
                return
            yield k, t, snap


#: the outcome, hit kind and hit index of a flight stopped by a non-finite value
NON_FINITE_STOP = (OutcomeCode.NON_FINITE, Hit.NONE, -1)


class Simulator:
    """Closes the loop between a plant, a world and a controller (module docstring)."""

    def __init__(
        self,
        plant: PlanarQuadrotor,
        arena: Arena,
        obstacles: ObstacleField,
        controller: Controller,
        rates: Rates,
        duration: float,
        goal: GoalTest,
        stop_at_goal: bool = True,
        obstacle_columns: bool = True,
    ) -> None:
        self.plant = plant
        self.arena = arena
        self.obstacles = obstacles
        self.controller = controller
        self.rates = rates
        self.duration = duration
        self.goal = goal
        self.stop_at_goal = stop_at_goal
        #: whether the log keeps the per-obstacle columns (``obs_y``, ``obs_z``,
        #: ``h_obstacle``; :func:`quadcbf.results.log.logged_obstacles`): off for a flight
        #: whose log is not kept, since the metrics read the logged true-geometry clearance
        self.obstacle_columns = obstacle_columns
        self.radius = plant.params.collision_radius

    def run(self, x0: Array, progress: Callable[[float], None] | None = None) -> SimulationResult:
        """Fly from ``x0`` until a stop condition holds; returns the log and the outcome.

        ``progress``, if given, is called with the simulated time about 100 times a flight.
        """
        dt = 1.0 / self.rates.attitude
        n_ticks = round(self.duration * self.rates.attitude)
        log = RunLog.recorder(n_ticks + 1, len(self.obstacles), self.obstacle_columns)
        plant = self.plant.packed
        world = world_array(self.arena, self.radius, self.goal, self.stop_at_goal)
        self.controller.reset()
        x = np.array(x0, dtype=float)
        clock = FlightTicks(n_ticks, dt, self.obstacles, x, progress)
        for k, t, snap in clock:
            cmd = self.controller.step(t, x, snap)
            u1, u2, outcome, hit, hit_index = settle(
                k, n_ticks, t, x, cmd.memory, cmd.step_time, plant, snap.table, cmd.values,
                world, log.arrays, *WHOLE_TABLE,
            )
            log.length = k + 1
            if outcome != FLYING:
                break
            integrate(x, u1, u2, dt / self.rates.plant_substeps, self.rates.plant_substeps, plant)
        else:  # the clock stopped at a non-finite true state or obstacle
            outcome, hit, hit_index = NON_FINITE_STOP
        return SimulationResult(
            log=log.finish(),
            outcome=Outcome.of(int(outcome)),
            t_end=clock.k * dt,
            collided_with=hit_name(int(hit), int(hit_index)),
        )
