"""The whole flight in one compiled loop: the twin of ``Simulator.run`` driving
``HierarchicalController.step`` (``simulator.py``, ``controllers/hierarchical.py``).

Per attitude tick ``t_k = k dt``: sample the obstacles, stop on a non-finite state, run the
position layer when its period has come (zero-order hold in between), map, run the attitude
layer, saturate the rotors, log the row, stop on a collision (true geometry) or at the goal,
stop at the time limit, else integrate with ``plant_substeps`` RK4 steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadcbf.fast.assembly import attitude_layer, barrier_rows, mapping, position_layer
from quadcbf.fast.clock import cycles as _cycles
from quadcbf.fast.layout import (
    F_A_Y,
    F_A_Z,
    F_DO_CBF,
    F_DO_CLF,
    F_DP_CBF,
    F_DP_CLF,
    F_H_TILT,
    F_OMEGA,
    F_PHI,
    F_PHI_D,
    F_ST_O,
    F_ST_P,
    F_STEP,
    F_T,
    F_U1,
    F_U1_CMD,
    F_U1D,
    F_U2,
    F_U2_CMD,
    F_V_O,
    F_V_P,
    F_VY,
    F_VZ,
    F_Y,
    F_Z,
    HIT_NONE,
    HIT_OBSTACLE,
    HIT_WALL,
    I_ATT_OBSTACLE,
    I_N_TICKS,
    I_REF_KIND,
    I_STOP_AT_GOAL,
    I_SUBSTEPS,
    I_TIMING,
    L_FALLBACK_O,
    L_FALLBACK_P,
    L_N_ACTIVE,
    L_SATURATED,
    L_STATUS_O,
    L_STATUS_P,
    L_UPDATED,
    OUT_COLLISION,
    OUT_GOAL,
    OUT_NON_FINITE,
    OUT_TIME_LIMIT,
    P_ACCEL_BOUND,
    P_ARM,
    P_DT,
    P_FMAX,
    P_G,
    P_GOAL_SPEED,
    P_GOAL_TOL,
    P_GOAL_Y,
    P_GOAL_Z,
    P_H,
    P_INERTIA,
    P_INFLATION,
    P_MASS,
    P_PERIOD,
    P_RADIUS,
    P_REF,
    P_Y_MAX,
    P_Y_MIN,
    P_Z_MAX,
    P_Z_MIN,
)
from quadcbf.fast.motion import obstacle_states, reference_state
from quadcbf.fast.qp import make_workspace_nb


@njit(cache=True, error_model="numpy")
def _derivative(x, u1, u2, m, g, inertia, out):  # type: ignore[no-untyped-def]
    """``PlanarQuadrotor.dynamics``."""
    phi = x[4]
    out[0] = x[1]
    out[1] = -(u1 / m) * math.sin(phi)
    out[2] = x[3]
    out[3] = -g + (u1 / m) * math.cos(phi)
    out[4] = x[5]
    out[5] = u2 / inertia


@njit(cache=True, error_model="numpy")
def _rk4(x, u1, u2, dt, m, g, inertia, k1, k2, k3, k4, xt):  # type: ignore[no-untyped-def]
    """``rk4_step`` in place on ``x``, with the operations of the numpy version."""
    half = 0.5 * dt
    _derivative(x, u1, u2, m, g, inertia, k1)
    for i in range(6):
        xt[i] = x[i] + half * k1[i]
    _derivative(xt, u1, u2, m, g, inertia, k2)
    for i in range(6):
        xt[i] = x[i] + half * k2[i]
    _derivative(xt, u1, u2, m, g, inertia, k3)
    for i in range(6):
        xt[i] = x[i] + dt * k3[i]
    _derivative(xt, u1, u2, m, g, inertia, k4)
    sixth = dt / 6.0
    for i in range(6):
        x[i] = x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, error_model="numpy")
def fly_loop(  # type: ignore[no-untyped-def]
    P, I, x0, kind, mpar, wp_pts, wp_len, wp_cum, orad, F, L, obs_y, obs_z, h_obs, h_wall
):
    """Fly from ``x0``; fills the log rows and returns
    ``(rows, outcome, k_end, hit_kind, hit_index)`` (codes in :mod:`quadcbf.fast.layout`)."""
    n_obs = orad.shape[0]
    dt = P[P_DT]
    hstep = P[P_H]
    period = P[P_PERIOD]
    sub = I[I_SUBSTEPS]
    n_ticks = I[I_N_TICKS]
    timing = I[I_TIMING] != 0
    mass, g, inertia, arm = P[P_MASS], P[P_G], P[P_INERTIA], P[P_ARM]
    fmax = P[P_FMAX]
    rv = P[P_RADIUS]
    infl = P[P_INFLATION]
    rows_max = n_obs + 4
    m_max = rows_max + 4
    G = np.zeros((rows_max, 2))
    c = np.zeros(rows_max)
    hb = np.zeros(rows_max)
    keep = np.ones(rows_max, dtype=np.bool_)
    sel = np.array([P[P_ACCEL_BOUND]])  # selection's guess of |a| (reset: the bound)
    qb = (
        np.zeros(4), np.zeros(4), np.zeros((m_max, 4)), np.zeros(m_max), np.zeros(m_max),
        np.zeros(4), np.zeros(4),
    )
    fw, iw = make_workspace_nb(m_max)
    xs = np.zeros(4)
    obs = np.zeros((max(n_obs, 1), 6))
    ref = np.zeros(6)
    rpar = P[P_REF:]
    rkind = I[I_REF_KIND]
    x = x0.copy()
    k1, k2, k3, k4, xt = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6)
    a = np.zeros(2)
    u_cmd = np.zeros(2)
    pos = np.zeros(6)  # status, fallback, clf slack, cbf slack, V, n_active
    att = np.zeros(6)  # status, fallback, clf slack, cbf slack, V, tilt h
    next_update = 0
    outcome = OUT_TIME_LIMIT
    hit_kind = HIT_NONE
    hit_index = -1
    goal_y, goal_z = P[P_GOAL_Y], P[P_GOAL_Z]
    tol2, speed2 = P[P_GOAL_TOL], P[P_GOAL_SPEED]
    k = 0
    rows = 0
    while True:
        t = k * dt
        obstacle_states(t, kind, mpar, wp_pts, wp_len, wp_cum, obs)
        finite = True
        for i in range(6):
            if not math.isfinite(x[i]):
                finite = False
        if not finite:
            outcome = OUT_NON_FINITE
            break
        c0 = _cycles() if timing else 0
        st_p = math.nan
        updated = t >= next_update * period - 1e-9
        k_rows = barrier_rows(x, obs, orad, P, I, sel[0], G, c, hb, keep)
        if updated:
            while next_update * period <= t + 1e-9:
                next_update += 1
            reference_state(t, rkind, rpar, ref)
            spent = position_layer(
                x, ref, k_rows, G, c, keep, P, I, sel, qb, fw, iw, xs, pos, a, timing
            )
            if timing:
                st_p = float(spent)
        u1d, phi_d = mapping(a, x[4], P, I)
        k_att = k_rows if I[I_ATT_OBSTACLE] != 0 else 0
        spent = attitude_layer(
            x, u1d, phi_d, k_att, G, c, keep, P, I, qb, fw, iw, xs, att, u_cmd, timing
        )
        st_o = float(spent) if timing else math.nan
        py = x[0]
        pz = x[2]
        for j in range(n_obs):
            dy = py - obs[j, 0]
            dz = pz - obs[j, 1]
            R = orad[j] + infl
            h_obs[k, j] = (dy * dy + dz * dz) - R * R
            obs_y[k, j] = obs[j, 0]
            obs_z[k, j] = obs[j, 1]
        wd0 = py - P[P_Y_MIN]
        wd1 = -py - (-P[P_Y_MAX])
        wd2 = pz - P[P_Z_MIN]
        wd3 = -pz - (-P[P_Z_MAX])
        h_wall[k, 0] = wd0 - infl
        h_wall[k, 1] = wd1 - infl
        h_wall[k, 2] = wd2 - infl
        h_wall[k, 3] = wd3 - infl
        step = float(_cycles() - c0) if timing else math.nan
        # rotor saturation (PlanarQuadrotor.saturate)
        d = u_cmd[1] / arm
        fl = 0.5 * (u_cmd[0] - d)
        fr = 0.5 * (u_cmd[0] + d)
        cl = min(max(fl, 0.0), fmax)
        cr = min(max(fr, 0.0), fmax)
        excess = max(abs(cl - fl), abs(cr - fr))
        if excess <= 1e-9 * mass * g:
            u1 = u_cmd[0]
            u2 = u_cmd[1]
            saturated = False
        else:
            u1 = cl + cr
            u2 = arm * (cr - cl)
            saturated = True
        # the row
        F[F_T, k] = t
        F[F_Y, k], F[F_VY, k], F[F_Z, k] = x[0], x[1], x[2]
        F[F_VZ, k], F[F_PHI, k], F[F_OMEGA, k] = x[3], x[4], x[5]
        F[F_U1, k], F[F_U2, k] = u1, u2
        F[F_U1_CMD, k], F[F_U2_CMD, k] = u_cmd[0], u_cmd[1]
        F[F_U1D, k], F[F_PHI_D, k] = u1d, phi_d
        F[F_A_Y, k], F[F_A_Z, k] = a[0], a[1]
        F[F_V_P, k], F[F_V_O, k] = pos[4], att[4]
        F[F_DP_CLF, k], F[F_DP_CBF, k] = pos[2], pos[3]
        F[F_DO_CLF, k], F[F_DO_CBF, k] = att[2], att[3]
        F[F_ST_P, k] = st_p
        F[F_ST_O, k] = st_o
        F[F_STEP, k] = step
        F[F_H_TILT, k] = att[5]
        L[L_SATURATED, k] = 1 if saturated else 0
        L[L_STATUS_P, k] = int(pos[0])
        L[L_STATUS_O, k] = int(att[0])
        L[L_FALLBACK_P, k] = int(pos[1])
        L[L_FALLBACK_O, k] = int(att[1])
        L[L_UPDATED, k] = 1 if updated else 0
        L[L_N_ACTIVE, k] = int(pos[5])
        rows = k + 1
        # collision on the true geometry (Simulator._collision)
        if n_obs:
            jmin = 0
            dmin = math.inf
            for j in range(n_obs):
                oy = obs[j, 0] - py
                oz = obs[j, 1] - pz
                dj = math.sqrt(oy * oy + oz * oz) - orad[j] - rv
                if j == 0 or dj < dmin:
                    dmin = dj
                    jmin = j
            if dmin < 0.0:
                outcome = OUT_COLLISION
                hit_kind = HIT_OBSTACLE
                hit_index = jmin
                break
        w0, w1, w2, w3 = wd0 - rv, wd1 - rv, wd2 - rv, wd3 - rv
        if w0 < 0.0 or w1 < 0.0 or w2 < 0.0 or w3 < 0.0:
            wi = 0
            wm = w0
            if w1 < wm:
                wi, wm = 1, w1
            if w2 < wm:
                wi, wm = 2, w2
            if w3 < wm:
                wi, wm = 3, w3
            outcome = OUT_COLLISION
            hit_kind = HIT_WALL
            hit_index = wi
            break
        if I[I_STOP_AT_GOAL] != 0:
            gy = x[0] - goal_y
            gz = x[2] - goal_z
            if gy * gy + gz * gz <= tol2 and x[1] * x[1] + x[3] * x[3] <= speed2:
                outcome = OUT_GOAL
                break
        if k >= n_ticks:
            break
        for _ in range(sub):
            _rk4(x, u1, u2, hstep, mass, g, inertia, k1, k2, k3, k4, xt)
        k += 1
    return rows, outcome, k, hit_kind, hit_index
