"""The flight: the log row, the stop conditions, and the whole flight in one compiled loop.

Per attitude tick ``t_k = k dt``: sample the obstacles, stop on a non-finite state, run the
control step (:func:`~quadcbf.kernels.step.control_step`), then :func:`settle` (saturate
the rotors, log the row, stop on a collision on the true geometry, at the goal or at the
time limit), else integrate the plant with ``substeps`` RK4 steps, ``u`` held.
``quadcbf.simulator.Simulator`` runs the same sequence in Python (for any backend and any
Python motion, reference or controller), calling these same kernels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadcbf.kernels import near
from quadcbf.kernels.clock import cycles
from quadcbf.kernels.finite import all_finite
from quadcbf.kernels.layout import LOGGED_MEMORY
from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import LogColumn
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import NearSet
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Outcome
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import State
from quadcbf.kernels.motion import law_bounds
from quadcbf.kernels.motion import obstacle_states
from quadcbf.kernels.motion import states_of
from quadcbf.kernels.options import UNCOUNTED
from quadcbf.kernels.plant import finite_state
from quadcbf.kernels.plant import integrate
from quadcbf.kernels.plant import saturate
from quadcbf.kernels.regions import views
from quadcbf.kernels.step import inlined_step


@njit(cache=True, error_model="numpy", inline="always")
def record(  # type: ignore[no-untyped-def]
    k, t, x, u1, u2, saturated, memory, step_time, log, obstacles, values, obs_y, obs_z,
    h_obstacle, h_wall
):
    """Write row ``k`` of the log: entry ``k`` of each scalar column (``log`` holds one
    column a row, :class:`~quadcbf.kernels.layout.LogColumn` order) and row ``k`` of the
    per-obstacle and per-wall columns."""
    log[LogColumn.t, k] = t
    for i in range(STATE_SIZE):  # the state's columns stand in State order
        log[LogColumn.y + i, k] = x[i]
    log[LogColumn.u1, k] = u1
    log[LogColumn.u2, k] = u2
    log[LogColumn.saturated, k] = 1.0 if saturated else 0.0
    for column, slot in LOGGED_MEMORY:
        log[column, k] = memory[slot]
    updated = memory[Memory.POSITION_UPDATED] != 0.0
    log[LogColumn.position_updated, k] = 1.0 if updated else 0.0
    log[LogColumn.solve_time_p, k] = memory[Memory.POS_SOLVE_TIME] if updated else math.nan
    log[LogColumn.step_time, k] = step_time
    n = obstacles.shape[0]
    for j in range(min(n, obs_y.shape[1])):  # the recorder may keep none (results/log.py)
        obs_y[k, j] = obstacles[j, Obstacle.CENTRE_Y]
        obs_z[k, j] = obstacles[j, Obstacle.CENTRE_Z]
        h_obstacle[k, j] = values[j]
    for side in range(4):
        h_wall[k, side] = values[n + side]


@njit(cache=True, error_model="numpy", inline="always")
def goal_reached(x, goal):  # type: ignore[no-untyped-def]
    """Whether ``x`` is within the goal region ``goal = (y, z, tolerance², speed²)``:
    ``|p - goal|² <= tolerance²`` and ``|v|² <= speed²``."""
    gy = x[State.Y] - goal[0]
    gz = x[State.Z] - goal[1]
    speed2 = x[State.VY] * x[State.VY] + x[State.VZ] * x[State.VZ]
    return gy * gy + gz * gz <= goal[2] and speed2 <= goal[3]


#: :func:`settle`'s last two arguments for a caller without a near set (the clearance
#: from the whole table)
WHOLE_TABLE = (np.zeros(0, dtype=np.int64), -1)

#: :func:`settle`'s outcome while the flight goes on.
FLYING = -1


@njit(cache=True, error_model="numpy", inline="always")
def settle(k, n_ticks, t, x, memory, step_time, plant, obstacles, values, world, recorder, near_index, near_count):  # type: ignore[no-untyped-def]  # noqa: E501
    """Everything after the control step of tick ``k``: saturate the rotors, log the row,
    test the stop conditions on the true geometry. Returns ``(u1, u2, outcome, Hit, hit
    index)`` with the applied input and :data:`FLYING` or the :class:`Outcome` code.

    ``near_index[:near_count]`` is the step's near set (:mod:`.near`; ``near_count < 0``:
    none), from which the clearance is taken when it settles it (:func:`.near.clearance`).

    ``world = (y_min, y_max, z_min, z_max, vehicle radius, goal y, goal z, tolerance²,
    speed², stop at goal)``; ``recorder = (log, obs_y, obs_z, h_obstacle, h_wall)``."""
    u1, u2, saturated = saturate(memory[Memory.U1], memory[Memory.U2], plant)
    log, obs_y, obs_z, h_obstacle, h_wall = recorder
    record(k, t, x, u1, u2, saturated, memory, step_time, log, obstacles, values, obs_y,
           obs_z, h_obstacle, h_wall)
    hit, hit_index, gap, nearest = near.clearance(
        x, obstacles, world[4], world[0:4], near_index, near_count, memory[Memory.NEAR_RADIUS],
        memory[Memory.NEAR_BOUND],
    )
    log[LogColumn.clearance, k] = gap
    log[LogColumn.clearance_obstacle, k] = nearest
    if hit != Hit.NONE.value:
        return u1, u2, Outcome.COLLISION.value, hit, hit_index
    if world[9] != 0.0 and goal_reached(x, world[5:9]):
        return u1, u2, Outcome.GOAL_REACHED.value, hit, hit_index
    if k >= n_ticks:
        return u1, u2, Outcome.TIME_LIMIT.value, hit, hit_index
    return u1, u2, FLYING, hit, hit_index


@njit(**UNCOUNTED)
def fly(x, plant, params, flags, memory, scratch_f, scratch_i, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles, world, n_ticks, substeps, dt, recorder):  # type: ignore[no-untyped-def]  # noqa: E501
    """Fly from ``x`` (updated in place) until a stop condition holds, ``dt`` s a tick.

    ``world`` is :func:`settle`'s; ``obstacles`` holds the shape columns, the motion laws
    fill the rest each tick. Returns ``(rows, Outcome, k_end, Hit, hit index)``.

    Compiled :data:`~quadcbf.kernels.options.UNCOUNTED`: it allocates nothing, and the step's
    kernels inlined into it would otherwise inherit numba's reference counting (it made the
    loop's control step ~2.5× slower per tick; docs/performance.md).
    """
    regions = views(scratch_f, scratch_i)
    start_grid(0.0, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles, params, flags,
               regions)
    flown = _fly(x, plant, params, flags, memory, regions, motion_kind, motion_par, wp_pts,
                 wp_len, wp_cum, obstacles, world, n_ticks, substeps, dt, recorder)
    near.clear_grid(regions)
    return flown


@njit(**UNCOUNTED)
def start_grid(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles, params, flags, regions):  # type: ignore[no-untyped-def]  # noqa: E501
    """With the near set on and enough obstacles, bin the obstacles at ``t`` into the near
    set's grid, with the bounds of their motion laws (:func:`.near.build_grid`)."""
    regions.grid_shape[0] = 0
    if (flags[Flag.NEAR_SET] == NearSet.OFF.value
            or obstacles.shape[0] < near.NEAR_MIN_OBSTACLES):
        return
    obstacle_states(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles)
    speed, accel = law_bounds(motion_kind, motion_par)
    near.build_grid(obstacles, regions, t, speed, accel)


