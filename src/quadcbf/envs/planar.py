"""A Gymnasium environment: fly the planar quadrotor to the goal through a scenario's field.

**Action** ``Box(-1, 1, (2,))``: a nominal virtual acceleration ``a_nom = action ·
action_scale`` (m/s², net of gravity: ``0`` is a hover). With ``filter=True`` (the default)
it goes through the :class:`~quadcbf.filter.SafetyFilter` (every obstacle and wall HOCBF,
tilt and thrust bounds) before the attitude layer turns it into rotor inputs; with
``filter=False`` the same layers track it with no barrier at all.

One environment step is ``frame_skip`` position periods (``1 / rates.position`` s each):
the (filtered) acceleration is held while the attitude layer runs at ``rates.attitude`` Hz
and the plant is integrated with RK4, exactly as in a flight (rotor saturation included).

**Observation** ``Box(-inf, inf, (8 + 7 · max_obstacles,), float32)``: the state
``[y, ẏ, z, ż, φ, φ̇]``, the goal relative to the vehicle ``(goal - p)``, then for each of
the ``max_obstacles`` nearest obstacles (by true gap) ``(o - p, ȯ - v, bounding radius, true
gap, 1)``; missing obstacles are rows of zeros (the last entry, 1 or 0, says which rows are
real).

**Reward**: the progress to the goal, ``|p_prev - goal| - |p - goal|`` (m), plus
``goal_bonus`` on reaching the goal and minus ``collision_penalty`` on a collision.

**Termination**: a collision (the vehicle's disc overlaps an obstacle's true shape or
leaves the arena: :func:`quadcbf.kernels.barriers.collision`), the goal reached (the
scenario's tolerances), or a non-finite state. **Truncation**: the scenario's duration.

**info**: ``t``, ``intervened`` (the position layer changed the action: with
``filter=False`` only the tilt and thrust bounds can), ``correction``
(``|a - a_nom|``), ``slack``, ``fallback``, ``qp_status``, ``a_safe``, ``clearance`` (the
true smallest gap to an obstacle or wall, m), ``outcome`` and ``collided_with``.

``scenario``: a built-in name, a YAML path or a :class:`~quadcbf.scenarios.Scenario`;
``random_obstacles``: a random field (a :class:`~quadcbf.scenarios.RandomField` or its
mapping, e.g. ``{"kind": "dense", "count": 8}``) that replaces the scenario's; a field is
drawn anew at each reset, from the reset's seed.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers import SetPoint
from quadcbf.errors import QuadcbfError
from quadcbf.filter import SafetyFilter
from quadcbf.kernels.barriers import collision
from quadcbf.kernels.barriers import shape_gap
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import State
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.scenarios import RandomField
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_obstacles
from quadcbf.simulator import GoalTest
from quadcbf.simulator import hit_name
from quadcbf.world.obstacles import ObstacleField
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

OBSTACLE_FEATURES = 7


def _unfiltered(scenario: Scenario) -> Any:
    """The scenario's controller settings with every barrier taken out."""
    c = scenario.controller
    return c.model_copy(
        update={
            "position": c.position.model_copy(
                update={"obstacle_barrier": "none", "wall_barrier": False}
            ),
            "attitude": c.attitude.model_copy(update={"obstacle_barrier": False}),
        }
    )


class QuadcbfEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """The planar quadrotor among obstacles (module docstring)."""

    metadata = {"render_modes": []}  # noqa: RUF012 (gymnasium's class attribute)

    def __init__(
        self,
        scenario: str | Scenario = "dense6",
        random_obstacles: RandomField | dict[str, Any] | None = None,
        filter: bool = True,
        action_scale: float = 5.0,
        frame_skip: int = 1,
        max_obstacles: int = 16,
        goal_bonus: float = 10.0,
        collision_penalty: float = 10.0,
        duration: float | None = None,
    ) -> None:
        super().__init__()
        base = load_scenario(scenario) if isinstance(scenario, str) else scenario
        if not isinstance(base, Scenario):
            raise QuadcbfError(
                f"scenario: expected a name, a path or a Scenario, got {type(scenario).__name__}"
            )
        if random_obstacles is not None:
            field = (
                random_obstacles
                if isinstance(random_obstacles, RandomField)
                else RandomField.model_validate(random_obstacles)
            )
            base = base.model_copy(update={"random_obstacles": field, "obstacles": []})
        if duration is not None:
            if not (math.isfinite(duration) and duration > 0):
                raise QuadcbfError(f"duration: must be finite and positive, got {duration}")
            base = base.model_copy(update={"duration": float(duration)})
        if not (math.isfinite(action_scale) and action_scale > 0):
            raise QuadcbfError(f"action_scale: must be finite and positive, got {action_scale}")
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise QuadcbfError(f"frame_skip: must be a whole number >= 1, got {frame_skip}")
        if int(max_obstacles) != max_obstacles or max_obstacles < 0:
            raise QuadcbfError(f"max_obstacles: must be a whole number >= 0, got {max_obstacles}")
        self.base = base
        self.use_filter = bool(filter)
        self.action_scale = float(action_scale)
        self.frame_skip = int(frame_skip)
        self.max_obstacles = int(max_obstacles)
        self.goal_bonus = float(goal_bonus)
        self.collision_penalty = float(collision_penalty)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        size = 8 + OBSTACLE_FEATURES * self.max_obstacles
        self.observation_size = size
        self.observation_space = spaces.Box(-np.inf, np.inf, (size,), dtype=np.float32)
        self.plant = PlanarQuadrotor(base.vehicle)
        self.rates = base.rates
        self.ticks = self.rates.attitude_ticks_per_position * self.frame_skip
        self.dt = 1.0 / self.rates.attitude
        self.radius = base.vehicle.collision_radius
        arena = make_arena(base)
        self.arena = arena
        self.arena_box = np.array([arena.y_min, arena.y_max, arena.z_min, arena.z_max])
        if self.use_filter:
            self.filter: SafetyFilter | None = SafetyFilter(
                base.controller, base.vehicle, arena, base.rates
            )
            self.controller = self.filter.controller
        else:
            self.filter = None
            self.controller = HierarchicalController(
                _unfiltered(base), base.vehicle, SetPoint(np.zeros(2)), None, base.rates,
                objective="nominal",
            )
        self.goal = GoalTest(np.array(base.goal), base.goal_tolerance, base.goal_speed)
        self.scenario = resolve(base)
        self.field: ObstacleField = make_obstacles(self.scenario)
        self.state = self.scenario.start_state()
        self.t = 0.0
        self.steps = 0
        self.max_steps = round(base.duration * self.rates.attitude) // self.ticks

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode at the scenario's start; a random field is drawn from ``seed``
        (or from the environment's generator)."""
        super().reset(seed=seed)
        if self.base.random_obstacles is not None:
            field_seed = int(self.np_random.integers(0, 2**31 - 1))
            self.scenario = resolve(self.base.model_copy(update={"seed": field_seed}))
            self.field = make_obstacles(self.scenario)
        self.controller.reset()
        self.state = self.scenario.start_state()
        self.t = 0.0
        self.steps = 0
        snap = self.field.at(0.0)
        info = {
            "t": 0.0,
            "clearance": self.clearance(self.state, snap),
            "n_obstacles": len(self.field),
        }
        return self._observe(snap), info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Hold the (filtered) acceleration for ``frame_skip`` position periods."""
        act = np.asarray(action, dtype=float)
        if act.shape != (2,) or not np.all(np.isfinite(act)):
            raise QuadcbfError(f"action: expected 2 finite numbers, got {action!r}")
        return self.step_acceleration(np.clip(act, -1.0, 1.0) * self.action_scale)

    def step_acceleration(
        self, accel: Array
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """:meth:`step` with the nominal acceleration itself (m/s², not scaled or clipped):
        what :class:`SafetyFilterWrapper` hands on."""
        a_nom = np.asarray(accel, dtype=float)
        if a_nom.shape != (2,) or not np.all(np.isfinite(a_nom)):
            raise QuadcbfError(f"accel: expected 2 finite numbers, got {accel!r}")
        before = float(np.linalg.norm(self._position() - self.goal.position))
        intervened = False
        correction = slack = 0.0
        fallback, status = "NONE", "OPTIMAL"
        a_safe = a_nom
        outcome, collided = "", ""
        x = self.state
        for k in range(self.ticks):
            snap = self.field.at(self.t)
            position_tick = k % self.rates.attitude_ticks_per_position == 0
            if position_tick:
                self.controller.set_nominal(a_nom)
            part = "full" if position_tick else "attitude"
            cmd = self.controller.step(self.t, x, snap, part=part)
            if position_tick:
                a_safe = cmd.a
                pos = cmd.position
                change = float(np.linalg.norm(a_safe - a_nom))
                correction = max(correction, change)
                intervened = intervened or change > 1e-7 * (1.0 + float(np.linalg.norm(a_nom)))
                slack = max(slack, pos.cbf_slack)
                if pos.fallback.name != "NONE":
                    fallback = pos.fallback.name
                if pos.status.name != "OPTIMAL":
                    status = pos.status.name
            u, _ = self.plant.saturate(cmd.u)
            x = self.plant.step(x, u, self.dt, self.rates.plant_substeps)
            self.t += self.dt
            if not np.all(np.isfinite(x)):
                outcome = "non_finite"
                break
            hit, index = collision(x, self.field.at(self.t).table, self.radius, self.arena_box)
            if hit != Hit.NONE.value:
                outcome, collided = "collision", hit_name(int(hit), int(index))
                break
            if self.goal.reached(x):
                outcome = "goal_reached"
                break
        self.state = x
        self.steps += 1
        snap = self.field.at(self.t)
        finite = bool(np.all(np.isfinite(x)))
        after = float(np.linalg.norm(self._position() - self.goal.position)) if finite else before
        reward = before - after
        if outcome == "goal_reached":
            reward += self.goal_bonus
        elif outcome in ("collision", "non_finite"):
            reward -= self.collision_penalty
        terminated = outcome != ""
        truncated = not terminated and self.steps >= self.max_steps
        if truncated:
            outcome = "time_limit"
        info = {
            "t": self.t,
            "a_nominal": a_nom,
            "a_safe": a_safe,
            "intervened": intervened,
            "correction": correction,
            "slack": slack,
            "fallback": fallback,
            "qp_status": status,
            "clearance": self.clearance(x, snap) if finite else math.nan,
            "outcome": outcome,
            "collided_with": collided,
        }
        obs = self._observe(snap) if finite else np.zeros(self.observation_size, np.float32)
        return obs, float(reward), terminated, truncated, info

    # ------------------------------------------------------------------ helpers

    def _position(self) -> Array:
        return np.array([self.state[State.Y], self.state[State.Z]])

    def clearance(self, x: Array, snap: ObstacleSnapshot) -> float:
        """The true smallest gap (m) between the vehicle's disc and any obstacle or wall."""
        py, pz = float(x[State.Y]), float(x[State.Z])
        walls = min(
            py - self.arena.y_min, self.arena.y_max - py, pz - self.arena.z_min,
            self.arena.z_max - pz,
        ) - self.radius
        gaps = [shape_gap(py, pz, snap.table, j, self.radius) for j in range(snap.count)]
        return float(min([walls, *gaps]))

    def _observe(self, snap: ObstacleSnapshot) -> NDArray[np.float32]:
        x = self.state
        p = np.array([x[State.Y], x[State.Z]])
        v = np.array([x[State.VY], x[State.VZ]])
        obs = np.zeros(self.observation_size, dtype=np.float64)
        obs[:6] = x
        obs[6:8] = self.goal.position - p
        table = snap.table
        if len(table) and self.max_obstacles:
            gaps = np.array(
                [shape_gap(p[0], p[1], table, j, self.radius) for j in range(len(table))]
            )
            order = np.argsort(gaps, kind="stable")[: self.max_obstacles]
            for slot, j in enumerate(order):
                row = table[j]
                base = 8 + OBSTACLE_FEATURES * slot
                obs[base : base + 2] = row[Obstacle.CENTRE_Y : Obstacle.CENTRE_Z + 1] - p
                obs[base + 2 : base + 4] = row[Obstacle.VELOCITY_Y : Obstacle.VELOCITY_Z + 1] - v
                obs[base + 4] = row[Obstacle.BOUND]
                obs[base + 5] = gaps[j]
                obs[base + 6] = 1.0
        return obs.astype(np.float32)


class SafetyFilterWrapper(gym.Wrapper[NDArray[np.float32], NDArray[np.float32],
                                      NDArray[np.float32], NDArray[np.float32]]):
    """Filters any agent's action through a :class:`~quadcbf.filter.SafetyFilter` before a
    :class:`QuadcbfEnv` (made with ``filter=False``) flies it.

    At each step the action's acceleration ``action · action_scale`` is filtered at the
    environment's state and obstacles (the filter's ``settings`` default to the scenario's
    controller settings), and the safe acceleration is flown with
    :meth:`QuadcbfEnv.step_acceleration`; ``info`` gets the filter's ``intervened``,
    ``correction``, ``slack``, ``fallback`` and ``qp_status``. The filter runs once per
    environment step (use ``frame_skip=1`` to filter at every position period, as
    ``filter=True`` does).
    """

    def __init__(self, env: gym.Env[Any, Any], settings: Any = None) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, QuadcbfEnv):
            raise QuadcbfError(f"env: expected a QuadcbfEnv, got {type(base).__name__}")
        self.base_env = base
        self.safety = SafetyFilter(
            base.base.controller if settings is None else settings,
            base.base.vehicle,
            base.arena,
            base.rates,
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset the environment and the filter."""
        self.safety.reset()
        return self.env.reset(seed=seed, options=options)

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Filter the action, then fly the safe acceleration."""
        base = self.base_env
        act = np.asarray(action, dtype=float)
        if act.shape != (2,) or not np.all(np.isfinite(act)):
            raise QuadcbfError(f"action: expected 2 finite numbers, got {action!r}")
        a_nom = np.clip(act, -1.0, 1.0) * base.action_scale
        result = self.safety.filter(base.t, base.state, base.field.at(base.t), a_nom)
        obs, reward, terminated, truncated, info = base.step_acceleration(result.a)
        info.update({
            "a_nominal": a_nom,
            "a_safe": result.a,
            "intervened": result.intervened,
            "correction": result.correction,
            "slack": result.slack,
            "fallback": result.fallback.name,
            "qp_status": result.status.name,
        })
        return obs, reward, terminated, truncated, info
