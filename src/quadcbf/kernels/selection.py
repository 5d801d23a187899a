"""Constraint selection: which barrier rows enter a QP, and the re-solves that keep its
answer the full QP's.

A row enters the QP when its gap to the safety boundary could close within the selection
horizon ``T`` under the worst relative motion, ``gap <= max(closing, 0) T + ½ (a_bound +
|ö|) T²``, or when it could bind for an acceleration as large as ``accel_guess``,
``c > −|G| accel_guess`` (:func:`selected`). After a solve every left-out row is checked
against the answer (each layer's ``violated_rows``); a violated one is put back and the QP
solved again. After ``MAX_RESOLVES`` re-solves the layer solves the full QP instead
(:func:`count_resolve`), so an answer a left-out row refutes is never taken.
"""

from __future__ import annotations

from numba import njit

from quadcbf.kernels.layout import MAX_RESOLVES, Param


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