@njit(cache=True, error_model="numpy", inline="always")
def rebin_grid(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles, regions):  # type: ignore[no-untyped-def]
    """Bin the obstacles at ``t`` into the built grid of ``regions`` again, with the bounds
    on their speed and acceleration it was built with (every motion law evaluated; the
    grid is left unbuilt when a row is not finite)."""
    obstacle_states(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles)
    near.build_grid(obstacles, regions, t, regions.grid_real[near.GRID_SPEED],
                    regions.grid_real[near.GRID_ACCEL])


@njit(cache=True, error_model="numpy", inline="always")
def _next_reach(memory):  # type: ignore[no-untyped-def]
    """How far from the vehicle the next tick evaluates movers exactly: a little beyond
    this step's near radius when its near set stood, else everywhere (``inf``)."""
    if memory[Memory.NEAR_COUNT] >= 0.0:
        return 1.25 * memory[Memory.NEAR_RADIUS] + 1.0
    return math.inf


@njit(cache=True, error_model="numpy", inline="always")
def sample_and_step(t, x, params, flags, memory, regions, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles, reach, vehicle_radius):  # type: ignore[no-untyped-def]  # noqa: E501
    """A tick's obstacles at ``t`` and its control step; returns ``(error, reach, cycles)``:
    the step's error, the ``reach`` for the next tick (``inf``: evaluate every obstacle) and
    the clock cycles spent in the control step (:func:`.step.inlined_step`, both runs when it ran
    twice; 0 when ``Flag.TIMING`` is off).

    With the near set's grid built, the grid is binned again when due
    (:func:`.near.rebin_due`, every obstacle evaluated at ``t``); and with a finite
    ``reach`` (a flight whose log keeps no per-obstacle column, ``NearSet.NEAR_VALUES``)
    only the obstacles that can be within ``reach`` are evaluated
    (:func:`.near.candidates`). Such a tick stands only when its step ran on a near set
    within ``reach`` (it read no obstacle left unevaluated) and the clearance is settled
    by the near set; otherwise every obstacle is evaluated and the step, if it read one
    left out, is run again from the memory it started with. The tick is therefore the one
    with every obstacle evaluated, bit for bit. Evaluated obstacles that are not finite (a
    motion law overflowed) drop the grid, so that the step refuses the table."""
    timing = flags[Flag.TIMING] != 0
    n = obstacles.shape[0]
    grid = regions.grid_shape[0] != 0
    lazy = reach < math.inf and grid
    every_evaluated = False
    if grid and near.rebin_due(t, regions):
        rebin_grid(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles, regions)
        every_evaluated = True
        lazy = False
    if lazy:
        evaluated = near.candidates(x[State.Y], x[State.Z], reach, t, obstacles, regions,
                                    regions.near_index)
        states_of(t, regions.near_index, evaluated, motion_kind, motion_par, wp_pts, wp_len,
                  wp_cum, obstacles)
        if not near.rows_finite(obstacles, regions.near_index, evaluated):
            near.clear_grid(regions)
        lazy = evaluated < n and regions.grid_shape[0] != 0
        for i in range(MEMORY_SIZE):
            regions.tick_memory[i] = memory[i]
    if not lazy and not every_evaluated:
        obstacle_states(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles)
        if regions.grid_shape[0] != 0 and not all_finite(obstacles):
            near.clear_grid(regions)
    spent = 0
    for _ in range(2):  # one site: the step is inlined once
        started = cycles() if timing else 0
        error = inlined_step(t, x, obstacles, params, flags, memory, regions)
        spent += cycles() - started if timing else 0
        if not lazy or (memory[Memory.NEAR_COUNT] >= 0.0
                        and memory[Memory.NEAR_RADIUS] <= reach):
            break
        # the step read an obstacle left unevaluated: again, on every obstacle
        for i in range(MEMORY_SIZE):
            memory[i] = regions.tick_memory[i]
        obstacle_states(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles)
        lazy = False
    if lazy and not near.settles_clearance(
        x, obstacles, vehicle_radius, regions.near_index, int(memory[Memory.NEAR_COUNT]),
        memory[Memory.NEAR_RADIUS], memory[Memory.NEAR_BOUND],
    ):
        obstacle_states(t, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles)
    if flags[Flag.NEAR_SET] == NearSet.NEAR_VALUES.value and regions.grid_shape[0] != 0:
        return error, _next_reach(memory), spent
    return error, math.inf, spent


