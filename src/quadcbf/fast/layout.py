"""Index constants of the parameter and log arrays shared by the Python packer and the
compiled flight (numba reads module-level integers as compile-time constants)."""

from __future__ import annotations

# ---- float parameters P[...] ------------------------------------------------------------
(
    P_MASS, P_INERTIA, P_ARM, P_G, P_FMAX, P_TWO_FMAX, P_RADIUS,
    # position layer
    P_P11, P_P12, P_P22, P_GAMMA, P_CLF_W, P_ALPHA, P_BETA, P_INFLATION, P_CBF_W,
    P_TAN_TILT, P_AZ_MAX, P_FALLBACK_W, P_HORIZON, P_ACCEL_BOUND,
    # attitude layer
    P_A_P11, P_A_P12, P_A_P22, P_A_GAMMA, P_A_R, P_MOMENT_W, P_A_CLF_W, P_A_CBF_W,
    P_TILT_ALPHA, P_TILT_BETA, P_A_MAX_TILT, P_GAIN,
    # arena, rates, goal
    P_Y_MIN, P_Y_MAX, P_Z_MIN, P_Z_MAX,
    P_DT, P_H, P_PERIOD,
    P_GOAL_Y, P_GOAL_Z, P_GOAL_TOL, P_GOAL_SPEED,
    P_PRIMAL_TOL,  # the QP solver's absolute primal tolerance (DAQP's, to fly its flights)
    # reference (see motion.reference_state)
    P_REF,
) = range(46)
P_REF_WIDTH = 7
P_SIZE = P_REF + P_REF_WIDTH

# ---- integer flags I[...] ---------------------------------------------------------------
(
    I_CLF_QUADRATIC,  # position CLF slack: 0 linear, 1 quadratic
    I_CBF_SLACK,  # 0 none, 1 shared, 2 separate
    I_OBSTACLE_BARRIER,  # 0 time-varying, 1 time-invariant, 2 none
    I_WALL_BARRIER,
    I_ATT_OBSTACLE,
    I_ATT_TILT,
    I_MAPPING,  # 0 projection, 1 norm
    I_REF_KIND,  # motion.SETPOINT / motion.LINE
    I_SUBSTEPS,
    I_N_TICKS,
    I_STOP_AT_GOAL,
    I_TIMING,  # 1: measure step and solve times with the cycle counter
    I_SELECTION,  # constraint selection of the position layer
) = range(13)
I_SIZE = 13

CBF_NONE, CBF_SHARED, CBF_SEPARATE = 0, 1, 2
OBS_TIME_VARYING, OBS_TIME_INVARIANT, OBS_NONE = 0, 1, 2

# ---- log: float columns F[k, ...] (names as in quadcbf.results.log) ---------------------
FLOAT_COLUMNS = (
    "t", "y", "vy", "z", "vz", "phi", "omega", "u1", "u2", "u1_cmd", "u2_cmd", "u1d",
    "phi_d", "a_y", "a_z", "V_p", "V_o", "delta_p_clf", "delta_p_cbf", "delta_o_clf",
    "delta_o_cbf", "solve_time_p", "solve_time_o", "step_time", "h_tilt",
)
(
    F_T, F_Y, F_VY, F_Z, F_VZ, F_PHI, F_OMEGA, F_U1, F_U2, F_U1_CMD, F_U2_CMD, F_U1D,
    F_PHI_D, F_A_Y, F_A_Z, F_V_P, F_V_O, F_DP_CLF, F_DP_CBF, F_DO_CLF, F_DO_CBF,
    F_ST_P, F_ST_O, F_STEP, F_H_TILT,
) = range(len(FLOAT_COLUMNS))
F_SIZE = len(FLOAT_COLUMNS)

# ---- log: integer columns L[k, ...] -----------------------------------------------------
INT_COLUMNS = (
    "saturated", "status_p", "status_o", "fallback_p", "fallback_o", "position_updated",
    "n_active_p",
)
L_SATURATED, L_STATUS_P, L_STATUS_O, L_FALLBACK_P, L_FALLBACK_O, L_UPDATED, L_N_ACTIVE = range(
    len(INT_COLUMNS)
)
L_SIZE = len(INT_COLUMNS)

# ---- outcome codes ----------------------------------------------------------------------
OUT_GOAL, OUT_COLLISION, OUT_TIME_LIMIT, OUT_NON_FINITE = 0, 1, 2, 3
HIT_NONE, HIT_OBSTACLE, HIT_WALL = 0, 1, 2
