"""The position-level CLF-CBF-QP (paper eqs. 4-6 and 18-19): assembly and its layer logic.

Decision ``x = (a_y, a_z, δ[, δ_cbf])``, the virtual acceleration and the slacks (with
``Objective.NOMINAL`` the objective is ``|a - a_nom|²`` and there is no CLF row: the layer is
a safety filter of a nominal acceleration ``a_nom``):

    minimise   |a|² + p δ            (or p δ² with a quadratic slack)  [+ λ δ_cbf]
    subject to Lᵀa - δ <= c_V + Lᵀa_ref               CLF  V̇_p + γV_p <= δ
               G_j a [+ δ | + δ_cbf] >= c_j           obstacle and wall HOCBFs (kept rows)
               ±a_y - tan(φ_max) a_z <= tan(φ_max) g  tilt cone
               -g <= a_z <= (u1_max/m) cos(φ_max) - g thrust bounds (inner polytope of
                                                      |a + g e_z| <= u1_max/m)
               δ, δ_cbf >= 0.

CLF: the Riccati CLF of the double-integrator error ``e = p - p_ref``, ``ė = v - v_ref`` per
axis, ``V = p_pos |e|² + 2 p_cross eᵀė + p_vel |ė|²``; ``V̇ = 2(p_pos eᵀė + p_cross |ė|²)
+ Lᵀ(a - a_ref)`` with ``L = 2(p_cross e + p_vel ė)``.

The layer (:func:`digest`, called after each solve): with constraint selection, every
left-out row the answer violates is put back and the QP solved again (at most
``MAX_RESOLVES`` times, then the full QP: :mod:`.selection`, the count reported); a QP that
is infeasible or fails is solved again with every barrier row softened by a separate slack
of weight ``fallback_cbf_weight`` (``Fallback.RELAXED``); if that fails too the layer brakes,
``a = -k v`` within the tilt and thrust bounds (``Fallback.EMERGENCY``). With
``Flag.BACKUP`` the brake is replaced, and a relaxed answer that gives a row nearer than
``Param.BACKUP_GAP`` challenged, by the backup manoeuvre of :mod:`.escape`
(``Fallback.BACKUP``: :func:`take_backup`).
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels import escape
from quadcbf.kernels import relax
from quadcbf.kernels import selection
from quadcbf.kernels.clf import clf_row
from quadcbf.kernels.layout import ACCEL_MARGIN
from quadcbf.kernels.layout import BRAKE_GAIN
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Objective
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import QPStatus
from quadcbf.kernels.layout import Relaxation
from quadcbf.kernels.layout import RowKind
from quadcbf.kernels.layout import SlackMode
from quadcbf.kernels.layout import State
from quadcbf.kernels.options import UNCOUNTED
from quadcbf.kernels.regions import put_barrier_row
from quadcbf.kernels.regions import put_row


@njit(cache=True, error_model="numpy", inline="always")
def assemble(x, memory, params, flags, n_rows, r):  # type: ignore[no-untyped-def]
    """The QP of the module docstring over the kept barrier rows (regions ``r``), with the
    slack mode and weight of ``memory[QP_SLACK_MODE]``, ``memory[QP_SLACK_WEIGHT]``; writes
    the row-layout descriptor and returns ``(n, m, V_p)``."""
    G, c, keep = r.rows_G, r.rows_c, r.rows_keep
    hess, cost, lb, ub = r.qp_hess, r.qp_cost, r.qp_lb, r.qp_ub
    slack_mode = int(memory[Memory.QP_SLACK_MODE])
    slack_weight = memory[Memory.QP_SLACK_WEIGHT]
    ey = x[State.Y] - memory[Memory.REF_PY]
    ez = x[State.Z] - memory[Memory.REF_PZ]
    edy = x[State.VY] - memory[Memory.REF_VY]
    edz = x[State.VZ] - memory[Memory.REF_VZ]
    n = 4 if slack_mode == SlackMode.SEPARATE.value else 3
    g = params[Param.GRAVITY]
    tan_tilt = params[Param.TAN_MAX_TILT]
    for i in range(4):
        hess[i] = 0.0
        cost[i] = 0.0
    hess[0] = 2.0
    hess[1] = 2.0
    if flags[Flag.CLF_SLACK_QUADRATIC] == 0:
        cost[2] = params[Param.CLF_SLACK_WEIGHT]
    else:
        hess[2] = 2.0 * params[Param.CLF_SLACK_WEIGHT]
    if n == 4:
        cost[3] = slack_weight
    lb[0] = -math.inf
    ub[0] = math.inf
    lb[1] = -g
    ub[1] = params[Param.ACCEL_Z_MAX]
    for i in range(2, 4):
        lb[i] = 0.0
        ub[i] = math.inf
    V, clf_grad_y, clf_grad_z, clf_bound = clf_row(params, Param.CLF_P_POS, ey, ez, edy, edz)
    m = 0
    if flags[Flag.OBJECTIVE] == Objective.NOMINAL.value:
        # |a - a_nom|² = |a|² - 2 a_nomᵀa + const: no CLF row, no reference
        cost[0] = -2.0 * memory[Memory.NOMINAL_AY]
        cost[1] = -2.0 * memory[Memory.NOMINAL_AZ]
        V = math.nan
    else:
        bound = clf_bound + (
            clf_grad_y * memory[Memory.REF_AY] + clf_grad_z * memory[Memory.REF_AZ]
        )
        put_row(r, 0, clf_grad_y, clf_grad_z, -1.0, 0.0, -math.inf, bound, RowKind.CLF.value, 0)
        m = 1
    shared = 1.0 if slack_mode == SlackMode.SHARED.value else 0.0
    n_obs = relax.n_obstacle_rows(n_rows, flags)
    separate = 1.0 if n == 4 else 0.0
    for j in range(n_rows):
        if keep[j] == 0:
            continue
        put_barrier_row(r, m, j, n_obs, G[j, 0], G[j, 1], shared, separate, c[j])
        m += 1
    for side in range(2):
        s = 1.0 if side == 0 else -1.0
        put_row(r, m, s, -tan_tilt, 0.0, 0.0, -math.inf, tan_tilt * g, RowKind.TILT.value, side)
        m += 1
    return n, m, V


@njit(cache=True, error_model="numpy", inline="always")
def barrier_rows_in_qp(m, flags):  # type: ignore[no-untyped-def]
    """How many of the position QP's ``m`` rows are barrier rows (the rest: the CLF row,
    unless the objective is a nominal acceleration, and the two tilt-cone rows)."""
    return m - 2 - (0 if flags[Flag.OBJECTIVE] == Objective.NOMINAL.value else 1)


@njit(**UNCOUNTED)
def assemble_relaxed(x, obstacles, memory, params, flags, n_rows, r):  # type: ignore[no-untyped-def]
    """The QP of a stage of the prioritised relaxation (:mod:`.relax`): :func:`assemble`'s,
    with every barrier row divided by ``|G|`` (m/s²); stage 1 (``memory[RELAX_STAGE]``)
    holds the hard rows (``keep == 1``) and the row on trial (``keep == 3``) and no barrier
    slack; stage 2 the hard rows and the soft ones (``keep == 2``), a soft row with its
    share ``f_j`` of the slack. Returns ``(n, m, V_p)``."""
    n, m, V = assemble(x, memory, params, flags, n_rows, r)
    G, c, keep, A, lower, upper = r.rows_G, r.rows_c, r.rows_keep, r.qp_A, r.qp_lower, r.qp_upper
    row_kind, row_index = r.qp_row_kind, r.qp_row_index
    stage = int(memory[Memory.RELAX_STAGE])
    n_obs = relax.n_obstacle_rows(n_rows, flags)
    w_max = relax.max_urgency(x, obstacles, params, flags, n_rows, keep, 2) if stage == 2 else 0.0
    w = 0
    for i in range(m):
        kind = row_kind[i]
        if kind == RowKind.OBSTACLE.value or kind == RowKind.WALL.value:
            j = row_index[i] + (n_obs if kind == RowKind.WALL.value else 0)
            if stage == 1 and keep[j] == 2:
                continue
            scale = relax.norm(G, j)
            A[i, 0] = G[j, 0] / scale
            A[i, 1] = G[j, 1] / scale
            A[i, 2] = 0.0
            A[i, 3] = 0.0
            if stage == 2 and keep[j] == 2:
                A[i, 3] = relax.factor(x, obstacles, params, flags, n_rows, j, w_max)
            lower[i] = c[j] / scale
        if w != i:
            for col in range(4):
                A[w, col] = A[i, col]
            lower[w] = lower[i]
            upper[w] = upper[i]
            row_kind[w] = row_kind[i]
            row_index[w] = row_index[i]
        w += 1
    return n, w, V


@njit(cache=True, error_model="numpy", inline="always")
def record_active(n, m, duals, row_kind, row_index, active_kind, active_index):  # type: ignore[no-untyped-def]
    """Copy the constraints with a non-zero multiplier (the CLF row, each barrier row, the
    tilt cone once, the thrust bounds once) into ``active_*``; returns how many."""
    count = 0
    tilt = False
    for i in range(m):
        if duals[n + i] == 0.0:
            continue
        if row_kind[i] == RowKind.TILT.value:
            if tilt:
                continue
            tilt = True
        active_kind[count] = row_kind[i]
        active_index[count] = row_index[i]
        count += 1
    if duals[1] != 0.0:
        active_kind[count] = RowKind.THRUST.value
        active_index[count] = 0
        count += 1
    return count


@njit(cache=True, error_model="numpy", inline="always")
def start(memory, params, flags):  # type: ignore[no-untyped-def]
    """Begin the layer: the configured slack mode, no fallback, no re-solve yet."""
    selection.begin_layer(memory, Memory.POS_RESOLVES, Memory.POS_SOLVE_TIME, Memory.RELAX_STAGE,
                          Memory.POS_RELAX_MAX, Memory.POS_RELAX_ROW, Memory.POS_FULL_QP)
    memory[Memory.QP_SLACK_MODE] = flags[Flag.SLACK_MODE]
    memory[Memory.QP_SLACK_WEIGHT] = params[Param.CBF_SLACK_WEIGHT]
    memory[Memory.POS_FALLBACK] = Fallback.NONE.value
    memory[Memory.RELAX_CANDIDATE] = -1.0
    memory[Memory.POS_RELAX_ROWS] = 0.0


@njit(cache=True, error_model="numpy", inline="always")
def brake(x, params, memory):  # type: ignore[no-untyped-def]
    """The emergency command ``a = -k v``, clipped to the thrust bounds and the tilt cone."""
    g = params[Param.GRAVITY]
    az = -BRAKE_GAIN * x[State.VZ]
    ay = -BRAKE_GAIN * x[State.VY]
    az = min(max(az, -g), params[Param.ACCEL_Z_MAX])
    limit = params[Param.TAN_MAX_TILT] * (az + g)
    ay = min(max(ay, -limit), limit)
    memory[Memory.ACCEL_Y] = ay
    memory[Memory.ACCEL_Z] = az


@njit(cache=True, error_model="numpy", inline="always")
def digest(  # type: ignore[no-untyped-def]
    status, x, obstacles, memory, params, flags, n_rows, G, c, keep, qp_x, duals, n, m,
    row_kind, row_index, active_kind, active_index
):
    """Take a solve's outcome; returns ``True`` when the QP must be assembled and solved
    again (a re-solve or the relaxed retry), ``False`` when the layer's answer is written
    (``memory[ACCEL_*]`` and the layer's diagnostics)."""
    if memory[Memory.QP_FIRST] != 0.0:
        memory[Memory.POS_STATUS] = status
        memory[Memory.QP_FIRST] = 0.0
    stage = int(memory[Memory.RELAX_STAGE])
    if stage == 1:
        # the row on trial stays hard if the hard set with it is feasible, else it is soft
        keep[int(memory[Memory.RELAX_CANDIDATE])] = 1 if status == QPStatus.OPTIMAL.value else 2
        return _next_trial(x, obstacles, memory, params, flags, n_rows, keep)
    if status == QPStatus.OPTIMAL.value:
        if stage == 0 and flags[Flag.SELECTION] != 0 and selection.put_back_violated(
            n_rows, G, c, keep, qp_x[0], qp_x[1], 1.0, 1.0, 0.0, 0.0
        ):
            selection.count_resolve(memory, Memory.POS_RESOLVES, Memory.POS_FULL_QP, n_rows,
                                    keep)
            return True
    elif memory[Memory.POS_FALLBACK] == Fallback.RELAXED.value:
        memory[Memory.POS_FALLBACK] = Fallback.EMERGENCY.value
        memory[Memory.POS_CLF_SLACK] = 0.0
        memory[Memory.POS_CBF_SLACK] = 0.0
        memory[Memory.POS_N_ACTIVE] = 0.0
        memory[Memory.POS_ROWS_IN_QP] = barrier_rows_in_qp(m, flags)
        if flags[Flag.BACKUP] != 0:
            take_backup(x, obstacles, params, flags, memory, False)
        else:
            brake(x, params, memory)
        return False
    else:
        memory[Memory.POS_FALLBACK] = Fallback.RELAXED.value
        if flags[Flag.RELAXATION] == Relaxation.PRIORITISED.value:
            memory[Memory.RELAX_STAGE] = 1.0
            memory[Memory.QP_SLACK_MODE] = SlackMode.NONE.value
            for j in range(n_rows):
                keep[j] = 0
            return _next_trial(x, obstacles, memory, params, flags, n_rows, keep)
        memory[Memory.QP_SLACK_MODE] = SlackMode.SEPARATE.value
        memory[Memory.QP_SLACK_WEIGHT] = params[Param.FALLBACK_SLACK_WEIGHT]
        selection.keep_every_row(n_rows, keep)
        return True
    slack_mode = int(memory[Memory.QP_SLACK_MODE])
    memory[Memory.ACCEL_GUESS] = min(
        math.hypot(qp_x[0], qp_x[1]) + ACCEL_MARGIN, params[Param.ACCEL_BOUND]
    )
    memory[Memory.POS_CLF_SLACK] = max(qp_x[2], 0.0)
    memory[Memory.POS_CBF_SLACK] = 0.0
    if n == 4:
        memory[Memory.POS_CBF_SLACK] = max(qp_x[3], 0.0)
    elif slack_mode == SlackMode.SHARED.value:
        # the shared δ relaxes the barrier rows by what they are short of without it
        shortfall = -math.inf
        any_kept = False
        for j in range(n_rows):
            if keep[j] != 0:
                s = c[j] - (G[j, 0] * qp_x[0] + G[j, 1] * qp_x[1])
                if not any_kept or s > shortfall:
                    shortfall = s
                any_kept = True
        if any_kept:
            memory[Memory.POS_CBF_SLACK] = max(shortfall, 0.0)
    memory[Memory.POS_N_ACTIVE] = record_active(
        n, m, duals, row_kind, row_index, active_kind, active_index
    )
    memory[Memory.POS_ROWS_IN_QP] = barrier_rows_in_qp(m, flags)
    memory[Memory.ACCEL_Y] = qp_x[0]
    memory[Memory.ACCEL_Z] = qp_x[1]
    if stage == 2:
        selection.keep_every_row(n_rows, keep)
    worst, row, count = relax.shortfall(n_rows, G, c, keep, qp_x[0], qp_x[1])
    memory[Memory.POS_RELAX_MAX] = worst
    memory[Memory.POS_RELAX_ROW] = row
    memory[Memory.POS_RELAX_ROWS] = count
    if flags[Flag.BACKUP] != 0 and (
        memory[Memory.LAST_TIME] < memory[Memory.BACKUP_UNTIL]
        or (row >= 0
            and relax.row_gap(x, obstacles, params, flags, n_rows, row)[0]
            < params[Param.BACKUP_GAP])
    ):
        # a relaxed answer gives a near row, or a backup took over less than BACKUP_HOLD
        # ago: the backup manoeuvre if it predicts more room
        take_backup(x, obstacles, params, flags, memory, True)
    return False


@njit(**UNCOUNTED)
def take_backup(x, obstacles, params, flags, memory, with_answer):  # type: ignore[no-untyped-def]
    """Hold the winner of the backup search (:func:`.escape.backup`): the answer in memory
    stays when it wins (``with_answer``); else ``Fallback.BACKUP`` with the brake or the
    winning command's acceleration."""
    _, choice, ay, az = escape.backup(x, obstacles, params, flags, memory, with_answer)
    if with_answer and choice == 0:
        return
    memory[Memory.POS_FALLBACK] = Fallback.BACKUP.value
    memory[Memory.BACKUP_UNTIL] = memory[Memory.LAST_TIME] + escape.BACKUP_HOLD
    if choice < 0:
        brake(x, params, memory)
    else:
        memory[Memory.ACCEL_Y] = ay
        memory[Memory.ACCEL_Z] = az


@njit(**UNCOUNTED)
def _next_trial(x, obstacles, memory, params, flags, n_rows, keep):  # type: ignore[no-untyped-def]
    """Put the nearest row not yet placed on trial (stage 1), or, when every row is placed,
    move on to the final relaxed QP (stage 2). Always ``True``: solve again."""
    j = relax.nearest_unplaced(x, obstacles, params, flags, n_rows, keep)
    if j >= 0:
        keep[j] = 3
        memory[Memory.RELAX_CANDIDATE] = j
        return True
    memory[Memory.RELAX_STAGE] = 2.0
    memory[Memory.QP_SLACK_MODE] = SlackMode.SEPARATE.value
    memory[Memory.QP_SLACK_WEIGHT] = params[Param.FALLBACK_SLACK_WEIGHT]
    return True