@njit(cache=True, error_model="numpy", inline="always")
def _fly(x, plant, params, flags, memory, regions, motion_kind, motion_par, wp_pts, wp_len, wp_cum, obstacles, world, n_ticks, substeps, dt, recorder):  # type: ignore[no-untyped-def]  # noqa: E501
    """:func:`fly`'s loop on regions ``regions``: each tick :func:`sample_and_step`, then
    :func:`settle`, then the plant."""
    timing = flags[Flag.TIMING] != 0
    reach = math.inf
    k = 0
    while True:
        t = k * dt
        if not finite_state(x):
            return k, Outcome.NON_FINITE.value, k, Hit.NONE.value, -1
        error, reach, spent = sample_and_step(t, x, params, flags, memory, regions, motion_kind,
                                              motion_par, wp_pts, wp_len, wp_cum, obstacles,
                                              reach, world[4])
        if error:
            return k, Outcome.NON_FINITE.value, k, Hit.NONE.value, -1  # a motion overflowed
        seconds = spent * params[Param.SECONDS_PER_CYCLE] if timing else math.nan
        u1, u2, outcome, hit, hit_index = settle(
            k, n_ticks, t, x, memory, seconds, plant, obstacles, regions.values, world, recorder,
            regions.near_index, int(memory[Memory.NEAR_COUNT]),
        )
        if outcome != FLYING:
            return k + 1, outcome, k, hit, hit_index
        integrate(x, u1, u2, dt / substeps, substeps, plant)
        k += 1
