"""The near set: the obstacles whose barrier rows constraint selection could keep, found
without a row per obstacle, so that a step among thousands of obstacles costs about what a
step among the few near ones costs (issue 13).

**Why the other rows cannot matter.** Constraint selection (:mod:`.selection`) leaves a row
out when its gap cannot close within the horizon and ``c/|G| < -accel_guess``; a row with
``c/|G| < -accel_guess`` holds for every answer with ``|a| <= accel_guess``, since
``G·a >= -|G||a| > c``. The *far bound* bounds both tests for every obstacle whose centre
is at least ``d`` away, from the largest bounding radius ``bound``, speed and acceleration of
the table: with ``R = bound + inflation`` and ``|w| <= |v| + speed``, every row has ``gap >=
d - R``, ``closing <= |w|`` and ``c/|G| <= accel + β|w| - α (d² - R²)/(2d)`` (disc rows; an
ellipse row's ``-αh`` is at most ``-α(d - R)``, smaller still). So the row is far when ``d -
R`` exceeds the horizon's reach and ``α (d² - R²)/(2d) > accel_guess + accel + β|w|``, each
with ``FAR_MARGIN`` to spare. Both tests grow with ``d``, so there is one distance
:func:`far_radius` beyond which every obstacle passes them. The near set is the obstacles
whose centre lies within it; a step on the near set (:func:`quadcbf.kernels.step.inlined_step`)
sees the rows selection keeps, in the same order, so its QPs are the whole table's, bit for
bit, **as long as** every solve's acceleration stays within ``accel_guess`` (the far rows
are then met, and the whole table's re-checks put none of them back) and nothing reads the
far obstacles in another way (the relaxation and the full-QP fall-back keep every row, the
backup manoeuvre rolls out against the table). :func:`needs_whole_table` names those cases;
the step then runs again on the whole table from the memory it started with, so the answer
is always the whole table's.

**Finding it.** A table given step by step is scanned (:func:`scan`: one squared distance
per obstacle, after one pass for the finiteness and the largest radius, speed and
acceleration). In the compiled flight the motion laws are known, and with them bounds on
every obstacle's speed ``v̄`` and acceleration ``ā`` for all time
(:func:`quadcbf.kernels.motion.law_bounds`). The table is binned into a uniform grid
(:func:`build_grid`, :mod:`.spatial`) at a time ``t₀``; at ``t`` every obstacle is within
``v̄ |t - t₀|`` (its *drift*, :func:`drift`) of where it was binned, so a step visits only
the cells within the radius plus the drift (:func:`grid_query`), and the flight evaluates
the motion laws of only the obstacles binned there (:func:`candidates`). The grid is binned
again once the drift reaches ``REBIN_CELLS`` cells (:func:`rebin_due`; never, for a static
table). A step's cost then no longer grows with the table; the re-binning is one pass over
it every ``REBIN_CELLS · cell / v̄`` seconds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadcbf.kernels import spatial
from quadcbf.kernels.barriers import collision_clearance
from quadcbf.kernels.barriers import shape_gap
from quadcbf.kernels.barriers import wall_hit
from quadcbf.kernels.finite import all_finite
from quadcbf.kernels.layout import BarrierMode
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import LagCompensation
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import NearSet
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import RowKind
from quadcbf.kernels.layout import State
from quadcbf.kernels.layout import StepPart
from quadcbf.kernels.options import COUNTED
from quadcbf.kernels.options import UNCOUNTED

#: below this many obstacles the whole table is used (the near set would save nothing)
NEAR_MIN_OBSTACLES = 256
#: relative widening of :func:`far_radius` over the exact threshold (rounding of the tests)
RADIUS_SLACK = 1e-9
#: obstacles per grid cell on average
PER_CELL = 8.0
#: a near set holding more than this fraction of the table is not used
NEAR_MAX_FRACTION = 0.5
#: a grid of movers is binned again once they can have moved this many cells (its drift)
REBIN_CELLS = 0.5
#: the entries of ``regions.grid_real``: the grid's geometry (:mod:`.spatial`), the largest
#: bounding radius, the bounds on every obstacle's speed and acceleration while the grid
#: stands, and the time its obstacles were binned at
GRID_Y0, GRID_Z0, GRID_CELL, GRID_BOUND, GRID_SPEED, GRID_ACCEL, GRID_BINNED_AT = range(7)


#: a distance is far only when the far bound clears selection's tests by this much
#: (relative): the rows' rounding can never turn the decision
FAR_MARGIN = 1e-6


@njit(cache=True, error_model="numpy", inline="always")
def far_radius(params, vehicle_speed, bound, speed, accel, time_varying, accel_guess):  # type: ignore[no-untyped-def]
    """The centre distance ``D`` beyond which the far bound (module docstring) holds for
    every obstacle of bounding radius ``<= bound``, speed ``<= speed`` and acceleration
    ``<= accel`` (``inf`` when no distance does: ``α <= 0``).

    With ``R = bound + inflation``, the bound asks ``d - R > reach (1 + μ) + μ`` and
    ``α (d² - R²) / (2d) > P`` with ``P = pull (1 + μ) + μ`` (``μ = FAR_MARGIN``); the
    second holds for ``d > P/α + sqrt((P/α)² + R²)``. ``D`` is the larger of the two
    thresholds, widened by ``RADIUS_SLACK``."""
    alpha = params[Param.CBF_ALPHA]
    if not alpha > 0.0:
        return math.inf
    moving = 1.0 if time_varying else 0.0
    horizon = params[Param.SELECTION_HORIZON]
    R = bound + params[Param.INFLATION]
    w = vehicle_speed + moving * speed
    a_obs = moving * accel
    reach = w * horizon + 0.5 * (params[Param.ACCEL_BOUND] + a_obs) * horizon * horizon
    by_reach = R + reach * (1.0 + FAR_MARGIN) + FAR_MARGIN
    pull = accel_guess + a_obs + params[Param.CBF_BETA] * w
    ratio = (pull * (1.0 + FAR_MARGIN) + FAR_MARGIN) / alpha
    by_push = ratio + math.sqrt(ratio * ratio + R * R)
    return max(by_reach, by_push) * (1.0 + RADIUS_SLACK) + RADIUS_SLACK


@njit(**UNCOUNTED)
def table_extent(table):  # type: ignore[no-untyped-def]
    """``(largest bounding radius, largest speed, largest acceleration)`` of the table's
    obstacles (zeros for an empty table)."""
    bound = 0.0
    speed2 = 0.0
    accel2 = 0.0
    for j in range(table.shape[0]):
        vy = table[j, Obstacle.VELOCITY_Y]
        vz = table[j, Obstacle.VELOCITY_Z]
        ay = table[j, Obstacle.ACCEL_Y]
        az = table[j, Obstacle.ACCEL_Z]
        bound = max(bound, table[j, Obstacle.BOUND])
        speed2 = max(speed2, vy * vy + vz * vz)
        accel2 = max(accel2, ay * ay + az * az)
    return bound, math.sqrt(speed2), math.sqrt(accel2)


@njit(**UNCOUNTED)
def scan(py, pz, table, radius, near_index):  # type: ignore[no-untyped-def]
    """The obstacles whose centre is within ``radius`` of ``(py, pz)``, in table order,
    into ``near_index``; returns how many."""
    count = 0
    r2 = radius * radius
    for j in range(table.shape[0]):
        count = spatial.take_if_within(table, j, py, pz, r2, near_index, count)
    return count


@njit(**COUNTED)
def build_grid(table, r, binned_at, speed, accel):  # type: ignore[no-untyped-def]
    """Bin ``table`` (the obstacles at time ``binned_at``) into the grid of regions ``r``
    (``grid_*``, :mod:`.spatial`) and mark it built. ``speed`` and ``accel`` bound every
    obstacle's speed and acceleration from ``binned_at`` on while the grid stands (the
    caller's promise, from the motion laws; the table's own are taken where larger: pass
    zeros for a static table). A table that is not finite, too small for the near set or
    whose grid does not fit is left unbinned (``grid_shape[0] = 0``). Returns whether it
    was built."""
    r.grid_shape[0] = 0
    n = table.shape[0]
    if n < NEAR_MIN_OBSTACLES or not all_finite(table):
        return False
    y0, z0, cell, n_y, n_z = spatial.geometry(table, PER_CELL)
    if n_y * n_z + 1 > r.grid_starts.shape[0]:
        return False
    cell_of = np.empty(n, dtype=np.int64)
    spatial.build(table, y0, z0, cell, n_y, n_z, r.grid_starts, r.grid_order, cell_of)
    bound, table_speed, table_accel = table_extent(table)
    # in the order of the GRID_* entries
    real = (y0, z0, cell, bound, max(speed, table_speed), max(accel, table_accel), binned_at)
    for i in range(len(real)):
        r.grid_real[i] = real[i]
    r.grid_shape[1] = n_y
    r.grid_shape[2] = n_z
    r.grid_shape[0] = 1
    return True


@njit(cache=True, error_model="numpy", inline="always")
def drift(t, r):  # type: ignore[no-untyped-def]
    """How far any obstacle of the built grid of regions ``r`` can be at ``t`` from where it
    was binned: ``v̄ |t - t₀|``, widened by a relative 10⁻⁹ (0 for a static table)."""
    speed = r.grid_real[GRID_SPEED]
    if speed == 0.0:
        return 0.0
    return speed * abs(t - r.grid_real[GRID_BINNED_AT]) * (1.0 + 1e-9) + 1e-9


@njit(cache=True, error_model="numpy", inline="always")
def rebin_due(t, r):  # type: ignore[no-untyped-def]
    """Whether the built grid of regions ``r`` should be binned again at ``t``: its drift
    has reached ``REBIN_CELLS`` cells."""
    return r.grid_shape[0] != 0 and drift(t, r) > REBIN_CELLS * r.grid_real[GRID_CELL]


@njit(**UNCOUNTED)
def clear_grid(r):  # type: ignore[no-untyped-def]
    """Forget the grid of regions ``r`` (the next steps scan their tables)."""
    r.grid_shape[0] = 0


@njit(**UNCOUNTED)
def grid_query(py, pz, radius, t, table, r):  # type: ignore[no-untyped-def]
    """:func:`scan` at ``t`` through the built grid of regions ``r``: only the cells whose
    nearest point is within ``radius`` plus the :func:`drift` are visited (every obstacle
    now within ``radius`` was binned in one of them); the result is sorted into table order
    (:func:`heap_sort`). Returns how many."""
    count = spatial.within(
        py, pz, radius, radius + drift(t, r), table, r.grid_real[GRID_Y0],
        r.grid_real[GRID_Z0], r.grid_real[GRID_CELL], r.grid_shape[1], r.grid_shape[2],
        r.grid_starts, r.grid_order, r.near_index,
    )
    heap_sort(r.near_index, count)
    return count


@njit(**UNCOUNTED)
def candidates(py, pz, reach, t, table, r, out):  # type: ignore[no-untyped-def]
    """Every obstacle of ``table`` binned in the built grid of regions ``r`` that can be
    within ``reach`` of ``(py, pz)`` at ``t`` (binned in a cell within ``reach`` plus the
    :func:`drift`), into ``out``, cell by cell; returns how many. Reads no row of
    ``table`` (the rows not yet evaluated at ``t`` may be stale)."""
    return spatial.within(
        py, pz, math.inf, reach + drift(t, r), table, r.grid_real[GRID_Y0],
        r.grid_real[GRID_Z0], r.grid_real[GRID_CELL], r.grid_shape[1], r.grid_shape[2],
        r.grid_starts, r.grid_order, out,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _sift_down(a, start, end):  # type: ignore[no-untyped-def]
    root = start
    while 2 * root + 1 < end:
        child = 2 * root + 1
        if child + 1 < end and a[child] < a[child + 1]:
            child += 1
        if a[root] >= a[child]:
            return
        a[root], a[child] = a[child], a[root]
        root = child


@njit(**UNCOUNTED)
def heap_sort(a, count):  # type: ignore[no-untyped-def]
    """Sort ``a[:count]`` ascending in place (heapsort: no allocation, ``O(k log k)``)."""
    for start in range(count // 2 - 1, -1, -1):
        _sift_down(a, start, count)
    for end in range(count - 1, 0, -1):
        a[0], a[end] = a[end], a[0]
        _sift_down(a, 0, end)


@njit(cache=True, error_model="numpy", inline="always")
def eligible(t, flags, memory):  # type: ignore[no-untyped-def]
    """Whether a step at ``t`` (among at least ``NEAR_MIN_OBSTACLES``: the caller's test)
    may run on the near set: the set is on, selection decides the rows, the barriers are
    the disc/ellipse rows of :mod:`.barriers` at the current state (no collision cone, no
    lag prediction), and no backup manoeuvre is being held (it rolls out against the whole
    table)."""
    mode = flags[Flag.BARRIER_MODE]
    return (
        flags[Flag.NEAR_SET] != NearSet.OFF.value
        and flags[Flag.SELECTION] != 0
        and (mode == BarrierMode.TIME_VARYING.value or mode == BarrierMode.TIME_INVARIANT.value)
        and flags[Flag.LAG_COMPENSATION] == LagCompensation.NONE.value
        and not (flags[Flag.BACKUP] != 0 and t < memory[Memory.BACKUP_UNTIL])
    )


@njit(**UNCOUNTED)
def find(t, x, obstacles, params, flags, accel_guess, r):  # type: ignore[no-untyped-def]
    """The near set of state ``x`` at ``t`` into ``r.near_index`` (through the grid when one
    is built, else by :func:`scan`); returns ``(count, radius, bound)``, ``count = -1`` when
    the whole table should be used (not finite, or the set is most of the table)."""
    n = obstacles.shape[0]
    if r.grid_shape[0] != 0:
        bound = r.grid_real[GRID_BOUND]
        speed = r.grid_real[GRID_SPEED]
        accel = r.grid_real[GRID_ACCEL]
    else:
        if not all_finite(obstacles):
            return -1, math.inf, 0.0
        bound, speed, accel = table_extent(obstacles)
    vehicle_speed = math.sqrt(x[State.VY] * x[State.VY] + x[State.VZ] * x[State.VZ])
    time_varying = flags[Flag.BARRIER_MODE] == BarrierMode.TIME_VARYING.value
    radius = far_radius(params, vehicle_speed, bound, speed, accel, time_varying, accel_guess)
    if not radius < math.inf:
        return -1, radius, bound
    if r.grid_shape[0] != 0:
        count = grid_query(x[State.Y], x[State.Z], radius, t, obstacles, r)
    else:
        count = scan(x[State.Y], x[State.Z], obstacles, radius, r.near_index)
    if count > NEAR_MAX_FRACTION * n:
        return -1, radius, bound
    return count, radius, bound


@njit(**UNCOUNTED)
def gather(obstacles, near_index, count, out):  # type: ignore[no-untyped-def]
    """``out[i] = obstacles[near_index[i]]`` for ``i < count``."""
    for i in range(count):
        j = near_index[i]
        for col in range(obstacles.shape[1]):
            out[i, col] = obstacles[j, col]


@njit(cache=True, error_model="numpy", inline="always")
def answer_within(phase_is_position, x, qp_x, params, guard):  # type: ignore[no-untyped-def]
    """Whether a solve's acceleration is within ``guard``: the position QP's ``a``, or the
    attitude QP's ``u₁ b(φ)/m - g e_z`` (what its barrier rows are checked at)."""
    if phase_is_position:
        return math.hypot(qp_x[0], qp_x[1]) <= guard
    per_mass = qp_x[0] / params[Param.MASS]
    ay = -math.sin(x[State.PHI]) * per_mass
    az = math.cos(x[State.PHI]) * per_mass - params[Param.GRAVITY]
    return math.hypot(ay, az) <= guard


@njit(cache=True, error_model="numpy", inline="always")
def needs_whole_table(memory, flags):  # type: ignore[no-untyped-def]
    """Whether a step on the near set went where the far obstacles could matter: a position
    update that fell back (relaxed, braked, backup), was sent to the full QP or gave a
    row with the backup on (its manoeuvre may run); an attitude layer sent to its full QP,
    its relaxation or its emergency law."""
    if memory[Memory.POSITION_UPDATED] != 0.0 and (
        memory[Memory.POS_FALLBACK] != Fallback.NONE.value
        or memory[Memory.POS_FULL_QP] != 0.0
        or memory[Memory.RELAX_STAGE] != 0.0
        or (flags[Flag.BACKUP] != 0 and memory[Memory.POS_RELAX_ROW] >= 0.0)
    ):
        return True
    return (
        memory[Memory.ATT_FULL_QP] != 0.0
        or memory[Memory.ATT_STAGE] != 0.0
        or memory[Memory.ATT_FALLBACK] != Fallback.NONE.value
    )


@njit(cache=True, error_model="numpy", inline="always")
def _whole_row(row, r, count, n):  # type: ignore[no-untyped-def]
    """Barrier row ``row`` of the near set's layout (its obstacles, then the walls) in the
    whole table's (``-1``, none, stays)."""
    if row < 0.0:
        return row
    if row < count:
        return float(r.near_index[int(row)])
    return row + (n - count)


@njit(**UNCOUNTED)
def to_whole_table(memory, r, count, n):  # type: ignore[no-untyped-def]
    """Rewrite what a step on the near set reports in the whole table's terms: the row
    count, the rows of the largest shortfalls and of the active set (obstacle rows through
    ``near_index``), and the barrier values (the walls' at ``n + side``; the near
    obstacles' at their rows; the others' only with ``NearSet.ALL_VALUES``, by the
    caller)."""
    memory[Memory.ROW_COUNT] += n - count
    if memory[Memory.POSITION_UPDATED] != 0.0:
        memory[Memory.POS_RELAX_ROW] = _whole_row(memory[Memory.POS_RELAX_ROW], r, count, n)
    if memory[Memory.STEP_PART] != StepPart.POSITION.value:
        memory[Memory.ATT_RELAX_ROW] = _whole_row(memory[Memory.ATT_RELAX_ROW], r, count, n)
    if memory[Memory.POSITION_UPDATED] != 0.0:
        for i in range(int(memory[Memory.POS_N_ACTIVE])):
            if r.active_kind[i] == RowKind.OBSTACLE.value:
                r.active_index[i] = r.near_index[r.active_index[i]]
    values = r.values
    # walls first (their new rows are past every near obstacle's old one), then the
    # obstacles from the last (each one's new row is at least its old one)
    for side in range(3, -1, -1):
        values[n + side] = values[count + side]
    for i in range(count - 1, -1, -1):
        values[r.near_index[i]] = values[i]


@njit(cache=True, error_model="numpy", inline="always")
def rows_finite(table, index, count):  # type: ignore[no-untyped-def]
    """Whether the rows ``index[:count]`` of ``table`` are finite."""
    for i in range(count):
        row = table[index[i]]
        for col in range(row.shape[0]):
            if not math.isfinite(row[col]):
                return False
    return True


@njit(**UNCOUNTED)
def settles_clearance(x, obstacles, radius, near_index, count, near_radius, bound):  # type: ignore[no-untyped-def]
    """Whether :func:`clearance` takes the smallest gap from the near set (it does not read
    any other obstacle then)."""
    if count <= 0:
        return False
    return _near_gap(x, obstacles, radius, near_index, count, near_radius, bound)[2]


@njit(cache=True, error_model="numpy", inline="always")
def _near_gap(x, obstacles, radius, near_index, count, near_radius, bound):  # type: ignore[no-untyped-def]
    """``(smallest gap, its obstacle, whether no obstacle outside the set can be nearer)``
    over the ``count > 0`` obstacles of the near set."""
    py = x[State.Y]
    pz = x[State.Z]
    j_min = -1
    gap_min = math.inf
    for i in range(count):
        j = near_index[i]
        gap = shape_gap(py, pz, obstacles, j, radius)
        if j_min < 0 or gap < gap_min:
            gap_min = gap
            j_min = j
    beyond = near_radius - bound - radius
    return gap_min, j_min, gap_min < beyond - 1e-9 * (1.0 + abs(beyond))


@njit(**UNCOUNTED)
def clearance(x, obstacles, radius, arena, near_index, count, near_radius, bound):  # type: ignore[no-untyped-def]
    """:func:`.barriers.collision_clearance` from the near set of the step at ``x``
    (``count`` obstacles within ``near_radius``, bounding radii ``<= bound``): every other
    obstacle's centre is farther than ``near_radius``, so its gap exceeds ``near_radius -
    bound - radius``; when the near set's smallest gap is below that, it is the table's
    (ties: the first in table order, as the whole pass). Otherwise, or without a near set
    (``count < 0``), the whole pass."""
    if count <= 0:
        return collision_clearance(x, obstacles, radius, arena)
    gap_min, j_min, settled = _near_gap(x, obstacles, radius, near_index, count, near_radius,
                                        bound)
    if not settled:
        return collision_clearance(x, obstacles, radius, arena)
    if gap_min < 0.0:
        return Hit.OBSTACLE.value, j_min, gap_min, j_min
    hit, side = wall_hit(x[State.Y], x[State.Z], radius, arena)
    return hit, side, gap_min, j_min
