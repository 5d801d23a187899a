"""Constraint selection: which barrier rows enter a QP, and the re-solves that keep its
answer the full QP's.

A row enters the QP when its gap to the safety boundary could close within the selection
horizon ``T`` under the worst relative motion, ``gap <= max(closing, 0) T + ½ (a_bound +
|ö|) T²``, or when it could bind for an acceleration as large as ``accel_guess``,
``c > −|G| accel_guess`` (:func:`selected`). After a solve every left-out row is checked
against the answer (:func:`put_back_violated`, for both layers); a violated one is put back
and the QP solved again. After ``MAX_RESOLVES`` re-solves the layer solves the full QP instead
(:func:`count_resolve`), so an answer a left-out row refutes is never taken.
"""

from __future__ import annotations

from numba import njit

from quadcbf.kernels.layout import MAX_RESOLVES
from quadcbf.kernels.layout import VIOLATION_TOL
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param


@njit(cache=True, error_model="numpy", inline="always")
def selected(gap, closing, obstacle_accel, c, g_norm, params, accel_guess):  # type: ignore[no-untyped-def]
    """1 when a row of ``gap``, ``closing`` speed, obstacle acceleration ``|ö|``,
    right-hand side ``c`` and ``|G|`` enters the QP (module docstring), else 0."""
    horizon = params[Param.SELECTION_HORIZON]
    reach = params[Param.ACCEL_BOUND] + obstacle_accel
    near = gap <= max(closing, 0.0) * horizon + 0.5 * reach * horizon * horizon
    return 1 if (near or c > -g_norm * accel_guess) else 0


@njit(cache=True, error_model="numpy", inline="always")
def keep_every_row(n_rows, keep):  # type: ignore[no-untyped-def]
    """Put every barrier row into the QP."""
    for j in range(n_rows):
        keep[j] = 1


@njit(cache=True, error_model="numpy", inline="always")
def count_resolve(memory, resolves_slot, full_qp_slot, n_rows, keep):  # type: ignore[no-untyped-def]
    """Count one re-solve in ``memory[resolves_slot]``; past ``MAX_RESOLVES`` the next solve
    is the full QP (``memory[full_qp_slot] = 1``, every row kept)."""
    memory[resolves_slot] += 1.0
    if memory[resolves_slot] > MAX_RESOLVES:
        memory[full_qp_slot] = 1.0
        keep_every_row(n_rows, keep)


@njit(cache=True, error_model="numpy", inline="always")
def put_back_violated(n_rows, G, c, keep, wy, wz, divisor, factor, slack, rhs_per_gz):  # type: ignore[no-untyped-def]
    """Put back every left-out row ``j`` the answer violates; returns how many. The row
    holds when ``(G_j·w) / divisor · factor + slack >= c_j + rhs_per_gz · G_jz`` (within
    ``VIOLATION_TOL`` of the right-hand side's scale). The position layer passes ``w = a``
    (``divisor = factor = 1``, no slack, ``rhs_per_gz = 0``); the attitude layer the thrust
    axis ``b(φ)`` with ``divisor = m``, ``factor = u₁``, its slack ``δ_CBF`` and
    ``rhs_per_gz = g``."""
    added = 0
    for j in range(n_rows):
        if keep[j] != 0:
            continue
        lhs = (G[j, 0] * wy + G[j, 1] * wz) / divisor * factor + slack
        rhs = c[j] + rhs_per_gz * G[j, 1]
        if lhs < rhs - VIOLATION_TOL * (1.0 + abs(rhs)):
            keep[j] = 1
            added += 1
    return added


@njit(cache=True, error_model="numpy", inline="always")
def begin_layer(memory, resolves, solve_time, stage, relax_max, relax_row, full_qp):  # type: ignore[no-untyped-def]
    """Begin a layer's solves: the next solve is its first (``memory[QP_FIRST]``), and the
    layer's slots for its re-solves, solve time, relaxation stage, largest relaxation, its
    row (-1: none) and the full-QP mark are cleared."""
    memory[Memory.QP_FIRST] = 1.0
    memory[resolves] = 0.0
    memory[solve_time] = 0.0
    memory[stage] = 0.0
    memory[relax_max] = 0.0
    memory[relax_row] = -1.0
    memory[full_qp] = 0.0
