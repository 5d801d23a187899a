"""Issue 8: the backup manoeuvre (``controller.position.backup: escape``, kernels/escape.py).

The search's choice is checked against a brute force over the same candidate set, each
candidate flown independently from Python (the NumPy plant wrapper, NumPy geometry, the
obstacle's motion integrated here); the constructed case is a disc falling onto a hovering
vehicle, where the brake collides on the true geometry and the backup's command does not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcbf.controllers import HierarchicalController
from quadcbf.kernels import escape
from quadcbf.kernels import position
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios.build import make_arena
from quadcbf.scenarios.build import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)

# a hovering vehicle; a disc of radius 0.5 falls onto it at 3 m/s from 1.6 m above
X = np.array([5.0, 0.0, 5.0, 0.0, 0.0, 0.0])
CENTRE, VELOCITY, RADIUS = np.array([5.05, 6.6]), np.array([0.0, -3.0]), 0.5


def controller() -> HierarchicalController:
    scenario = load_scenario("tuned", [REACTIVE, "controller.position.backup=escape"])
    return HierarchicalController(scenario.controller, scenario.vehicle,
                                  make_reference(scenario), make_arena(scenario), scenario.rates)


def snapshot() -> ObstacleSnapshot:
    return ObstacleSnapshot(position=CENTRE[None], velocity=VELOCITY[None],
                            acceleration=np.zeros((1, 2)), radius=np.array([RADIUS]))


def fly(ctrl: HierarchicalController, u1: float | None, phi_d: float,
        disc: tuple[np.ndarray, np.ndarray, float] = (CENTRE, VELOCITY, RADIUS)) -> float:
    """The minimum true clearance (``disc``: centre, velocity, radius; and the arena) of
    one candidate over the backup's horizon, flown here (``u1`` None: the brake,
    ``a = -k v`` with its tilt clipped)."""
    centre, velocity, radius = disc
    params = ctrl.params
    quad = PlanarQuadrotor(ctrl.vehicle)
    mass, g, inertia = params[Param.MASS], params[Param.GRAVITY], params[Param.INERTIA]
    kp, kd = escape.ROLL_WN**2, 2 * escape.ROLL_ZETA * escape.ROLL_WN
    tilt = math.atan(params[Param.TAN_MAX_TILT])
    u1_max = 2 * params[Param.ROTOR_FORCE_MAX]
    r_v = params[Param.VEHICLE_RADIUS]
    a = ctrl.arena
    assert a is not None
    dt = escape.BACKUP_DT

    def clearance(x: np.ndarray, t: float) -> float:
        o = centre + velocity * t
        gap = math.hypot(x[0] - o[0], x[2] - o[1]) - radius - r_v
        walls = min(x[0] - a.y_min, a.y_max - x[0], x[2] - a.z_min, a.z_max - x[2]) - r_v
        return min(gap, walls)

    x = X.copy()
    low = clearance(x, 0.0)
    for k in range(round(escape.BACKUP_HORIZON / dt)):
        if u1 is None:
            ty, tz = -mass * 2.0 * x[1], mass * (g - 2.0 * x[3])
            target = float(np.clip(math.atan2(-ty, tz), -tilt, tilt))
            thrust = min(math.hypot(ty, tz), u1_max)
        else:
            target, thrust = phi_d, u1
        u2 = inertia * (kp * (target - x[4]) - kd * x[5])
        u, _ = quad.saturate(np.array([thrust, u2]))
        x = quad.step(x, u, dt)
        if (k + 1) % escape.BACKUP_CHECK_EVERY == 0:
            low = min(low, clearance(x, (k + 1) * dt))
    return low


def test_backup_choice_is_the_brute_force_best() -> None:
    ctrl = controller()
    memory = ctrl.memory.copy()
    memory[Memory.ACCEL_Y], memory[Memory.ACCEL_Z] = 0.0, 0.0  # the QP's answer: hover
    table = snapshot().table
    _, u1_cmd, phi_cmd, *_ = escape.backup_setup(X, table, ctrl.params, ctrl.flags, memory, True)
    # the candidates, in the search's order: the answer, the brake, then the grid
    values = [fly(ctrl, float(u1_cmd[0]), float(phi_cmd[0])), fly(ctrl, None, 0.0)]
    values += [fly(ctrl, float(u1_cmd[i]), float(phi_cmd[i])) for i in range(1, len(u1_cmd))]
    labels = [0, -1, *range(1, len(u1_cmd))]
    assert len(set(np.round(values, 6))) > 5  # the candidates do differ
    best, choice, ay, az = escape.backup(X, table, ctrl.params, ctrl.flags, memory, True)
    truth = int(np.argmax(values))
    assert choice == labels[truth] and choice >= 1  # a grid command, not the answer/brake
    assert best == pytest.approx(values[truth], abs=1e-9)
    per_mass = u1_cmd[choice] / ctrl.params[Param.MASS]
    assert ay == pytest.approx(-per_mass * math.sin(phi_cmd[choice]), abs=1e-12)
    g = ctrl.params[Param.GRAVITY]
    assert az == pytest.approx(per_mass * math.cos(phi_cmd[choice]) - g, abs=1e-12)


def test_brake_collides_where_the_backup_escapes() -> None:
    ctrl = controller()
    assert fly(ctrl, None, 0.0) < 0.0  # braking (hover: v = 0) is hit by the falling disc
    memory = ctrl.memory.copy()
    memory[Memory.POS_FALLBACK] = Fallback.EMERGENCY.value  # the relaxed QP failed
    position.take_backup(X, snapshot().table, ctrl.params, ctrl.flags, memory, False)
    assert memory[Memory.POS_FALLBACK] == Fallback.BACKUP.value
    a = np.array([memory[Memory.ACCEL_Y], memory[Memory.ACCEL_Z] + ctrl.params[Param.GRAVITY]])
    # the held acceleration, as the attitude layer maps it, flown on the true geometry
    u1 = ctrl.params[Param.MASS] * float(np.linalg.norm(a))
    assert fly(ctrl, u1, math.atan2(-a[0], a[1])) > 0.0


def test_a_flight_the_brake_loses_and_the_backup_saves() -> None:
    """The safety campaign's dynamic15 field of seed 1023 (default gains, 40 s): with the
    brake setting the relaxed answers graze obstacle 14; with the backup the flight keeps a
    positive true clearance and reaches the goal, and the backup steps are counted."""
    flown = {}
    for mode in ("brake", "escape"):
        scenario = load_scenario("dynamic15", [REACTIVE, "seed=1023",
                                               f"controller.position.backup={mode}"])
        flown[mode] = run(scenario, engine="compiled").metrics
    assert flown["brake"]["collision"] and flown["brake"]["position_backup"] == 0
    assert not flown["escape"]["collision"]
    assert flown["escape"]["min_clearance_all_m"] > 0.0
    assert flown["escape"]["goal_reached"]
    assert flown["escape"]["position_backup"] > 0


def test_an_answer_that_keeps_the_margin_stands() -> None:
    """The QP's answer is left alone while it is predicted to keep the safety margin, even
    where another candidate (here the brake) predicts more room: the backup takes over only
    from answers predicted to cross into the margin (the falling-disc case above)."""
    ctrl = controller()
    memory = ctrl.memory.copy()
    memory[Memory.ACCEL_Y], memory[Memory.ACCEL_Z] = 1.0, 0.0  # drift toward a far disc
    far = ObstacleSnapshot(position=np.array([[7.0, 5.0]]), velocity=np.zeros((1, 2)),
                           acceleration=np.zeros((1, 2)), radius=np.array([0.5]))
    margin = ctrl.params[Param.INFLATION] - ctrl.params[Param.VEHICLE_RADIUS]
    _, u1_cmd, phi_cmd, *_ = escape.backup_setup(X, far.table, ctrl.params, ctrl.flags,
                                                memory, True)
    disc = (np.array([7.0, 5.0]), np.zeros(2), 0.5)
    answer = fly(ctrl, float(u1_cmd[0]), float(phi_cmd[0]), disc)
    brake = fly(ctrl, None, 0.0, disc)
    assert brake > answer + 0.05 and answer >= margin  # the brake predicts more room
    _, choice, _, _ = escape.backup(X, far.table, ctrl.params, ctrl.flags, memory, True)
    assert choice == 0
