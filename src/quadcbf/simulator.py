"""The simulator: the only place where time advances.

At each attitude-loop tick ``t_k = k / f_att`` it samples the true obstacles, asks the
controller for ``u`` (the controller runs its position layer at its own rate), applies the
rotor limits, logs the row, checks the stop conditions on the true geometry, and integrates
the plant over the tick with ``plant_substeps`` RK4 steps, ``u`` held constant.

Stop conditions, in order: a non-finite state, a collision (the vehicle's disc of radius
``r_v`` overlaps an obstacle, ``|p - o| < r_o + r_v``, or leaves the arena), the goal reached
(``|p - goal| <= tolerance`` and ``|v| <= speed tolerance``, if ``stop_at_goal``), the time
limit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers.hierarchical import Command
from quadcbf.model.integrators import rk4_step
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.results.log import RunLog
from quadcbf.settings import Rates
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleField, ObstacleSnapshot

Array = NDArray[np.float64]


class Outcome(StrEnum):
    """Why a simulation stopped."""

    GOAL_REACHED = "goal_reached"
    COLLISION = "collision"
    TIME_LIMIT = "time_limit"
    NON_FINITE = "non_finite"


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

    def reached(self, state: Array) -> bool:
        """Whether ``state`` is inside the goal region."""
        dy = state[0] - self.position[0]
        dz = state[2] - self.position[1]
        return bool(
            dy * dy + dz * dz <= self.tolerance**2
            and state[1] ** 2 + state[3] ** 2 <= self.speed**2
        )


@dataclass
class SimulationResult:
    """The log of a flight and why it stopped."""

    log: RunLog
    outcome: Outcome
    t_end: float
    collided_with: str = ""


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
    ) -> None:
        self.plant = plant
        self.arena = arena
        self.obstacles = obstacles
        self.controller = controller
        self.rates = rates
        self.duration = duration
        self.goal = goal
        self.stop_at_goal = stop_at_goal
        self.radius = plant.params.collision_radius

    def _collision(self, state: Array, snap: ObstacleSnapshot) -> str:
        p = np.array([state[0], state[2]])
        if snap.count:
            d = np.linalg.norm(snap.position - p[None, :], axis=1) - snap.radius - self.radius
            j = int(np.argmin(d))
            if d[j] < 0.0:
                return f"obstacle[{j}]"
        walls = self.arena.wall_distances(p) - self.radius
        if np.any(walls < 0.0):
            return ("wall_left", "wall_right", "ground", "ceiling")[int(np.argmin(walls))]
        return ""

    def run(self, x0: Array, progress: Callable[[float], None] | None = None) -> SimulationResult:
        """Fly from ``x0`` until a stop condition holds; returns the log and the outcome.

        ``progress``, if given, is called with the simulated time about 100 times a flight.
        """
        dt = 1.0 / self.rates.attitude
        sub = self.rates.plant_substeps
        h = dt / sub
        n_ticks = round(self.duration * self.rates.attitude)
        log = RunLog(n_ticks + 1, len(self.obstacles))
        cols = log.columns
        self.controller.reset()
        x = np.asarray(x0, dtype=float).copy()
        outcome = Outcome.TIME_LIMIT
        hit = ""
        k = 0
        every = max(n_ticks // 100, 1)
        while True:
            if progress is not None and k % every == 0:
                progress(k * dt)
            t = k * dt
            snap = self.obstacles.at(t)
            if not np.all(np.isfinite(x)):
                outcome = Outcome.NON_FINITE
                break
            cmd = self.controller.step(t, x, snap)
            u, saturated = self.plant.saturate(cmd.u)
            self._record(cols, k, t, x, u, cmd, saturated, snap)
            log.length = k + 1
            hit = self._collision(x, snap)
            if hit:
                outcome = Outcome.COLLISION
                break
            if self.stop_at_goal and self.goal.reached(x):
                outcome = Outcome.GOAL_REACHED
                break
            if k >= n_ticks:
                break
            for _ in range(sub):
                x = rk4_step(self.plant.dynamics, x, u, h)
            k += 1
        return SimulationResult(log=log, outcome=outcome, t_end=k * dt, collided_with=hit)

    @staticmethod
    def _record(
        cols: dict[str, NDArray[np.generic]],
        k: int,
        t: float,
        x: Array,
        u: Array,
        cmd: Command,
        saturated: bool,
        snap: ObstacleSnapshot,
    ) -> None:
        pd, ad = cmd.position, cmd.attitude
        cols["t"][k] = t
        cols["y"][k], cols["vy"][k], cols["z"][k] = x[0], x[1], x[2]
        cols["vz"][k], cols["phi"][k], cols["omega"][k] = x[3], x[4], x[5]
        cols["u1"][k], cols["u2"][k] = u[0], u[1]
        cols["u1_cmd"][k], cols["u2_cmd"][k] = cmd.u[0], cmd.u[1]
        cols["saturated"][k] = saturated
        cols["u1d"][k], cols["phi_d"][k] = cmd.u1d, cmd.phi_d
        cols["a_y"][k], cols["a_z"][k] = cmd.a[0], cmd.a[1]
        cols["V_p"][k], cols["V_o"][k] = pd.V, ad.V
        cols["delta_p_clf"][k], cols["delta_p_cbf"][k] = pd.clf_slack, pd.cbf_slack
        cols["delta_o_clf"][k], cols["delta_o_cbf"][k] = ad.clf_slack, ad.cbf_slack
        cols["status_p"][k], cols["status_o"][k] = int(pd.status), int(ad.status)
        cols["fallback_p"][k], cols["fallback_o"][k] = int(pd.fallback), int(ad.fallback)
        cols["position_updated"][k] = cmd.position_updated
        cols["n_active_p"][k] = len(pd.active_codes)
        cols["solve_time_p"][k] = pd.solve_time if cmd.position_updated else np.nan
        cols["solve_time_o"][k] = ad.solve_time
        cols["step_time"][k] = cmd.step_time
        cols["h_tilt"][k] = ad.tilt_h
        if snap.count:
            cols["obs_y"][k] = snap.position[:, 0]
            cols["obs_z"][k] = snap.position[:, 1]
            cols["h_obstacle"][k] = cmd.h_obstacle
        cols["h_wall"][k] = cmd.h_wall
