"""The scratch buffers of a controller, cut into named regions.

A controller owns one float and one int scratch array sized for ``capacity`` barrier rows
(obstacles + 4 walls). :func:`scratch_sizes` gives their lengths and :func:`views` the named
regions as views, in Python and in compiled code alike (one definition of the cut).

Float regions: the barrier rows ``G a >= c`` (``rows_G``, ``rows_c``, ``rows_h``), the barrier
values of every obstacle and wall for the log (``values``), the QP in the solver's form
(``qp_hess`` the diagonal of ``H``, ``qp_cost`` = ``f``, ``qp_A``, ``qp_lower``, ``qp_upper``,
``qp_lb``, ``qp_ub``), its answer ``qp_x`` and multipliers ``qp_duals`` (``[bounds; rows]``),
and the compiled solver's float workspace. Int regions: which barrier rows are in the QP
(``rows_keep``), the row-layout descriptor of the QP (``qp_row_kind``, ``qp_row_index``: see
:class:`~quadcbf.kernels.layout.RowKind`), the constraints active at the position layer's
last answer (``active_kind``, ``active_index``; kept while the attitude QP reuses the
buffers) and the solver's int workspace.

The near set (:mod:`.near`) has its own regions: the table of the obstacles that could
matter (``near_table``, float; ``near_index``, their rows in the whole table, int), the
memory saved before a step on the near set (``saved_memory``) and before a flight's tick
whose far movers were not evaluated (``tick_memory``, :mod:`.flight`), and a uniform grid over
the table (``grid_real``: ``y0, z0, cell``, the largest bound, the bounds on every
obstacle's speed and acceleration while the grid stands, the time it was binned at;
``grid_shape``: ``built, n_y, n_z``; ``grid_starts``, ``grid_order``: :mod:`.spatial`'s cell
slices and order).
"""

from __future__ import annotations

import math
from collections import namedtuple

from numba import njit

from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import RowKind
from quadcbf.kernels.warm import REGION_SIZE as START_REGION_SIZE
from quadcbf.qp.compiled import N_MAX
from quadcbf.qp.compiled import float_workspace_size
from quadcbf.qp.compiled import int_workspace_size

#: The named regions of a controller's scratch arrays (module docstring).
Regions = namedtuple(
    "Regions",
    [
        "rows_G", "rows_c", "rows_h", "values", "qp_hess", "qp_cost", "qp_A", "qp_lower",
        "qp_upper", "qp_lb", "qp_ub", "qp_x", "qp_duals", "solver_f", "rows_keep",
        "qp_row_kind", "qp_row_index", "active_kind", "active_index", "solver_i",
        "near_table", "saved_memory", "tick_memory", "grid_real", "near_index", "grid_shape",
        "grid_starts", "grid_order", "qp_start",
    ],
)

#: QP rows beyond the barrier rows: the CLF row, two tilt rows (position) or the tilt barrier
#: and two rotor rows (attitude).
EXTRA_ROWS = 4

#: ``grid_real`` and ``grid_shape`` entries (module docstring)
GRID_REAL = 7
GRID_SHAPE = 3
#: cells beyond ``capacity / per_cell`` a grid may need (its rounding at the sides: at most
#: ``n_y + n_z + 1`` with ``n_y, n_z <= 1024``, :func:`quadcbf.kernels.spatial.geometry`)
GRID_EXTRA_CELLS = 2050


@njit(cache=True)
def qp_rows_max(capacity):  # type: ignore[no-untyped-def]
    """The most QP rows a layer can have with ``capacity`` barrier rows."""
    return capacity + EXTRA_ROWS


@njit(cache=True)
def scratch_sizes(capacity):  # type: ignore[no-untyped-def]
    """``(float length, int length)`` of the scratch arrays for ``capacity`` barrier rows."""
    m = qp_rows_max(capacity)
    floats = 5 * capacity + 5 * N_MAX + 3 * m + m * N_MAX + N_MAX + m + float_workspace_size(m)
    floats += capacity * OBSTACLE_COLUMNS + 2 * MEMORY_SIZE + GRID_REAL + START_REGION_SIZE
    ints = 1 + capacity + 4 * m + int_workspace_size(m)
    ints += capacity + GRID_SHAPE + (capacity + GRID_EXTRA_CELLS + 1) + capacity
    return floats, ints


