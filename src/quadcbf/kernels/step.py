"""One control step of the hierarchical controller (paper Fig. 3), as a state machine
around its QP solves, so that the compiled solver and any Python backend drive the same
kernels.

One step at time ``t`` and state ``x`` (called at the attitude rate):

1. refuse non-finite input and time going backwards (:class:`~.layout.StepError`);
2. the barrier rows of every obstacle and wall, and the ones selection keeps;
3. if the position period has come (or the call asks for it: ``memory[STEP_PART]``,
   :class:`~.layout.StepPart`): the reference at ``t``, then the position QP
   (``Phase.POSITION_QP``), re-solved and relaxed as :mod:`.position` decides; otherwise the
   held virtual acceleration stands (zero-order hold);
4. the mapping at the current roll and the attitude QP (``Phase.ATTITUDE_QP``);
5. the barrier values of every obstacle and wall (``Phase.DONE``).

Among many obstacles, :func:`inlined_step` runs these on the near set (:mod:`.near`) and runs
them again on the whole table when the near set's proof does not cover the step.

A driver calls :func:`begin`, then, while the phase is not ``DONE``, solves the QP in the
scratch buffers (``qp_*`` regions: the answer into ``qp_x``, the multipliers of
``[bounds; rows]`` into ``qp_duals``) and calls :func:`advance` with the status.
:func:`control_step` is that driver with the compiled solver, in compiled code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadcbf.kernels import attitude
from quadcbf.kernels import lag
from quadcbf.kernels import near
from quadcbf.kernels import position
from quadcbf.kernels import warm
from quadcbf.kernels.barriers import barrier_rows
from quadcbf.kernels.barriers import barrier_values
from quadcbf.kernels.clock import cycles
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import PERIOD_TOL
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import LagCompensation
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import NearSet
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import Phase
from quadcbf.kernels.layout import State
from quadcbf.kernels.layout import StepError
from quadcbf.kernels.layout import StepPart
from quadcbf.kernels.motion import finite_table
from quadcbf.kernels.motion import reference_state
from quadcbf.kernels.options import COUNTED
from quadcbf.kernels.options import UNCOUNTED
from quadcbf.kernels.output import output_fits
from quadcbf.kernels.output import write_output
from quadcbf.kernels.plant import finite_state
from quadcbf.kernels.regions import views
from quadcbf.qp.compiled import START_SIZE
from quadcbf.qp.compiled import multipliers
from quadcbf.qp.compiled import solve_qp_from


@njit(cache=True, error_model="numpy", inline="always")
def _misfit(x, obstacles, r):  # type: ignore[no-untyped-def]
    """The :class:`StepError` of a state or table whose shape does not fit the kernels or
    the scratch buffers of regions ``r`` (``NONE``: it fits). The kernels index without
    bounds checks, so a caller of the compiled entry points that passes a short state, a
    table with other columns or more obstacles than the buffers hold gets this error, not
    reads and writes beyond the arrays."""
    if x.shape[0] != STATE_SIZE:
        return StepError.STATE_SHAPE.value
    if obstacles.shape[1] != OBSTACLE_COLUMNS:
        return StepError.OBSTACLES_SHAPE.value
    if obstacles.shape[0] + 4 > r.values.shape[0]:  # a row for each obstacle and wall
        return StepError.OVER_CAPACITY.value
    return StepError.NONE.value


@njit(cache=True, error_model="numpy", inline="always")
def _refuse(t, x, obstacles, memory, r):  # type: ignore[no-untyped-def]
    """The :class:`StepError` of this input (``NONE`` when it can be used): its shapes
    (:func:`_misfit`), then its numbers. The obstacle table is checked where it is made
    (:class:`quadcbf.world.obstacles.ObstacleSnapshot`) and again here, for tables made
    without those checks or by a motion law."""
    misfit = _misfit(x, obstacles, r)
    if misfit != StepError.NONE.value:
        return misfit
    if not math.isfinite(t):
        return StepError.TIME_NOT_FINITE.value
    if t < memory[Memory.LAST_TIME]:
        return StepError.TIME_BACKWARDS.value
    if not finite_state(x):
        return StepError.STATE_NOT_FINITE.value
    if not finite_table(obstacles):
        return StepError.OBSTACLES_NOT_FINITE.value
    return StepError.NONE.value


@njit(cache=True, error_model="numpy", inline="always")
def _assemble(x, obstacles, memory, params, flags, r):  # type: ignore[no-untyped-def]
    """Assemble the QP of the current phase into the buffers of regions ``r``; returns the
    phase (``int``)."""
    n_rows = int(memory[Memory.ROW_COUNT])
    if memory[Memory.PHASE] == Phase.POSITION_QP.value:
        if memory[Memory.RELAX_STAGE] != 0.0:
            n, m, lyapunov = position.assemble_relaxed(
                x, obstacles, memory, params, flags, n_rows, r
            )
        else:
            n, m, lyapunov = position.assemble(x, memory, params, flags, n_rows, r)
        lyapunov_slot = Memory.POS_V
    else:
        m, lyapunov, tilt_h = attitude.assemble(x, memory, params, flags, n_rows, r)
        if memory[Memory.ATT_STAGE] != 0.0:
            attitude.reweight(x, obstacles, params, flags, n_rows, r, m)
        n = 4
        memory[Memory.ATT_TILT_H] = tilt_h
        lyapunov_slot = Memory.ATT_V
    memory[Memory.QP_N] = n
    memory[Memory.QP_M] = m
    memory[lyapunov_slot] = lyapunov
    return int(memory[Memory.PHASE])


@njit(cache=True, error_model="numpy", inline="always")
def _start_attitude(x, memory, params, flags):  # type: ignore[no-untyped-def]
    """Map the held virtual acceleration and begin the attitude layer."""
    attitude.mapping(params, flags, memory, x[State.PHI])
    attitude.start(memory)
    memory[Memory.PHASE] = Phase.ATTITUDE_QP.value


@njit(cache=True, error_model="numpy", inline="always")
def _finish(x, obstacles, params, flags, memory, r):  # type: ignore[no-untyped-def]
    """The barrier values of this step; the step is done."""
    barrier_values(x, obstacles, params, flags, int(memory[Memory.ROW_COUNT]), r.rows_h, r.values)
    memory[Memory.PHASE] = Phase.DONE.value
    return Phase.DONE.value


@njit(cache=True, error_model="numpy", inline="always")
def next_period(next_index, t, period):  # type: ignore[no-untyped-def]
    """The index of the first position period after ``t``: the smallest ``k >= next_index``
    with ``k · period > t + PERIOD_TOL``, in O(1) whatever ``t`` is (an epoch-seconds time
    base costs what ``t = 0`` costs). The closed form ``⌊(t + tol)/period⌋ + 1`` is
    corrected by a few exact comparisons, so the answer is the one counting up from
    ``next_index`` would give; at times so large that ``k + 1 == k`` in floats, the
    correction stops after its few steps."""
    limit = t + PERIOD_TOL
    index = max(next_index, math.floor(limit / period) + 1.0)
    for _ in range(4):
        if index - 1.0 >= next_index and (index - 1.0) * period > limit:
            index -= 1.0
    for _ in range(4):
        if index * period <= limit:
            index += 1.0
    return index


@njit(**COUNTED)
def _predicted_rows(x, obstacles, params, flags, memory, G, c, h, keep):  # type: ignore[no-untyped-def]
    """The barrier rows at the state and obstacles the attitude loop's lag ``τ`` ahead
    (:mod:`.lag`); returns their count. It allocates the predicted state and table, so it
    keeps numba's reference counting, which the step's other kernels go without."""
    x_ahead = np.empty(STATE_SIZE)
    table = np.empty_like(obstacles)
    lag.predict(x, obstacles, params, memory, x_ahead, table)
    return barrier_rows(x_ahead, table, params, flags, memory[Memory.ACCEL_GUESS], G, c, h, keep)


@njit(cache=True, error_model="numpy", inline="always")
def _rows(x, obstacles, params, flags, memory, r, predicted):  # type: ignore[no-untyped-def]
    """The barrier rows into ``r`` (``memory[ROW_COUNT]``): at the state, or, ``predicted``,
    at the state and obstacles the attitude loop's lag ``τ`` ahead (:mod:`.lag`)."""
    if predicted:
        memory[Memory.ROW_COUNT] = _predicted_rows(
            x, obstacles, params, flags, memory, r.rows_G, r.rows_c, r.rows_h, r.rows_keep
        )
        return
    memory[Memory.ROW_COUNT] = barrier_rows(
        x, obstacles, params, flags, memory[Memory.ACCEL_GUESS], r.rows_G, r.rows_c, r.rows_h,
        r.rows_keep,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _lagged(flags):  # type: ignore[no-untyped-def]
    """Whether the position layer's rows are those predicted by the lag compensation."""
    return flags[Flag.LAG_COMPENSATION] != LagCompensation.NONE.value


@njit(cache=True, error_model="numpy", inline="always")
def begin_in(t, x, obstacles, params, flags, memory, r):  # type: ignore[no-untyped-def]
    """:func:`begin` on the :class:`~quadcbf.kernels.regions.Regions` ``r``."""
    error = _refuse(t, x, obstacles, memory, r)
    memory[Memory.ERROR] = error
    if error != StepError.NONE.value:
        memory[Memory.PHASE] = Phase.DONE.value
        return Phase.DONE.value
    memory[Memory.LAST_TIME] = t
    period = params[Param.POSITION_PERIOD]
    part = int(memory[Memory.STEP_PART])
    if part == StepPart.NATURAL.value:
        due = t >= memory[Memory.NEXT_UPDATE] * period - PERIOD_TOL
    else:
        due = part != StepPart.ATTITUDE.value
    _rows(x, obstacles, params, flags, memory, r, due and _lagged(flags))
    memory[Memory.POSITION_UPDATED] = 1.0 if due else 0.0
    if due:
        memory[Memory.NEXT_UPDATE] = next_period(memory[Memory.NEXT_UPDATE], t, period)
        reference_state(t, params, flags[Flag.REFERENCE], memory)
        memory[Memory.UPDATE_REF_Y] = memory[Memory.REF_PY]
        memory[Memory.UPDATE_REF_Z] = memory[Memory.REF_PZ]
        position.start(memory, params, flags)
        memory[Memory.PHASE] = Phase.POSITION_QP.value
    else:
        _start_attitude(x, memory, params, flags)
    return _assemble(x, obstacles, memory, params, flags, r)


@njit(cache=True, error_model="numpy", inline="always")
def advance_in(status, x, obstacles, params, flags, memory, r):  # type: ignore[no-untyped-def]
    """:func:`advance` on the :class:`~quadcbf.kernels.regions.Regions` ``r``."""
    n_rows = int(memory[Memory.ROW_COUNT])
    m = int(memory[Memory.QP_M])
    if memory[Memory.PHASE] == Phase.POSITION_QP.value:
        again = position.digest(
            status, x, obstacles, memory, params, flags, n_rows, r.rows_G, r.rows_c,
            r.rows_keep, r.qp_x, r.qp_duals, int(memory[Memory.QP_N]), m, r.qp_row_kind,
            r.qp_row_index, r.active_kind, r.active_index,
        )
        if not again and _lagged(flags):
            # the attitude layer and the logged values: the rows at the state itself
            _rows(x, obstacles, params, flags, memory, r, False)
        if not again and memory[Memory.STEP_PART] == StepPart.POSITION.value:
            attitude.mapping(params, flags, memory, x[State.PHI])
            return _finish(x, obstacles, params, flags, memory, r)
        if not again:
            _start_attitude(x, memory, params, flags)
    elif not attitude.digest(
        status, x, obstacles, memory, params, flags, n_rows, r.rows_G, r.rows_c, r.rows_keep,
        r.qp_x, m,
    ):
        return _finish(x, obstacles, params, flags, memory, r)
    return _assemble(x, obstacles, memory, params, flags, r)


@njit(cache=True, error_model="numpy", inline="always")
def _solve(phase, x, obstacles, params, flags, memory, r, guard):  # type: ignore[no-untyped-def]
    """Solve the step's QPs from ``phase`` with the compiled solver until the step is done;
    returns ``False`` (the step left unfinished) as soon as a solve's acceleration exceeds
    ``guard`` (:func:`.near.answer_within`; ``inf``: never)."""
    timing = flags[Flag.TIMING] != 0
    while phase != Phase.DONE.value:
        n = int(memory[Memory.QP_N])
        m = int(memory[Memory.QP_M])
        layer = warm.slot(phase, memory)
        started = cycles() if timing else 0
        warm.begin_solve(r, layer, n, m)
        status = solve_qp_from(
            r.qp_hess, r.qp_cost, r.qp_A, r.qp_lower, r.qp_upper, r.qp_lb, r.qp_ub, n, m,
            r.qp_x, r.solver_f, r.solver_i, params[Param.PRIMAL_TOL],
            r.qp_start[warm.SOLVE : warm.SOLVE + START_SIZE],
        )
        warm.end_solve(r, layer, n)
        if timing:
            seconds = (cycles() - started) * params[Param.SECONDS_PER_CYCLE]
            if phase == Phase.POSITION_QP.value:
                memory[Memory.POS_SOLVE_TIME] += seconds
            else:
                memory[Memory.ATT_SOLVE_TIME] += seconds
        multipliers(n, m, r.solver_f, r.solver_i, r.qp_duals)
        if guard < math.inf and not near.answer_within(
            phase == Phase.POSITION_QP.value, x, r.qp_x, params, guard
        ):
            return False
        phase = advance_in(status, x, obstacles, params, flags, memory, r)
    if not timing:  # not measured: no number (an unmeasured solve is not a 0 s solve)
        memory[Memory.ATT_SOLVE_TIME] = math.nan
        if memory[Memory.POSITION_UPDATED] != 0.0:
            memory[Memory.POS_SOLVE_TIME] = math.nan
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _near_set(t, x, obstacles, params, flags, memory, r):  # type: ignore[no-untyped-def]
    """The near set (:mod:`.near`) the step may run on: ``(count, radius, bound)``, its rows
    gathered into ``r.near_table[:count]``; ``count = -1``: none (not eligible, or no
    useful near set)."""
    if (
        obstacles.shape[0] < near.NEAR_MIN_OBSTACLES
        or _misfit(x, obstacles, r) != StepError.NONE.value  # refused by the whole-table run
        or flags[Flag.NEAR_SET] == NearSet.OFF.value
        or not near.eligible(t, flags, memory)
    ):
        return -1, math.inf, 0.0
    count, radius, bound = near.find(t, x, obstacles, params, flags,
                                     memory[Memory.ACCEL_GUESS], r)
    if count >= 0:
        near.gather(obstacles, r.near_index, count, r.near_table)
    return count, radius, bound


@njit(cache=True, error_model="numpy", inline="always")
def inlined_step(t, x, obstacles, params, flags, memory, r):  # type: ignore[no-untyped-def]
    """The control step on the :class:`~quadcbf.kernels.regions.Regions` ``r``, inlined
    into its two callers: :func:`control_step_out`, which every other entry point calls, and
    the whole-flight loop (:func:`quadcbf.kernels.flight.sample_and_step`), where calling
    the compiled step made a 10 s ``dynamic15`` flight ~12 % slower (38-41 ms against
    33-34 ms; docs/performance.md). Returns ``memory[ERROR]``.

    The step on the near set stands unless its input was refused, a solve's acceleration
    went beyond ``memory[ACCEL_GUESS]`` (the near set's proof does not cover it) or it went
    where the far obstacles could matter (:func:`.near.needs_whole_table`); then the memory
    is put back as it was and the step is run on the whole table. Both runs go through the
    one site of the loop below, so that the step's code is compiled once per caller."""
    count, radius, bound = _near_set(t, x, obstacles, params, flags, memory, r)
    saved = r.saved_memory
    if count >= 0:
        for i in range(saved.shape[0]):
            saved[i] = memory[i]
    n = obstacles.shape[0]
    for run in range(2):
        on_near_set = run == 0
        if on_near_set and count < 0:
            continue
        table = r.near_table[:count] if on_near_set else obstacles[:n]
        guard = memory[Memory.ACCEL_GUESS] if on_near_set else math.inf
        if not on_near_set:
            memory[Memory.NEAR_COUNT] = -1.0
        phase = begin_in(t, x, table, params, flags, memory, r)
        stands = not on_near_set or memory[Memory.ERROR] == StepError.NONE.value
        stands = stands and _solve(phase, x, table, params, flags, memory, r, guard)
        if on_near_set and (not stands or near.needs_whole_table(memory, flags)):
            for i in range(saved.shape[0]):
                memory[i] = saved[i]
            continue
        if on_near_set:
            near.to_whole_table(memory, r, count, n)
            if flags[Flag.NEAR_SET] == NearSet.ALL_VALUES.value:
                barrier_values(x, obstacles, params, flags, -1, r.rows_h, r.values)
            memory[Memory.NEAR_COUNT] = count
            memory[Memory.NEAR_RADIUS] = radius
            memory[Memory.NEAR_BOUND] = bound
        break
    return int(memory[Memory.ERROR])


@njit(**UNCOUNTED)
def begin(t, x, obstacles, params, flags, memory, scratch_f, scratch_i):  # type: ignore[no-untyped-def]
    """Start a step (module docstring, steps 1-3); returns the phase (``DONE`` with
    ``memory[ERROR]`` set when the input is refused)."""
    return begin_in(t, x, obstacles, params, flags, memory, views(scratch_f, scratch_i))


@njit(**UNCOUNTED)
def advance(status, x, obstacles, params, flags, memory, scratch_f, scratch_i):  # type: ignore[no-untyped-def]
    """Take the status of the solve of the QP in the buffers (its answer in ``qp_x``, its
    multipliers in ``qp_duals``) and move on; returns the next phase."""
    return advance_in(status, x, obstacles, params, flags, memory, views(scratch_f, scratch_i))


@njit(**UNCOUNTED)
def step_output(memory, scratch_f, scratch_i, n_values, out):  # type: ignore[no-untyped-def]
    """Copy a finished step's answer into ``out`` (:mod:`.output`)."""
    r = views(scratch_f, scratch_i)
    write_output(memory, r.values, r.active_kind, r.active_index, n_values, out)


@njit(**UNCOUNTED)
def control_step_out(t, x, obstacles, params, flags, memory, scratch_f, scratch_i, out):  # type: ignore[no-untyped-def]
    """One whole step with the compiled solver (DAQP-compatible primal tolerance) solving
    every QP of the step, on the near set when it stands (:mod:`.near`), else on the whole
    table (:func:`inlined_step`); then, unless the input was refused or ``out`` is empty,
    its answer copied into ``out`` (:mod:`.output`). Returns ``memory[ERROR]`` (0: none;
    ``OVER_CAPACITY`` also when ``out`` is too short for the answer).

    The one compiled copy of the step: every entry point calls it (the whole-flight loop
    inlines its own, :func:`inlined_step`). The step is inlined here rather than called
    (the call cost ~0.4 µs of a ~3.5 µs step from Python; docs/performance.md)."""
    r = views(scratch_f, scratch_i)
    error = inlined_step(t, x, obstacles, params, flags, memory, r)
    if error != StepError.NONE.value or out.shape[0] == 0:
        return error
    n_values = obstacles.shape[0] + 4
    if not output_fits(memory, n_values, out):
        memory[Memory.ERROR] = StepError.OVER_CAPACITY.value
        return StepError.OVER_CAPACITY.value
    write_output(memory, r.values, r.active_kind, r.active_index, n_values, out)
    return error


@njit(**UNCOUNTED)
def control_step(t, x, obstacles, params, flags, memory, scratch_f, scratch_i):  # type: ignore[no-untyped-def]
    """:func:`control_step_out` without the copy of the answer (it stays in the memory and
    the scratch buffers); returns ``memory[ERROR]`` (0: none)."""
    return control_step_out(t, x, obstacles, params, flags, memory, scratch_f, scratch_i,
                            scratch_f[:0])
