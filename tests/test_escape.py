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
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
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


Piece = tuple[float | None, float]  # (u1, φ_d) of a command; u1 None: the brake


def fly(ctrl: HierarchicalController, plan: list[Piece],
        disc: tuple[np.ndarray, np.ndarray, float] = (CENTRE, VELOCITY, RADIUS),
        pieces_s: tuple[float, ...] = (escape.BACKUP_PIECE, escape.BACKUP_PIECE)) -> float:
    """The minimum true clearance (``disc``: centre, velocity, radius; and the arena) of a
    plan over the backup's horizon, flown here: piece ``i`` holds ``plan[i]`` for
    ``pieces_s[i]`` s, then the brake (``a = -k v`` with its tilt clipped) holds."""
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
    ends = np.cumsum([round(s / dt) for s in pieces_s])

    def clearance(x: np.ndarray, t: float) -> float:
        o = centre + velocity * t
        gap = math.hypot(x[0] - o[0], x[2] - o[1]) - radius - r_v
        walls = min(x[0] - a.y_min, a.y_max - x[0], x[2] - a.z_min, a.z_max - x[2]) - r_v
        return min(gap, walls)

    x = X.copy()
    low = clearance(x, 0.0)
    for k in range(round(escape.BACKUP_HORIZON / dt)):
        piece = int(np.searchsorted(ends, k, side="right"))
        u1, phi_d = plan[piece] if piece < len(plan) else (None, 0.0)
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


def candidates(u1_cmd: np.ndarray, phi_cmd: np.ndarray) -> list[Piece]:
    """The backup's commands in the search's order: the brake, then command 0, 1, ..."""
    return [(None, 0.0)] + [(float(u), float(p)) for u, p in zip(u1_cmd, phi_cmd, strict=True)]


def test_backup_choice_is_the_brute_force_best() -> None:
    """With the answer predicted to cross the margin (hover under a falling disc), the
    backup's choice is the first piece of the best two-piece plan, each of the plans flown
    here (the same candidates: brake, the held answer, the grid; first best on ties in the
    search's order, the first piece varying fastest)."""
    ctrl = controller()
    memory = ctrl.memory.copy()
    memory[Memory.ACCEL_Y], memory[Memory.ACCEL_Z] = 0.0, 0.0  # the QP's answer: hover
    table = snapshot().table
    _, u1_cmd, phi_cmd, *_ = escape.backup_setup(X, table, ctrl.params, ctrl.flags, memory, True)
    pieces = candidates(u1_cmd, phi_cmd)
    keep = escape.BACKUP_KEEP * (ctrl.params[Param.INFLATION] - ctrl.params[Param.VEHICLE_RADIUS])
    answer_first = (escape.BACKUP_ANSWER, escape.BACKUP_PIECE)
    answer = [fly(ctrl, [pieces[1], second], pieces_s=answer_first) for second in pieces]
    assert max(answer) < keep  # no continuation saves the hover: the search must run
    values = np.array([[fly(ctrl, [first, second]) for first in pieces] for second in pieces])
    assert len(set(np.round(values.ravel(), 6))) > 20  # the plans do differ
    best, choice, ay, az = escape.backup(X, table, ctrl.params, ctrl.flags, memory, True)
    # values[second, first], row-major: the first piece varies fastest, as in the search
    _, first = np.unravel_index(int(np.argmax(values)), values.shape)
    assert choice == first - 1 and choice >= 1  # a grid command, not the answer or the brake
    assert best == pytest.approx(values.max(), abs=1e-9)
    per_mass = u1_cmd[choice] / ctrl.params[Param.MASS]
    assert ay == pytest.approx(-per_mass * math.sin(phi_cmd[choice]), abs=1e-12)
    g = ctrl.params[Param.GRAVITY]
    assert az == pytest.approx(per_mass * math.cos(phi_cmd[choice]) - g, abs=1e-12)


def test_brake_collides_where_the_backup_escapes() -> None:
    ctrl = controller()
    assert fly(ctrl, [(None, 0.0)]) < 0.0  # braking (hover: v = 0) is hit by the falling disc
    memory = ctrl.memory.copy()
    memory[Memory.POS_FALLBACK] = Fallback.EMERGENCY.value  # the relaxed QP failed
    position.take_backup(X, snapshot().table, ctrl.params, ctrl.flags, memory, False)
    assert memory[Memory.POS_FALLBACK] == Fallback.BACKUP.value
    a = np.array([memory[Memory.ACCEL_Y], memory[Memory.ACCEL_Z] + ctrl.params[Param.GRAVITY]])
    # the held acceleration, as the attitude layer maps it, flown on the true geometry for
    # the first piece, then the best continuation of the backup's candidates
    u1 = ctrl.params[Param.MASS] * float(np.linalg.norm(a))
    _, u1_cmd, phi_cmd, *_ = escape.backup_setup(X, snapshot().table, ctrl.params, ctrl.flags,
                                                memory, False)
    first = (u1, math.atan2(-a[0], a[1]))
    assert max(fly(ctrl, [first, second]) for second in candidates(u1_cmd, phi_cmd)) > 0.0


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
    """The QP's answer is left alone while it, held for ``BACKUP_ANSWER`` s and followed by
    some one-piece plan, is predicted to keep ``BACKUP_KEEP`` times the safety margin, even
    where another plan (here the brake) predicts more room; and it gives way when no
    continuation keeps that much (the same disc moved nearer, inside the kept margin)."""
    ctrl = controller()
    memory = ctrl.memory.copy()
    memory[Memory.ACCEL_Y], memory[Memory.ACCEL_Z] = 1.0, 0.0  # drift toward a disc
    keep = escape.BACKUP_KEEP * (ctrl.params[Param.INFLATION] - ctrl.params[Param.VEHICLE_RADIUS])
    answer_first = (escape.BACKUP_ANSWER, escape.BACKUP_PIECE)
    verdicts = []
    for centre_y in (7.0, 5.0 + 0.5 + ctrl.params[Param.VEHICLE_RADIUS] + 0.6 * keep):
        centre = np.array([centre_y, 5.0])
        disc = ObstacleSnapshot(position=centre[None], velocity=np.zeros((1, 2)),
                                acceleration=np.zeros((1, 2)), radius=np.array([0.5]))
        _, u1_cmd, phi_cmd, *_ = escape.backup_setup(X, disc.table, ctrl.params, ctrl.flags,
                                                    memory, True)
        pieces = candidates(u1_cmd, phi_cmd)
        shape = (centre, np.zeros(2), 0.5)
        followed = max(fly(ctrl, [pieces[1], second], shape, answer_first) for second in pieces)
        held = fly(ctrl, [pieces[1]], shape, (escape.BACKUP_HORIZON,))
        brake = fly(ctrl, [(None, 0.0)], shape)
        _, choice, _, _ = escape.backup(X, disc.table, ctrl.params, ctrl.flags, memory, True)
        verdicts.append((bool(followed >= keep), bool(brake > held), bool(choice == 0)))
    assert verdicts[0] == (True, True, True)  # far: it stands though the brake has more room
    assert not verdicts[1][0] and not verdicts[1][2]  # near: it gives way