@njit(cache=True, inline="always")
def views(scratch_f, scratch_i):  # type: ignore[no-untyped-def]
    """The :class:`Regions` (module docstring) of scratch arrays made by
    :func:`scratch_sizes`; ``scratch_i[0]`` holds the capacity."""
    capacity = scratch_i[0]
    m = qp_rows_max(capacity)
    at = 0
    rows_G = scratch_f[at : at + 2 * capacity].reshape((capacity, 2))
    at += 2 * capacity
    rows_c = scratch_f[at : at + capacity]
    at += capacity
    rows_h = scratch_f[at : at + capacity]
    at += capacity
    values = scratch_f[at : at + capacity]
    at += capacity
    qp_hess = scratch_f[at : at + N_MAX]
    at += N_MAX
    qp_cost = scratch_f[at : at + N_MAX]
    at += N_MAX
    qp_A = scratch_f[at : at + m * N_MAX].reshape((m, N_MAX))
    at += m * N_MAX
    qp_lower = scratch_f[at : at + m]
    at += m
    qp_upper = scratch_f[at : at + m]
    at += m
    qp_lb = scratch_f[at : at + N_MAX]
    at += N_MAX
    qp_ub = scratch_f[at : at + N_MAX]
    at += N_MAX
    qp_x = scratch_f[at : at + N_MAX]
    at += N_MAX
    qp_duals = scratch_f[at : at + N_MAX + m]
    at += N_MAX + m
    near_table = scratch_f[at : at + capacity * OBSTACLE_COLUMNS].reshape(
        (capacity, OBSTACLE_COLUMNS)
    )
    at += capacity * OBSTACLE_COLUMNS
    saved_memory = scratch_f[at : at + MEMORY_SIZE]
    at += MEMORY_SIZE
    tick_memory = scratch_f[at : at + MEMORY_SIZE]
    at += MEMORY_SIZE
    grid_real = scratch_f[at : at + GRID_REAL]
    at += GRID_REAL
    qp_start = scratch_f[at : at + START_REGION_SIZE]
    at += START_REGION_SIZE
    solver_f = scratch_f[at:]
    at_i = 1
    rows_keep = scratch_i[at_i : at_i + capacity]
    at_i += capacity
    qp_row_kind = scratch_i[at_i : at_i + m]
    at_i += m
    qp_row_index = scratch_i[at_i : at_i + m]
    at_i += m
    active_kind = scratch_i[at_i : at_i + m]
    at_i += m
    active_index = scratch_i[at_i : at_i + m]
    at_i += m
    near_index = scratch_i[at_i : at_i + capacity]
    at_i += capacity
    grid_shape = scratch_i[at_i : at_i + GRID_SHAPE]
    at_i += GRID_SHAPE
    grid_starts = scratch_i[at_i : at_i + capacity + GRID_EXTRA_CELLS + 1]
    at_i += capacity + GRID_EXTRA_CELLS + 1
    grid_order = scratch_i[at_i : at_i + capacity]
    at_i += capacity
    solver_i = scratch_i[at_i:]
    return Regions(
        rows_G,
        rows_c,
        rows_h,
        values,
        qp_hess,
        qp_cost,
        qp_A,
        qp_lower,
        qp_upper,
        qp_lb,
        qp_ub,
        qp_x,
        qp_duals,
        solver_f,
        rows_keep,
        qp_row_kind,
        qp_row_index,
        active_kind,
        active_index,
        solver_i,
        near_table,
        saved_memory,
        tick_memory,
        grid_real,
        near_index,
        grid_shape,
        grid_starts,
        grid_order,
        qp_start,
    )


@njit(cache=True, error_model="numpy", inline="always")
def put_row(r, m, a0, a1, a2, a3, low, high, kind, index):  # type: ignore[no-untyped-def]
    """QP row ``m`` of regions ``r``: ``low <= a · x <= high``, with its row-layout
    descriptor ``(kind, index)`` (:class:`~quadcbf.kernels.layout.RowKind`)."""
    r.qp_A[m, 0] = a0
    r.qp_A[m, 1] = a1
    r.qp_A[m, 2] = a2
    r.qp_A[m, 3] = a3
    r.qp_lower[m] = low
    r.qp_upper[m] = high
    r.qp_row_kind[m] = kind
    r.qp_row_index[m] = index


@njit(cache=True, error_model="numpy", inline="always")
def put_barrier_row(r, m, j, n_obstacle_rows, a0, a1, a2, a3, low):  # type: ignore[no-untyped-def]
    """QP row ``m`` of regions ``r``: ``a · x >= low`` for barrier row ``j`` (an obstacle's
    below ``n_obstacle_rows``, else a wall's), with its row-layout descriptor."""
    if j < n_obstacle_rows:
        put_row(r, m, a0, a1, a2, a3, low, math.inf, RowKind.OBSTACLE.value, j)
    else:
        put_row(r, m, a0, a1, a2, a3, low, math.inf, RowKind.WALL.value, j - n_obstacle_rows)
