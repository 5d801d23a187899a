"""The virtual-to-physical mapping (paper eqs. 7-9) and the orientation-level CLF-CBF-QP
(paper eqs. 10-12): assembly and its layer logic.

**Mapping.** ``f = a + g e_z``; ``φ_d = atan2(-f_y, f_z)`` (eq. 9); ``u1d = m max(fᵀb(φ), 0)``
with the thrust axis ``b(φ) = [-sin φ, cos φ]`` (eq. 8 read as a projection), or
``u1d = m |f|`` (eq. 7, ``thrust_mapping: norm``).

**QP.** Decision ``x = (u1, μ, δ_CLF, δ_CBF)`` with ``μ = u2 / l`` the rotor force difference
``F_r - F_l`` (both inputs in newtons):

    minimise   (u1 - u1d)² + w μ² + λ_CLF δ_CLF + λ_CBF δ_CBF
    subject to L (l/Ixx) μ - δ_CLF <= c_V          roll CLF  V̇_o + γ_o V_o <= δ_CLF
               (G_j b(φ)/m) u1 + δ_CBF >= c_j + g G_j,z
                                                   the kept barrier rows on the real thrust
               (-2φ)(l/Ixx) μ + δ_CBF >= c_tilt     tilt barrier  h = φ_max² - φ²
               0 <= u1 ∓ μ <= 2 F_max               rotor limits  0 <= F_l, F_r <= F_max
               0 <= u1 <= 2 F_max,  δ_CLF, δ_CBF >= 0.

The roll error is ``e = φ - φ_d`` wrapped to (-π, π], ``ė = φ̇`` (``φ_d`` is held between
position updates, so ``φ̇_d = φ̈_d = 0``); ``V_o = p_pos e² + 2 p_cross e ė + p_vel ė²``.
The barrier rows are the position layer's at the current state with
``a = -g e_z + (u1/m) b(φ)`` substituted. Every row but the rotor limits is soft, so the QP
is feasible in exact arithmetic; a failed solve falls back to the roll PD law
``φ̈ = -(p_cross e + p_vel ė) / r`` (the CLF's LQR gains) at ``u1d`` (``Fallback.EMERGENCY``).
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels import relax
from quadcbf.kernels import selection
from quadcbf.kernels.clf import clf_row
from quadcbf.kernels.layout import RELAX_TOL
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Mapping
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import QPStatus
from quadcbf.kernels.layout import Relaxation
from quadcbf.kernels.layout import RowKind
from quadcbf.kernels.layout import State
from quadcbf.kernels.options import UNCOUNTED
from quadcbf.kernels.regions import put_barrier_row
from quadcbf.kernels.regions import put_row


@njit(cache=True, error_model="numpy", inline="always")
def mapping(params, flags, memory, phi):  # type: ignore[no-untyped-def]
    """``(u1d, φ_d)`` of the held virtual acceleration at roll ``φ`` into memory."""
    fy = memory[Memory.ACCEL_Y]
    fz = memory[Memory.ACCEL_Z] + params[Param.GRAVITY]
    phi_d = math.atan2(-fy, fz)
    if flags[Flag.MAPPING] == Mapping.NORM.value:
        u1d = params[Param.MASS] * math.hypot(fy, fz)
    else:
        u1d = params[Param.MASS] * max(-fy * math.sin(phi) + fz * math.cos(phi), 0.0)
    memory[Memory.U1D] = u1d
    memory[Memory.PHI_D] = phi_d


@njit(cache=True, error_model="numpy", inline="always")
def obstacle_rows(flags, memory):  # type: ignore[no-untyped-def]
    """Whether the attitude QP re-imposes the barrier rows: when configured, except while
    the position layer holds a backup manoeuvre (``Fallback.BACKUP``), whose rollout on the
    plant has already checked the geometry and which the rows would hold back."""
    return (
        flags[Flag.ATTITUDE_OBSTACLES] != 0
        and memory[Memory.POS_FALLBACK] != Fallback.BACKUP.value
    )


@njit(**UNCOUNTED)
def wrap_angle(angle):  # type: ignore[no-untyped-def]
    """``angle`` wrapped to ``(-π, π]``."""
    return math.atan2(math.sin(angle), math.cos(angle))


@njit(cache=True, error_model="numpy", inline="always")
def assemble(x, memory, params, flags, n_rows, r):  # type: ignore[no-untyped-def]
    """The QP of the module docstring into regions ``r`` (barrier rows only if the attitude
    layer imposes them); writes the row-layout descriptor and returns ``(m, V_o, h_tilt)``."""
    G, c, keep = r.rows_G, r.rows_c, r.rows_keep
    hess, cost, lb, ub = r.qp_hess, r.qp_cost, r.qp_lb, r.qp_ub
    phi = x[State.PHI]
    omega = x[State.OMEGA]
    u1d = memory[Memory.U1D]
    phi_d = memory[Memory.PHI_D]
    roll_per_newton = params[Param.ARM] / params[Param.INERTIA]  # φ̈ per newton of μ
    mass = params[Param.MASS]
    g = params[Param.GRAVITY]
    thrust_max = 2.0 * params[Param.ROTOR_FORCE_MAX]
    hess[0] = 2.0
    hess[1] = 2.0 * params[Param.MOMENT_WEIGHT]
    hess[2] = 0.0
    hess[3] = 0.0
    cost[0] = -2.0 * u1d
    cost[1] = 0.0
    cost[2] = params[Param.ROLL_CLF_SLACK_WEIGHT]
    cost[3] = params[Param.ROLL_CBF_SLACK_WEIGHT]
    lb[0] = 0.0
    ub[0] = thrust_max
    lb[1] = -math.inf
    ub[1] = math.inf
    lb[2] = 0.0
    ub[2] = math.inf
    lb[3] = 0.0
    ub[3] = math.inf
    e = math.atan2(math.sin(phi - phi_d), math.cos(phi - phi_d))
    V, clf_grad, _, clf_bound = clf_row(params, Param.ROLL_P_POS, e, 0.0, omega, 0.0)
    put_row(
        r, 0, 0.0, clf_grad * roll_per_newton, -1.0, 0.0, -math.inf, clf_bound,
        RowKind.CLF.value, 0,
    )
    m = 1
    if obstacle_rows(flags, memory):
        by = -math.sin(phi)
        bz = math.cos(phi)
        n_obs = relax.n_obstacle_rows(n_rows, flags)
        for j in range(n_rows):
            if keep[j] == 0:
                continue
            put_barrier_row(
                r, m, j, n_obs, (G[j, 0] * by + G[j, 1] * bz) / mass, 0.0, 0.0, 1.0,
                c[j] + g * G[j, 1],
            )
            m += 1
    max_tilt = params[Param.ROLL_MAX_TILT]
    h_tilt = max_tilt * max_tilt - phi * phi
    if flags[Flag.ATTITUDE_TILT] != 0:
        hd = -2.0 * phi * omega
        low = (
            2.0 * omega * omega - params[Param.TILT_BETA] * hd - params[Param.TILT_ALPHA] * h_tilt
        )
        put_row(
            r, m, 0.0, (-2.0 * phi) * roll_per_newton, 0.0, 1.0, low, math.inf,
            RowKind.TILT.value, 0,
        )
        m += 1
    for side in range(2):
        s = -1.0 if side == 0 else 1.0
        put_row(r, m, 1.0, s, 0.0, 0.0, 0.0, thrust_max, RowKind.ROTOR.value, side)
        m += 1
    return m, V, h_tilt


@njit(**UNCOUNTED)
def reweight(x, obstacles, params, flags, n_rows, r, m):  # type: ignore[no-untyped-def]
    """Stage 1 of the layer (``memory[ATT_STAGE]``): the ``m`` assembled rows' barrier rows
    (regions ``r``) divided by ``|G_j|`` (m/s²), each with its urgency share ``f_j`` of
    ``δ_CBF`` (:mod:`.relax`)."""
    G, keep, A, lower = r.rows_G, r.rows_keep, r.qp_A, r.qp_lower
    row_kind, row_index = r.qp_row_kind, r.qp_row_index
    n_obs = relax.n_obstacle_rows(n_rows, flags)
    w_max = relax.max_urgency(x, obstacles, params, flags, n_rows, keep, -1)
    for i in range(m):
        kind = row_kind[i]
        if kind != RowKind.OBSTACLE.value and kind != RowKind.WALL.value:
            continue
        j = row_index[i] + (n_obs if kind == RowKind.WALL.value else 0)
        scale = relax.norm(G, j)
        A[i, 0] = A[i, 0] / scale
        lower[i] = lower[i] / scale
        A[i, 3] = relax.factor(x, obstacles, params, flags, n_rows, j, w_max)


@njit(cache=True, error_model="numpy", inline="always")
def shortfall(n_rows, G, c, keep, by, bz, mass, g, u1):  # type: ignore[no-untyped-def]
    """``(largest shortfall in m/s², its row or -1)`` of the kept barrier rows at thrust
    ``u1`` along the current thrust axis ``b(φ) = (by, bz)`` (the rows without their
    slack)."""
    worst = 0.0
    row = -1
    for j in range(n_rows):
        if keep[j] == 0:
            continue
        lhs = (G[j, 0] * by + G[j, 1] * bz) / mass * u1
        short = c[j] + g * G[j, 1] - lhs
        if short <= 0.0:  # met: no shortfall (and no |G| to compute)
            continue
        s = short / relax.norm(G, j)
        if s > RELAX_TOL and s > worst:
            worst = s
            row = j
    return worst, row


@njit(cache=True, error_model="numpy", inline="always")
def start(memory):  # type: ignore[no-untyped-def]
    """Begin the layer: no re-solve yet."""
    selection.begin_layer(memory, Memory.ATT_RESOLVES, Memory.ATT_SOLVE_TIME, Memory.ATT_STAGE,
                          Memory.ATT_RELAX_MAX, Memory.ATT_RELAX_ROW, Memory.ATT_FULL_QP)


@njit(cache=True, error_model="numpy", inline="always")
def roll_pd(x, params, memory):  # type: ignore[no-untyped-def]
    """The emergency command: roll PD law with the CLF's LQR gains at ``u1d``."""
    e = wrap_angle(x[State.PHI] - memory[Memory.PHI_D])
    roll_accel = (
        -(params[Param.ROLL_P_CROSS] * e + params[Param.ROLL_P_VEL] * x[State.OMEGA])
        / params[Param.ROLL_R]
    )
    memory[Memory.U1] = min(max(memory[Memory.U1D], 0.0), 2.0 * params[Param.ROTOR_FORCE_MAX])
    memory[Memory.U2] = roll_accel * params[Param.INERTIA]


