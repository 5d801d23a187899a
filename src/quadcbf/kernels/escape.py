"""Escape manoeuvres flown on the plant model: one rollout, one exhaustive search (issue 8).

A *plan* holds one command per segment, a command being a total thrust ``u1`` and a roll
target ``φ_d`` from a table, or the *brake* (index ``-1``); after its last segment the
brake holds. Roll is not commanded directly: a roll PD asks
``u2 = I (k_p (φ_d - φ) - k_d φ̇)``, the rotor forces are clipped to ``[0, F_max]``
(:func:`quadcbf.kernels.plant.saturate`) and the plant kernel integrates one RK4 step of
``dt`` with the inputs held. The brake is ``a_d = -k_v v``: thrust vector
``m (a_d + g e_z)``, its tilt clipped to ``tilt_max``, its size to ``[0, u1_max]``, and the
same roll PD. A plan's value is its *minimum clearance*: the smallest gap between the
vehicle's disc and every obstacle's shape and every side of the arena, checked every
``check_every`` steps on the obstacle table of that instant.

Two callers: the avoidability oracle (:mod:`quadcbf.results.avoidability`, true future
motion of the obstacles, 484 two-piece plans) and the position layer's backup manoeuvre
(:func:`backup`, the obstacles' motion as the controller knows it, two-piece plans over
``BACKUP_HORIZON`` s at a coarse step).

**The backup.** The commands are a grid inside the position layer's tilt cone and thrust
polytope (``BACKUP_THRUST`` × ``BACKUP_ROLL_DEG``), the brake, and (when there is one) the
relaxed QP's own answer held as a command. A plan holds one command for each of two pieces
of ``BACKUP_PIECE`` s, then the brake to ``BACKUP_HORIZON`` s; it is flown against the
obstacles extrapolated with their table's velocity and acceleration (``o + ȯ s + ½ ö s²``)
and the walls. The QP's answer stands outright when, held for ``BACKUP_ANSWER`` s and then
followed by some one-piece plan, it is predicted to keep ``BACKUP_KEEP`` times the safety
margin (minimum clearance ``≥ BACKUP_KEEP (INFLATION - VEHICLE_RADIUS)``): a way out still
exists after it (the backup-set idea). Otherwise every two-piece plan is searched
(:func:`search`) and the first piece of the plan with the largest predicted minimum
clearance wins (ties: the first in the search's order). The winner's command becomes the
held virtual acceleration ``a = (u1/m) (-sin φ_d, cos φ_d) - g e_z`` (the brake:
:func:`.position.brake`'s ``a``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadcbf.kernels import barriers
from quadcbf.kernels import plant as plant_kernel
from quadcbf.kernels.layout import BRAKE_GAIN
from quadcbf.kernels.layout import PLANT_PARAM_SIZE
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.layout import State
from quadcbf.kernels.options import COUNTED

#: The roll PD of every rollout: natural frequency (rad/s) and damping.
ROLL_WN = 30.0
ROLL_ZETA = 0.9
#: The backup's plans: two pieces of ``BACKUP_PIECE`` s, each one command of the grid
#: (thrust as a fraction of 2 F_max, roll targets in degrees, clipped to the position
#: layer's tilt cone), the brake or the QP's answer, then the brake to ``BACKUP_HORIZON``;
#: flown at a step of ``BACKUP_DT`` s, clearance checked every ``BACKUP_CHECK_EVERY`` steps.
#: The QP's answer is tested for ``BACKUP_ANSWER`` s followed by each one-piece
#: continuation.
BACKUP_PIECE = 0.5
BACKUP_HORIZON = 1.5
BACKUP_ANSWER = 0.1
BACKUP_DT = 0.01
BACKUP_CHECK_EVERY = 1
BACKUP_THRUST = (0.2, 0.45, 0.7, 0.9)
BACKUP_ROLL_DEG = (-35.0, -20.0, -8.0, 0.0, 8.0, 20.0, 35.0)
#: The QP's answer stands while it is predicted to keep this multiple of the safety margin
#: (the rollout's model of the attitude loop is not the attitude QP: the rest is its slack).
BACKUP_KEEP = 2.0
#: s: after the backup took over, it decides (against the QP's answer) every position
#: update for this long, whether or not a row gives.
BACKUP_HOLD = 0.3


@njit(**COUNTED)
def clearance(x, table, radius, arena):  # type: ignore[no-untyped-def]
    """The smallest gap of the disc of ``radius`` at ``x`` to the arena's sides
    ``(y_min, y_max, z_min, z_max)`` and to every obstacle of ``table``."""
    py = x[State.Y]
    pz = x[State.Z]
    walls = min(py - arena[0], arena[1] - py, pz - arena[2], arena[3] - pz) - radius
    obstacle_gap = barriers.collision_clearance(x, table, radius, arena)[2]
    return min(walls, obstacle_gap)


@njit(**COUNTED)
def rollout(  # type: ignore[no-untyped-def]
    x0, plant, u1_cmd, phi_cmd, plan, seg_steps, n_steps, dt, check_every, tables, radius,
    arena, gains, bound,
):
    """The minimum clearance of the manoeuvre ``plan`` (one command index per segment,
    ``-1`` = brake; after the last segment, the brake) from ``x0``; ``tables[k]`` is the
    obstacle table at ``k * check_every`` steps; ``gains = (k_p, k_d, k_v, tilt_max,
    u1_max)``. Stops early (returning the clearance so far) once it falls to ``bound``."""
    kp, kd, kv, tilt_max, u1_max = gains[0], gains[1], gains[2], gains[3], gains[4]
    mass = plant[PlantParam.MASS]
    gravity = plant[PlantParam.GRAVITY]
    inertia = plant[PlantParam.INERTIA]
    x = x0.copy()
    low = clearance(x, tables[0], radius, arena)
    if low <= bound:
        return low
    seg = 0
    seg_end = seg_steps[0] if seg_steps.shape[0] else 0
    for k in range(n_steps):
        while seg < seg_steps.shape[0] and k >= seg_end:
            seg += 1
            if seg < seg_steps.shape[0]:
                seg_end += seg_steps[seg]
        c = plan[seg] if seg < seg_steps.shape[0] else -1
        if c >= 0:
            u1 = u1_cmd[c]
            phi_d = phi_cmd[c]
        else:
            ty = -mass * kv * x[State.VY]
            tz = mass * (gravity - kv * x[State.VZ])
            phi_d = math.atan2(-ty, tz)
            phi_d = min(max(phi_d, -tilt_max), tilt_max)
            u1 = min(max(math.sqrt(ty * ty + tz * tz), 0.0), u1_max)
        u2 = inertia * (kp * (phi_d - x[State.PHI]) - kd * x[State.OMEGA])
        u1, u2, _ = plant_kernel.saturate(u1, u2, plant)
        plant_kernel.integrate(x, u1, u2, dt, 1, plant)
        if (k + 1) % check_every == 0:
            gap = clearance(x, tables[(k + 1) // check_every], radius, arena)
            if gap < low:
                low = gap
                if low <= bound:
                    return low
    return low


@njit(**COUNTED)
def search(  # type: ignore[no-untyped-def]
    x0, plant, u1_cmd, phi_cmd, seg_steps, n_steps, dt, check_every, tables, radius, arena,
    gains,
):
    """Every plan (``(C + 1) ** S`` for ``C`` commands and ``S`` segments; the brake is
    choice 0, command ``i`` choice ``i + 1``, the first segment varying fastest):
    ``(best minimum clearance, best plan)``, the first best on ties (branch and bound only
    stops a plan early once it cannot beat the best so far)."""
    n_seg = seg_steps.shape[0]
    choices = u1_cmd.shape[0] + 1
    total = choices**n_seg
    plan = np.empty(n_seg, dtype=np.int64)
    best_plan = np.full(n_seg, -1, dtype=np.int64)
    best = -np.inf
    for code in range(total):
        rest = code
        for s in range(n_seg):
            plan[s] = rest % choices - 1  # -1 = brake
            rest //= choices
        low = rollout(
            x0, plant, u1_cmd, phi_cmd, plan, seg_steps, n_steps, dt, check_every, tables,
            radius, arena, gains, best,
        )
        if low > best:
            best = low
            best_plan[:] = plan
    return best, best_plan


@njit(**COUNTED)
def backup_setup(x, obstacles, params, flags, memory, with_answer):  # type: ignore[no-untyped-def]
    """The backup's search problem (module docstring): ``(plant, u1_cmd, phi_cmd,
    seg_steps, n_steps, tables, arena, gains)``; command 0 is the held answer
    ``memory[ACCEL_*]`` when ``with_answer``. Obstacles that cannot come within 1 m of the
    vehicle over the horizon are left out of the tables (they cannot set the minimum)."""
    mass = params[Param.MASS]
    g = params[Param.GRAVITY]
    plant = np.empty(PLANT_PARAM_SIZE)
    plant[PlantParam.MASS] = mass
    plant[PlantParam.INERTIA] = params[Param.INERTIA]
    plant[PlantParam.ARM] = params[Param.ARM]
    plant[PlantParam.GRAVITY] = g
    plant[PlantParam.ROTOR_FORCE_MAX] = params[Param.ROTOR_FORCE_MAX]
    f_max = params[Param.ROTOR_FORCE_MAX]
    u1_max = 2.0 * f_max if math.isfinite(f_max) else 2.5 * mass * g
    tilt = math.atan(params[Param.TAN_MAX_TILT])
    first = 1 if with_answer else 0
    n_cmd = first + len(BACKUP_THRUST) * len(BACKUP_ROLL_DEG)
    u1_cmd = np.empty(n_cmd)
    phi_cmd = np.empty(n_cmd)
    if with_answer:
        fy = memory[Memory.ACCEL_Y]
        fz = memory[Memory.ACCEL_Z] + g
        u1_cmd[0] = min(mass * math.hypot(fy, fz), u1_max)
        phi_cmd[0] = math.atan2(-fy, fz)
    i = first
    for fraction in BACKUP_THRUST:
        for degrees in BACKUP_ROLL_DEG:
            u1_cmd[i] = fraction * u1_max
            phi_cmd[i] = min(max(math.radians(degrees), -tilt), tilt)
            i += 1
    n_steps = round(BACKUP_HORIZON / BACKUP_DT)
    seg_steps = np.full(2, round(BACKUP_PIECE / BACKUP_DT), dtype=np.int64)
    n_checks = n_steps // BACKUP_CHECK_EVERY
    step = BACKUP_CHECK_EVERY * BACKUP_DT
    horizon = n_steps * BACKUP_DT
    speed = math.hypot(x[State.VY], x[State.VZ])
    reach = params[Param.ACCEL_BOUND] + g
    radius = params[Param.VEHICLE_RADIUS]
    near = np.zeros(obstacles.shape[0], dtype=np.bool_)
    count = 0
    for j in range(obstacles.shape[0]):
        v_obs = math.hypot(obstacles[j, Obstacle.VELOCITY_Y], obstacles[j, Obstacle.VELOCITY_Z])
        a_obs = math.hypot(obstacles[j, Obstacle.ACCEL_Y], obstacles[j, Obstacle.ACCEL_Z])
        gap = barriers.shape_gap(x[State.Y], x[State.Z], obstacles, j, radius)
        if gap <= (speed + v_obs) * horizon + 0.5 * (reach + a_obs) * horizon * horizon + 1.0:
            near[j] = True
            count += 1
    tables = np.empty((n_checks + 1, count, obstacles.shape[1]))
    row = 0
    for j in range(obstacles.shape[0]):
        if not near[j]:
            continue
        for k in range(n_checks + 1):
            s = k * step
            for col in range(obstacles.shape[1]):
                tables[k, row, col] = obstacles[j, col]
            for axis in range(2):
                v = obstacles[j, Obstacle.VELOCITY_Y + axis]
                a = obstacles[j, Obstacle.ACCEL_Y + axis]
                tables[k, row, Obstacle.CENTRE_Y + axis] += v * s + 0.5 * a * s * s
                tables[k, row, Obstacle.VELOCITY_Y + axis] += a * s
        row += 1
    arena = np.empty(4)
    if flags[Flag.WALLS] != 0:
        arena[0] = params[Param.Y_MIN]
        arena[1] = params[Param.Y_MAX]
        arena[2] = params[Param.Z_MIN]
        arena[3] = params[Param.Z_MAX]
    else:
        arena[0] = -math.inf
        arena[1] = math.inf
        arena[2] = -math.inf
        arena[3] = math.inf
    gains = np.empty(5)
    gains[0] = ROLL_WN * ROLL_WN
    gains[1] = 2.0 * ROLL_ZETA * ROLL_WN
    gains[2] = BRAKE_GAIN
    gains[3] = tilt
    gains[4] = u1_max
    return plant, u1_cmd, phi_cmd, seg_steps, n_steps, tables, arena, gains


@njit(**COUNTED)
def backup(x, obstacles, params, flags, memory, with_answer):  # type: ignore[no-untyped-def]
    """Search the backup's plans (module docstring): ``(predicted minimum clearance,
    winner, a_y, a_z)``; the winner is ``0`` for the held answer (command 0 with
    ``with_answer``: it stands outright when, held for ``BACKUP_ANSWER`` s and continued by
    some one-piece plan, it keeps ``BACKUP_KEEP`` times the safety margin), ``-1`` for the
    brake, else the grid command, the first piece of the best two-piece plan (ties: the
    first in :func:`search`'s order), whose acceleration ``(a_y, a_z)`` is returned."""
    plant, u1_cmd, phi_cmd, seg_steps, n_steps, tables, arena, gains = backup_setup(
        x, obstacles, params, flags, memory, with_answer
    )
    radius = params[Param.VEHICLE_RADIUS]
    keep = BACKUP_KEEP * (params[Param.INFLATION] - radius)
    if with_answer:
        answer_steps = np.empty(2, dtype=np.int64)
        answer_steps[0] = round(BACKUP_ANSWER / BACKUP_DT)
        answer_steps[1] = seg_steps[1]
        plan = np.zeros(2, dtype=np.int64)
        for follow in range(-1, u1_cmd.shape[0]):
            plan[1] = follow
            low = rollout(
                x, plant, u1_cmd, phi_cmd, plan, answer_steps, n_steps, BACKUP_DT,
                BACKUP_CHECK_EVERY, tables, radius, arena, gains, keep,
            )
            if low >= keep:
                # the QP's answer can be followed by a plan that keeps its margin: it stands
                return low, 0, 0.0, 0.0
    best, best_plan = search(
        x, plant, u1_cmd, phi_cmd, seg_steps, n_steps, BACKUP_DT, BACKUP_CHECK_EVERY, tables,
        radius, arena, gains,
    )
    choice = best_plan[0]
    if choice < 0 or (with_answer and choice == 0):
        return best, choice, 0.0, 0.0
    per_mass = u1_cmd[choice] / params[Param.MASS]
    ay = -per_mass * math.sin(phi_cmd[choice])
    az = min(per_mass * math.cos(phi_cmd[choice]) - params[Param.GRAVITY],
             params[Param.ACCEL_Z_MAX])
    return best, choice, ay, az
