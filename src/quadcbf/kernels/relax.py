"""The prioritised relaxation of barrier rows (issue 8): every row in acceleration units,
the nearest row the last to give, walls and ground never given for a farther obstacle.

**Units.** A barrier row ``G a >= c`` is in the units of its ``h`` per s² (a disc's
``G = 2d`` makes it m²/s², a wall's m/s²). Divided by ``|G|`` it reads
``Ĝ a >= ĉ`` with ``|Ĝ| = 1``: ``ĉ - Ĝ a`` is the acceleration, in m/s², that the row falls
short by along its normal. Every slack and every logged relaxation here is in m/s².

**Priority (position layer).** When the configured position QP is infeasible, the rows are
taken in order of their *gap* (the distance left to the row's safety boundary, in metres:
``|d| - R`` for a disc, ``h`` for an ellipse and for a wall, :func:`row_gap`), nearest
first. Each row is tried hard together with the rows already hard (the tilt cone and the
thrust bounds are always hard, the CLF row keeps its slack): if that QP is feasible the row
stays hard, else it goes to the *soft* set. This is a lexicographic (prioritised)
feasibility: no row ever gives anything so that a row farther away may hold, so a wall, the
ground or the ceiling never gives for a farther obstacle, and the nearest row gives only
when the tilt and thrust limits alone make it impossible. The final QP is the hard set plus
the soft rows, each with its own share of one slack ``s >= 0`` (m/s², cost
``fallback_cbf_weight · s``): soft row ``j`` reads ``Ĝ_j a + f_j s >= ĉ_j`` with
``f_j = w_max / w_j``, so the most urgent soft row gives ``s`` and a row of lower urgency
gives proportionally more. The urgency weight is

    w_j = (1 + T_u closing_j⁺) / (gap_j⁺ + ε)²,      T_u = URGENCY_HORIZON, ε = URGENCY_EPS

(near and fast-closing rows weigh most). One slack variable with per-row factors is the
weighted min-max of the soft rows' shortfalls: the compiled solver has at most four
variables, so the per-row slacks are not decision variables.

**Attitude layer.** Its configured QP softens every barrier row with one ``δ_CBF`` in h-units
(a far disc's row is ``2|d|`` times "cheaper" per m/s² than a near one's). When that answer
relaxes a barrier row, the QP is solved again with the rows in m/s² and the same urgency
factors ``f_j`` on ``δ_CBF``, so a near row is not bought by a far one.
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels.barriers import obstacle_row
from quadcbf.kernels.barriers import wall_geometry
from quadcbf.kernels.layout import RELAX_TOL
from quadcbf.kernels.layout import URGENCY_EPS
from quadcbf.kernels.layout import URGENCY_HORIZON
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import State
from quadcbf.kernels.options import UNCOUNTED


@njit(**UNCOUNTED)
def n_obstacle_rows(n_rows, flags):  # type: ignore[no-untyped-def]
    """How many of the ``n_rows`` barrier rows are obstacle rows (the walls come last)."""
    return n_rows - (4 if flags[Flag.WALLS] != 0 else 0)


@njit(**UNCOUNTED)
def row_gap(x, obstacles, params, flags, n_rows, j):  # type: ignore[no-untyped-def]
    """``(gap, closing)`` of barrier row ``j``: metres to its safety boundary and the speed
    (m/s) at which that gap shrinks."""
    n_obs = n_obstacle_rows(n_rows, flags)
    if j < n_obs:
        row = obstacle_row(x, obstacles, j, params, flags[Flag.BARRIER_MODE])
        return row[4], row[5]
    ny, nz, offset = wall_geometry(j - n_obs, params)
    gap = (ny * x[State.Y] + nz * x[State.Z]) - offset - params[Param.INFLATION]
    return gap, -(ny * x[State.VY] + nz * x[State.VZ])


@njit(**UNCOUNTED)
def urgency(gap, closing):  # type: ignore[no-untyped-def]
    """The urgency weight ``(1 + T_u closing⁺) / (gap⁺ + ε)²`` (module docstring)."""
    g = max(gap, 0.0) + URGENCY_EPS
    return (1.0 + URGENCY_HORIZON * max(closing, 0.0)) / (g * g)


@njit(**UNCOUNTED)
def norm(G, j):  # type: ignore[no-untyped-def]
    """``|G_j|`` (1 for a row with a zero gradient, which then keeps its units)."""
    n = math.hypot(G[j, 0], G[j, 1])
    return n if n > 0.0 else 1.0


@njit(**UNCOUNTED)
def nearest_unplaced(x, obstacles, params, flags, n_rows, keep):  # type: ignore[no-untyped-def]
    """The row with ``keep == 0`` of the smallest gap (ties: the faster closing), or -1."""
    best = -1
    best_gap = math.inf
    best_closing = -math.inf
    for j in range(n_rows):
        if keep[j] != 0:
            continue
        gap, closing = row_gap(x, obstacles, params, flags, n_rows, j)
        if best < 0 or gap < best_gap or (gap == best_gap and closing > best_closing):
            best = j
            best_gap = gap
            best_closing = closing
    return best


@njit(**UNCOUNTED)
def max_urgency(x, obstacles, params, flags, n_rows, keep, code):  # type: ignore[no-untyped-def]
    """The largest urgency weight over the rows with ``keep == code`` (``code < 0``: every
    row with ``keep != 0``); 0 if there is none."""
    w_max = 0.0
    for j in range(n_rows):
        if (code < 0 and keep[j] == 0) or (code >= 0 and keep[j] != code):
            continue
        gap, closing = row_gap(x, obstacles, params, flags, n_rows, j)
        w_max = max(w_max, urgency(gap, closing))
    return w_max


@njit(**UNCOUNTED)
def factor(x, obstacles, params, flags, n_rows, j, w_max):  # type: ignore[no-untyped-def]
    """Row ``j``'s share ``f_j = w_max / w_j >= 1`` of the relaxation slack."""
    gap, closing = row_gap(x, obstacles, params, flags, n_rows, j)
    return w_max / urgency(gap, closing)


@njit(**UNCOUNTED)
def shortfall(n_rows, G, c, keep, ay, az):  # type: ignore[no-untyped-def]
    """``(largest shortfall in m/s², its row or -1, rows short by > RELAX_TOL)`` of the kept
    rows ``G a >= c`` at ``a = (ay, az)``."""
    worst = 0.0
    row = -1
    count = 0
    for j in range(n_rows):
        if keep[j] == 0:
            continue
        short = c[j] - (G[j, 0] * ay + G[j, 1] * az)
        if short <= 0.0:  # met: no shortfall (and no |G| to compute)
            continue
        s = short / norm(G, j)
        if s > RELAX_TOL:
            count += 1
            if s > worst:
                worst = s
                row = j
    return worst, row, count
