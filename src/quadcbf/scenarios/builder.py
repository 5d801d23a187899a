"""Flight construction: from a validated scenario to the objects that fly it (world,
reference, plant, controller and simulator). The schema is :mod:`.schema`; which engine
flies the result is :mod:`quadcbf.engine`'s choice."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers import SetPoint
from quadcbf.controllers import StraightLine
from quadcbf.controllers.reference import Reference
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.planning.hook import PlanningController
from quadcbf.planning.planner import PlannedReference
from quadcbf.planning.planner import PlannerOptions
from quadcbf.scenarios.schema import ConstantVelocityMotion
from quadcbf.scenarios.schema import MotionSpec
from quadcbf.scenarios.schema import Scenario
from quadcbf.scenarios.schema import SinusoidMotion
from quadcbf.scenarios.schema import StaticMotion
from quadcbf.simulator import GoalTest
from quadcbf.simulator import Simulator
from quadcbf.world import Arena
from quadcbf.world import ConstantVelocity
from quadcbf.world import Obstacle
from quadcbf.world import ObstacleField
from quadcbf.world import Sinusoid
from quadcbf.world import Static
from quadcbf.world import Waypoints
from quadcbf.world.motion import BuiltinMotion


def make_motion(spec: MotionSpec) -> BuiltinMotion:
    """The motion model a motion spec describes."""
    if isinstance(spec, StaticMotion):
        return Static(np.array(spec.position))
    if isinstance(spec, ConstantVelocityMotion):
        return ConstantVelocity(np.array(spec.position), np.array(spec.velocity), spec.t0)
    if isinstance(spec, SinusoidMotion):
        return Sinusoid(
            np.array(spec.center),
            np.array(spec.amplitude),
            np.array(spec.omega),
            np.array(spec.phase),
        )
    return Waypoints(np.array(spec.points), spec.speed, spec.loop)


def make_arena(scenario: Scenario) -> Arena:
    """The scenario's arena."""
    a = scenario.arena
    return Arena(a.y_min, a.y_max, a.z_min, a.z_max)


def make_obstacles(scenario: Scenario) -> ObstacleField:
    """The obstacles of a resolved scenario (see :func:`generators.resolve`)."""
    return ObstacleField([
        Obstacle(o.geometry(), make_motion(o.resolved_motion()), o.name)
        for o in scenario.obstacles
    ])


def make_reference(scenario: Scenario, obstacles: ObstacleField | None = None) -> Reference:
    """The reference of the position CLF: the planner's (:attr:`Scenario.planner_kind`
    other than ``none``; it reads the world, ``obstacles``, built here if not given), else
    the set-point or the line."""
    goal = np.array(scenario.goal)
    if scenario.planner_kind != "none":
        a = scenario.arena
        return PlannedReference(
            np.array(scenario.start),
            goal,
            obstacles if obstacles is not None else make_obstacles(scenario),
            (a.y_min, a.y_max, a.z_min, a.z_max),
            scenario.vehicle.collision_radius,
            scenario.controller.position.safety_margin,
            PlannerOptions(**scenario.planner.model_dump(exclude={"kind"})),
        )
    if scenario.reference.kind == "line":
        return StraightLine(np.array(scenario.start), goal, scenario.reference.speed)
    return SetPoint(goal)


def make_controller(
    scenario: Scenario, obstacles: ObstacleField | None = None
) -> HierarchicalController:
    """The hierarchical controller configured by the scenario (with a planner: the
    :class:`~quadcbf.planning.hook.PlanningController`, which shows it the state)."""
    reference = make_reference(scenario, obstacles)
    cls = PlanningController if isinstance(reference, PlannedReference) else HierarchicalController
    return cls(
        scenario.controller,
        scenario.vehicle,
        reference,
        make_arena(scenario),
        scenario.rates,
    )


@dataclass
class Setup:
    """Everything needed to fly a resolved scenario."""

    scenario: Scenario
    simulator: Simulator
    controller: HierarchicalController
    obstacles: ObstacleField
    arena: Arena


def build(scenario: Scenario) -> Setup:
    """Build the simulator for a resolved scenario."""
    arena = make_arena(scenario)
    obstacles = make_obstacles(scenario)
    controller = make_controller(scenario, obstacles)
    sim = Simulator(
        PlanarQuadrotor(scenario.vehicle),
        arena,
        obstacles,
        controller,
        scenario.rates,
        scenario.duration,
        GoalTest(np.array(scenario.goal), scenario.goal_tolerance, scenario.goal_speed),
        scenario.stop_at_goal,
    )
    return Setup(scenario, sim, controller, obstacles, arena)
