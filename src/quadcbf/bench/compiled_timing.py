"""The benchmark's compiled rows: the same calls as the Python-facing rows, timed inside
compiled code with the cycle counter.

:func:`drive` loops over recorded periods (:class:`quadcbf.bench.suite.Recording`) and
calls :func:`quadcbf.kernels.step.control_step` — the very function that
``HierarchicalController.step`` calls with the compiled solver — with ``memory[STEP_PART]``
set as ``step(..., part=...)`` sets it. Before each timed unit, outside the timed span, it
prepares the controller's memory exactly as the Python-facing rows do
(:func:`quadcbf.bench.suite.prepare_memory`): time may start again, the held virtual
acceleration is the recorded one, and the two layers' status slots hold a sentinel so that
a solve can be counted afterwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from quadcbf.kernels.clock import AVAILABLE
from quadcbf.kernels.clock import cycles
from quadcbf.kernels.clock import seconds_per_cycle
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import StepPart
from quadcbf.kernels.step import control_step

#: What a layer's status slot holds before a timed unit; any solve overwrites it.
SENTINEL = -1.0


@njit(cache=True, error_model="numpy")
def _prepare(memory, accel_y, accel_z):  # type: ignore[no-untyped-def]
    memory[Memory.LAST_TIME] = -math.inf
    memory[Memory.ACCEL_Y] = accel_y
    memory[Memory.ACCEL_Z] = accel_z
    memory[Memory.POS_STATUS] = SENTINEL
    memory[Memory.ATT_STATUS] = SENTINEL


@njit(cache=True, error_model="numpy")
def drive(first_part, ticks, times, states, tables, accel, params, flags, memory, scratch_f, scratch_i, warmup, repeats, out_cycles, out_updates, out_position, out_attitude, out_errors):  # type: ignore[no-untyped-def]  # noqa: E501
    """Time ``repeats`` passes (after ``warmup`` untimed ones) over every recorded period.

    One timed unit is ``ticks`` control steps at ``times[p, :ticks]``: the first with
    ``STEP_PART = first_part``, the others natural (a 10 ms period: one full step and the
    attitude-only steps up to the next position period). Per timed unit it writes the
    cycles spent (``out_cycles``), how many of its steps ran the position layer
    (``out_updates``: the sum of ``memory[POSITION_UPDATED]``), whether the position and
    the attitude QP were solved (their status slots left the sentinel) and the sum of the
    steps' error codes.
    """
    n_periods = times.shape[0]
    k = 0
    for r in range(warmup + repeats):
        for p in range(n_periods):
            _prepare(memory, accel[p, 0], accel[p, 1])
            updates = 0.0
            errors = 0
            started = cycles()
            for j in range(ticks):
                memory[Memory.STEP_PART] = first_part if j == 0 else StepPart.NATURAL.value
                errors += control_step(
                    times[p, j], states[p, j], tables[p, j], params, flags, memory, scratch_f,
                    scratch_i,
                )
                updates += memory[Memory.POSITION_UPDATED]
            spent = cycles() - started
            if r >= warmup:
                out_cycles[k] = spent
                out_updates[k] = updates
                out_position[k] = 1 if memory[Memory.POS_STATUS] != SENTINEL else 0
                out_attitude[k] = 1 if memory[Memory.ATT_STATUS] != SENTINEL else 0
                out_errors[k] = errors
                k += 1


@dataclass(frozen=True)
class CompiledRun:
    """What :func:`time_compiled` measured: per-unit µs and the counts of :func:`drive`."""

    times_us: NDArray[np.float64]
    updates: NDArray[np.float64]
    position_solved: NDArray[np.int64]
    attitude_solved: NDArray[np.int64]
    errors: NDArray[np.int64]


def time_compiled(
    controller: object,
    first_part: int,
    ticks: int,
    times: NDArray[np.float64],
    states: NDArray[np.float64],
    tables: NDArray[np.float64],
    accel: NDArray[np.float64],
    warmup: int = 1,
    repeats: int = 3,
) -> CompiledRun:
    """Run :func:`drive` on a :class:`~quadcbf.controllers.HierarchicalController`'s own
    arrays (its solver must be the compiled one). ``times`` (P, K), ``states`` (P, K, 6),
    ``tables`` (P, K, N, columns), ``accel`` (P, 2); ``ticks <= K`` steps per unit."""
    from quadcbf.controllers.hierarchical import HierarchicalController

    if not isinstance(controller, HierarchicalController) or not controller.compiled:
        raise ValueError("the compiled rows need a HierarchicalController on the compiled solver")
    if not AVAILABLE:
        raise RuntimeError("no cycle counter on this CPU: the compiled rows need x86-64")
    if ticks > times.shape[1]:
        raise ValueError(f"{ticks} steps per unit, but only {times.shape[1]} recorded")
    controller.ensure_capacity(tables.shape[2])
    total = repeats * times.shape[0]
    out_cycles = np.zeros(total, dtype=np.int64)
    out_updates = np.zeros(total)
    out_position = np.zeros(total, dtype=np.int64)
    out_attitude = np.zeros(total, dtype=np.int64)
    out_errors = np.zeros(total, dtype=np.int64)
    drive(
        first_part, ticks, times, states, tables, accel, controller.params, controller.flags,
        controller.memory, controller.scratch_f, controller.scratch_i, warmup, repeats,
        out_cycles, out_updates, out_position, out_attitude, out_errors,
    )
    return CompiledRun(
        out_cycles * seconds_per_cycle() * 1e6, out_updates, out_position, out_attitude, out_errors
    )
