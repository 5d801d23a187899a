"""The two layers, assembled and solved in numba exactly as the default path does it.

Each function here is the compiled twin of a piece of the default path, with the same rows
in the same order and the same floating-point operations in the same order:

- :func:`barrier_rows` — ``PositionController.fill_rows`` (the kernel
  ``quadcbf.controllers.assembly.barrier_rows``: every obstacle row, then the walls, and
  the rows constraint selection keeps);
- :func:`position_qp` / :func:`position_layer` — ``PositionController.solve``: the QP of
  the kept rows, re-solved with every kept-out row the answer violates (at most
  ``MAX_RESOLVES`` times), the relaxed retry, the emergency brake, the slacks, the size
  guess of the next selection and the number of active constraints;
- :func:`mapping` — ``virtual_to_physical``;
- :func:`attitude_qp` / :func:`attitude_layer` — ``AttitudeController.solve`` (its own
  re-solve on violated kept-out rows, the roll PD fallback).

The QP solver is :func:`quadcbf.fast.qp.solve_qp` instead of DAQP.
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.fast.clock import cycles
from quadcbf.fast.layout import (
    CBF_SEPARATE,
    CBF_SHARED,
    I_ATT_TILT,
    I_CBF_SLACK,
    I_CLF_QUADRATIC,
    I_MAPPING,
    I_OBSTACLE_BARRIER,
    I_SELECTION,
    I_WALL_BARRIER,
    OBS_NONE,
    OBS_TIME_VARYING,
    P_A_CBF_W,
    P_A_CLF_W,
    P_A_GAMMA,
    P_A_MAX_TILT,
    P_A_P11,
    P_A_P12,
    P_A_P22,
    P_A_R,
    P_ACCEL_BOUND,
    P_ALPHA,
    P_ARM,
    P_AZ_MAX,
    P_BETA,
    P_CBF_W,
    P_CLF_W,
    P_FALLBACK_W,
    P_G,
    P_GAIN,
    P_GAMMA,
    P_HORIZON,
    P_INERTIA,
    P_INFLATION,
    P_MASS,
    P_MOMENT_W,
    P_P11,
    P_P12,
    P_P22,
    P_PRIMAL_TOL,
    P_TAN_TILT,
    P_TILT_ALPHA,
    P_TILT_BETA,
    P_TWO_FMAX,
    P_Y_MAX,
    P_Y_MIN,
    P_Z_MAX,
    P_Z_MIN,
)
from quadcbf.fast.qp import IW_Q, OPTIMAL, U_OFFSET, solve_qp

INF = math.inf
BRAKE_GAIN = 2.0  # PositionController's emergency brake a = -k v
MAX_RESOLVES = 8  # re-solves after constraint selection (both layers)
ACCEL_MARGIN = 2.0  # m/s² added to the last answer's |a| by the next selection
VIOLATION_TOL = 1e-9  # a kept-out row is violated beyond this (relative)


@njit(cache=True, error_model="numpy")
def barrier_rows(x, obs, orad, P, I, guess, G, c, h, keep):  # type: ignore[no-untyped-def]
    """Rows ``G a >= c`` (and ``h``) of the obstacle and wall barriers at state ``x``, and
    ``keep``: the rows constraint selection lets into the QP (all without selection).

    ``obs[j] = (o, ȯ, ö)`` of obstacle ``j``, ``orad[j]`` its radius, ``guess`` the size
    bound of the answer (last answer + margin). Returns the number of rows.
    """
    py, vy, pz, vz = x[0], x[1], x[2], x[3]
    infl = P[P_INFLATION]
    alpha = P[P_ALPHA]
    beta = P[P_BETA]
    T = P[P_HORIZON]
    abound = P[P_ACCEL_BOUND]
    selection = I[I_SELECTION] != 0
    k = 0
    mode = I[I_OBSTACLE_BARRIER]
    if mode != OBS_NONE:
        tv = mode == OBS_TIME_VARYING
        for j in range(orad.shape[0]):
            dy = py - obs[j, 0]
            dz = pz - obs[j, 1]
            if tv:
                wy = vy - obs[j, 2]
                wz = vz - obs[j, 3]
                ay = obs[j, 4]
                az = obs[j, 5]
            else:
                wy = vy
                wz = vz
                ay = 0.0
                az = 0.0
            R = orad[j] + infl
            dd = dy * dy + dz * dz
            hj = dd - R * R
            hd = 2.0 * (dy * wy + dz * wz)
            G[k, 0] = 2.0 * dy
            G[k, 1] = 2.0 * dz
            c[k] = (2.0 * (dy * ay + dz * az) - 2.0 * (wy * wy + wz * wz)) - beta * hd - alpha * hj
            h[k] = hj
            if selection:
                dist = math.sqrt(dd)
                closing = -(dy * wy + dz * wz) / dist if dist > 0.0 else math.inf
                acc = abound + math.sqrt(ay * ay + az * az)
                keep[k] = (dist - R <= max(closing, 0.0) * T + 0.5 * acc * T * T) or (
                    c[k] > -2.0 * dist * guess
                )
            else:
                keep[k] = True
            k += 1
    if I[I_WALL_BARRIER] != 0:
        # inward normals (1,0), (-1,0), (0,1), (0,-1); offsets y_min, -y_max, z_min, -z_max
        for i in range(4):
            if i == 0:
                ny, nz, off = 1.0, 0.0, P[P_Y_MIN]
            elif i == 1:
                ny, nz, off = -1.0, 0.0, -P[P_Y_MAX]
            elif i == 2:
                ny, nz, off = 0.0, 1.0, P[P_Z_MIN]
            else:
                ny, nz, off = 0.0, -1.0, -P[P_Z_MAX]
            hi = (ny * py + nz * pz) - off - infl
            hd = ny * vy + nz * vz
            G[k, 0] = ny
            G[k, 1] = nz
            c[k] = -beta * hd - alpha * hi
            h[k] = hi
            if selection:
                keep[k] = (hi <= max(-hd, 0.0) * T + 0.5 * abound * T * T) or (c[k] > -guess)
            else:
                keep[k] = True
            k += 1
    return k


@njit(cache=True, error_model="numpy")
def violated_rows(k, G, c, keep, ay, az):  # type: ignore[no-untyped-def]
    """Keep every kept-out row that ``a`` violates; returns how many."""
    added = 0
    for j in range(k):
        if not keep[j] and G[j, 0] * ay + G[j, 1] * az < c[j] - VIOLATION_TOL * (1.0 + abs(c[j])):
            keep[j] = True
            added += 1
    return added


@njit(cache=True, error_model="numpy")
def attitude_violated_rows(k, G, c, keep, phi, mass, g, u1, slack):  # type: ignore[no-untyped-def]
    """Keep every kept-out row that ``(u1, δ_CBF)`` violates; returns how many."""
    by = -math.sin(phi)
    bz = math.cos(phi)
    added = 0
    for j in range(k):
        if keep[j]:
            continue
        lhs = (G[j, 0] * by + G[j, 1] * bz) / mass * u1 + slack
        rhs = c[j] + g * G[j, 1]
        if lhs < rhs - VIOLATION_TOL * (1.0 + abs(rhs)):
            keep[j] = True
            added += 1
    return added


@njit(cache=True, error_model="numpy")
def position_qp(x, ref, k, G, c, keep, P, I, slack_mode, w, h, f, A, lo, up, lb, ub):  # type: ignore[no-untyped-def]
    """The position QP of the kept rows (``slack_mode`` 0 hard, 1 shared, 2 separate with
    weight ``w``). Returns ``(n, m, V)``."""
    p11, p12, p22, gamma = P[P_P11], P[P_P12], P[P_P22], P[P_GAMMA]
    ey = x[0] - ref[0]
    ez = x[2] - ref[1]
    edy = x[1] - ref[2]
    edz = x[3] - ref[3]
    n = 4 if slack_mode == CBF_SEPARATE else 3
    g = P[P_G]
    tan_tilt = P[P_TAN_TILT]
    for i in range(4):
        h[i] = 0.0
        f[i] = 0.0
    h[0] = 2.0
    h[1] = 2.0
    if I[I_CLF_QUADRATIC] == 0:
        f[2] = P[P_CLF_W]
    else:
        h[2] = 2.0 * P[P_CLF_W]
    if n == 4:
        f[3] = w
    lb[0] = -INF
    ub[0] = INF
    lb[1] = -g
    ub[1] = P[P_AZ_MAX]
    for i in range(2, 4):
        lb[i] = 0.0
        ub[i] = INF
    V = (
        p11 * (ey * ey + ez * ez)
        + 2.0 * p12 * (ey * edy + ez * edz)
        + p22 * (edy * edy + edz * edz)
    )
    Ly = 2.0 * (p12 * ey + p22 * edy)
    Lz = 2.0 * (p12 * ez + p22 * edz)
    cV = -gamma * V - 2.0 * (edy * (p11 * ey + p12 * edy) + edz * (p11 * ez + p12 * edz))
    A[0, 0] = Ly
    A[0, 1] = Lz
    A[0, 2] = -1.0
    A[0, 3] = 0.0
    lo[0] = -INF
    up[0] = cV + (Ly * ref[4] + Lz * ref[5])
    m = 1
    shared = 1.0 if slack_mode == CBF_SHARED else 0.0
    for j in range(k):
        if not keep[j]:
            continue
        A[m, 0] = G[j, 0]
        A[m, 1] = G[j, 1]
        A[m, 2] = shared
        A[m, 3] = 1.0 if n == 4 else 0.0
        lo[m] = c[j]
        up[m] = INF
        m += 1
    for s in (1.0, -1.0):
        A[m, 0] = s
        A[m, 1] = -tan_tilt
        A[m, 2] = 0.0
        A[m, 3] = 0.0
        lo[m] = -INF
        up[m] = tan_tilt * g
        m += 1
    return n, m, V


@njit(cache=True, error_model="numpy")
def n_active(n, m, fw, iw):  # type: ignore[no-untyped-def]
    """``len(LayerDiagnostics.active_codes)``: the CLF row, each barrier row, the tilt rows
    (once) and the bound of ``a_z`` (thrust) with a non-zero multiplier at the answer."""
    count = 0
    tilt = False
    thrust = False
    for jj in range(iw[IW_Q]):
        if fw[U_OFFSET + jj] == 0.0:
            continue
        con = iw[jj]
        if con < n:
            if con == 1:
                thrust = True
        elif con - n >= m - 2:
            tilt = True
        else:
            count += 1
    return count + (1 if tilt else 0) + (1 if thrust else 0)


@njit(cache=True, error_model="numpy")
def position_layer(x, ref, k, G, c, keep, P, I, sel, qb, fw, iw, xs, out, a, timing):  # type: ignore[no-untyped-def]
    """``PositionController.solve``: ``a`` (2) and ``out = (status, fallback, clf slack,
    cbf slack, V, n_active)``; ``sel[0]`` is selection's size guess (updated here).
    ``qb = (h, f, A, lo, up, lb, ub)`` are QP buffers. Returns the cycles spent in QP
    solves (0 unless ``timing``)."""
    h, f, A, lo, up, lb, ub = qb
    mode = I[I_CBF_SLACK]
    w = P[P_CBF_W]
    selection = I[I_SELECTION] != 0
    fallback = 0
    resolves = 0
    first = True
    spent = 0
    n = 3
    m = 0
    while True:
        n, m, V = position_qp(x, ref, k, G, c, keep, P, I, mode, w, h, f, A, lo, up, lb, ub)
        c0 = cycles() if timing else 0
        status = solve_qp(h, f, A, lo, up, lb, ub, n, m, xs, fw, iw, P[P_PRIMAL_TOL])
        if timing:
            spent += cycles() - c0
        if first:
            out[0] = status
            out[4] = V
            first = False
        if status == OPTIMAL:
            if selection and resolves < MAX_RESOLVES and violated_rows(k, G, c, keep, xs[0], xs[1]):
                resolves += 1
                continue
            break
        if fallback == 1:
            out[1] = 2.0
            out[2] = out[3] = out[5] = 0.0
            g = P[P_G]
            a1 = -BRAKE_GAIN * x[3]
            a0 = -BRAKE_GAIN * x[1]
            a1 = min(max(a1, -g), P[P_AZ_MAX])
            lim = P[P_TAN_TILT] * (a1 + g)
            a0 = min(max(a0, -lim), lim)
            a[0] = a0
            a[1] = a1
            return spent
        fallback = 1
        mode = CBF_SEPARATE
        w = P[P_FALLBACK_W]
        for j in range(k):
            keep[j] = True
    out[1] = float(fallback)
    sel[0] = min(math.hypot(xs[0], xs[1]) + ACCEL_MARGIN, P[P_ACCEL_BOUND])
    out[2] = max(xs[2], 0.0)
    out[3] = 0.0
    if n == 4:
        out[3] = max(xs[3], 0.0)
    elif mode == CBF_SHARED:
        short = -INF
        any_kept = False
        for j in range(k):
            if keep[j]:
                s = c[j] - (G[j, 0] * xs[0] + G[j, 1] * xs[1])
                if not any_kept or s > short:
                    short = s
                any_kept = True
        if any_kept:
            out[3] = max(short, 0.0)
    out[5] = n_active(n, m, fw, iw)
    a[0] = xs[0]
    a[1] = xs[1]
    return spent


@njit(cache=True, error_model="numpy")
def mapping(a, phi, P, I):  # type: ignore[no-untyped-def]
    """``virtual_to_physical``: ``(u1d, φ_d)``."""
    fy = a[0]
    fz = a[1] + P[P_G]
    phi_d = math.atan2(-fy, fz)
    if I[I_MAPPING] == 1:
        u1d = P[P_MASS] * math.hypot(fy, fz)
    else:
        u1d = P[P_MASS] * max(-fy * math.sin(phi) + fz * math.cos(phi), 0.0)
    return u1d, phi_d


@njit(cache=True, error_model="numpy")
def wrap_angle(v):  # type: ignore[no-untyped-def]
    """``v`` wrapped to ``(-π, π]``."""
    return math.atan2(math.sin(v), math.cos(v))


@njit(cache=True, error_model="numpy")
def attitude_qp(x, u1d, phi_d, k, G, c, keep, P, I, h, f, A, lo, up, lb, ub):  # type: ignore[no-untyped-def]
    """The attitude QP with the kept barrier rows of ``k`` (0: none); ``n = 4``.
    Returns ``(m, V, h_tilt)``."""
    phi = x[4]
    omega = x[5]
    p11, p12, p22 = P[P_A_P11], P[P_A_P12], P[P_A_P22]
    gain = P[P_GAIN]
    mass = P[P_MASS]
    g = P[P_G]
    two_fmax = P[P_TWO_FMAX]
    h[0] = 2.0
    h[1] = 2.0 * P[P_MOMENT_W]
    h[2] = 0.0
    h[3] = 0.0
    f[0] = -2.0 * u1d
    f[1] = 0.0
    f[2] = P[P_A_CLF_W]
    f[3] = P[P_A_CBF_W]
    lb[0] = 0.0
    ub[0] = two_fmax
    lb[1] = -INF
    ub[1] = INF
    lb[2] = 0.0
    ub[2] = INF
    lb[3] = 0.0
    ub[3] = INF
    e = math.atan2(math.sin(phi - phi_d), math.cos(phi - phi_d))
    V = p11 * e * e + 2.0 * p12 * e * omega + p22 * omega * omega
    L = 2.0 * (p12 * e + p22 * omega)
    cV = -P[P_A_GAMMA] * V - 2.0 * omega * (p11 * e + p12 * omega)
    A[0, 0] = 0.0
    A[0, 1] = L * gain
    A[0, 2] = -1.0
    A[0, 3] = 0.0
    lo[0] = -INF
    up[0] = cV
    m = 1
    if k > 0:
        by = -math.sin(phi)
        bz = math.cos(phi)
        for j in range(k):
            if not keep[j]:
                continue
            A[m, 0] = (G[j, 0] * by + G[j, 1] * bz) / mass
            A[m, 1] = 0.0
            A[m, 2] = 0.0
            A[m, 3] = 1.0
            lo[m] = c[j] + g * G[j, 1]
            up[m] = INF
            m += 1
    mt = P[P_A_MAX_TILT]
    h_tilt = mt * mt - phi * phi
    if I[I_ATT_TILT] != 0:
        hd = -2.0 * phi * omega
        A[m, 0] = 0.0
        A[m, 1] = (-2.0 * phi) * gain
        A[m, 2] = 0.0
        A[m, 3] = 1.0
        lo[m] = 2.0 * omega * omega - P[P_TILT_BETA] * hd - P[P_TILT_ALPHA] * h_tilt
        up[m] = INF
        m += 1
    for s in (-1.0, 1.0):
        A[m, 0] = 1.0
        A[m, 1] = s
        A[m, 2] = 0.0
        A[m, 3] = 0.0
        lo[m] = 0.0
        up[m] = two_fmax
        m += 1
    return m, V, h_tilt


@njit(cache=True, error_model="numpy")
def attitude_layer(x, u1d, phi_d, k, G, c, keep, P, I, qb, fw, iw, xs, out, u, timing):  # type: ignore[no-untyped-def]
    """``AttitudeController.solve``: ``u`` (2) and ``out = (status, fallback, clf slack,
    cbf slack, V, tilt h)``; ``k = 0`` without obstacle barriers. Returns the cycles spent
    in QP solves (0 unless ``timing``)."""
    h, f, A, lo, up, lb, ub = qb
    phi = x[4]
    resolves = 0
    first = True
    spent = 0
    while True:
        m, V, h_tilt = attitude_qp(x, u1d, phi_d, k, G, c, keep, P, I, h, f, A, lo, up, lb, ub)
        c0 = cycles() if timing else 0
        status = solve_qp(h, f, A, lo, up, lb, ub, 4, m, xs, fw, iw, P[P_PRIMAL_TOL])
        if timing:
            spent += cycles() - c0
        if first:
            out[0] = status
            out[4] = V
            out[5] = h_tilt
            first = False
        if status != OPTIMAL:
            out[1] = 2.0
            out[2] = 0.0
            out[3] = 0.0
            e = wrap_angle(phi - phi_d)
            acc = -(P[P_A_P12] * e + P[P_A_P22] * x[5]) / P[P_A_R]
            u[0] = min(max(u1d, 0.0), P[P_TWO_FMAX])
            u[1] = acc * P[P_INERTIA]
            return spent
        if (
            k > 0
            and resolves < MAX_RESOLVES
            and attitude_violated_rows(k, G, c, keep, phi, P[P_MASS], P[P_G], xs[0], xs[3])
        ):
            resolves += 1
            continue
        break
    out[1] = 0.0
    out[2] = max(xs[2], 0.0)
    out[3] = max(xs[3], 0.0)
    u[0] = xs[0]
    u[1] = xs[1] * P[P_ARM]
    return spent