@njit(cache=True, error_model="numpy", inline="always")
def digest(status, x, obstacles, memory, params, flags, n_rows, G, c, keep, qp_x, m):  # type: ignore[no-untyped-def]
    """Take a solve's outcome; returns ``True`` when the QP must be assembled and solved
    again (a re-solve after selection), ``False`` when the input ``u`` is written."""
    if memory[Memory.QP_FIRST] != 0.0:
        memory[Memory.ATT_STATUS] = status
        memory[Memory.QP_FIRST] = 0.0
    tilt_rows = 1 if flags[Flag.ATTITUDE_TILT] != 0 else 0
    memory[Memory.ATT_ROWS_IN_QP] = m - 3 - tilt_rows
    if status != QPStatus.OPTIMAL.value:
        memory[Memory.ATT_FALLBACK] = Fallback.EMERGENCY.value
        memory[Memory.ATT_CLF_SLACK] = 0.0
        memory[Memory.ATT_CBF_SLACK] = 0.0
        roll_pd(x, params, memory)
        return False
    stage = int(memory[Memory.ATT_STAGE])
    barriers = obstacle_rows(flags, memory) and n_rows > 0
    by = 0.0
    bz = 0.0
    if barriers:  # the thrust axis b(φ), once for the put-back check and the shortfall
        by = -math.sin(x[State.PHI])
        bz = math.cos(x[State.PHI])
    if (
        barriers
        and stage == 0
        and selection.put_back_violated(
            n_rows, G, c, keep, by, bz, params[Param.MASS], qp_x[0], qp_x[3],
            params[Param.GRAVITY],
        )
    ):
        selection.count_resolve(memory, Memory.ATT_RESOLVES, Memory.ATT_FULL_QP, n_rows, keep)
        return True
    worst = 0.0
    row = -1
    if barriers:
        worst, row = shortfall(
            n_rows, G, c, keep, by, bz, params[Param.MASS], params[Param.GRAVITY], qp_x[0]
        )
    if (
        stage == 0
        and worst > 0.0
        and flags[Flag.RELAXATION] == Relaxation.PRIORITISED.value
    ):
        # a barrier row gives: solve again with every row in m/s², weighted by urgency
        memory[Memory.ATT_STAGE] = 1.0
        selection.keep_every_row(n_rows, keep)
        return True
    memory[Memory.ATT_RELAX_MAX] = worst
    memory[Memory.ATT_RELAX_ROW] = row
    memory[Memory.ATT_FALLBACK] = Fallback.NONE.value
    memory[Memory.ATT_CLF_SLACK] = max(qp_x[2], 0.0)
    memory[Memory.ATT_CBF_SLACK] = max(qp_x[3], 0.0)
    memory[Memory.U1] = qp_x[0]
    memory[Memory.U2] = qp_x[1] * params[Param.ARM]
    return False
