"""The two layers' QPs, assembled in numba exactly as the default path assembles them.

Each function here is the compiled twin of a method of the default path, with the same
rows in the same order and the same floating-point operations in the same order:

- :func:`barrier_rows` — ``PositionController.barriers`` (``obstacle_barriers`` then
  ``wall_barriers``, ``certificates/cbf.py``);
- :func:`position_qp` — ``PositionController.build_qp``;
- :func:`position_layer` — ``PositionController.solve`` (relaxed retry, emergency brake,
  slacks, active-row count);
- :func:`attitude_qp` and :func:`attitude_layer` — ``AttitudeController.build_qp`` and
  ``.solve`` (roll PD fallback);
- :func:`mapping` — ``virtual_to_physical``.
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.fast.layout import (
    CBF_SEPARATE,
    CBF_SHARED,
    I_ATT_TILT,
    I_CBF_SLACK,
    I_CLF_QUADRATIC,
    I_MAPPING,
    I_OBSTACLE_BARRIER,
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
    P_INERTIA,
    P_INFLATION,
    P_MASS,
    P_MOMENT_W,
    P_P11,
    P_P12,
    P_P22,
    P_TAN_TILT,
    P_TILT_ALPHA,
    P_TILT_BETA,
    P_TWO_FMAX,
    P_Y_MAX,
    P_Y_MIN,
    P_Z_MAX,
    P_Z_MIN,
)
from quadcbf.fast.clock import cycles
from quadcbf.fast.qp import OPTIMAL, solve_qp

INF = math.inf
BRAKE_GAIN = 2.0  # PositionController's emergency brake a = -k v


@njit(cache=True)
def barrier_rows(x, obs, orad, P, I, G, c):  # type: ignore[no-untyped-def]
    """Rows ``G a >= c`` of the obstacle and wall barriers at state ``x``; returns their count.

    ``obs[j] = (o, ȯ, ö)`` of obstacle ``j``, ``orad[j]`` its radius.
    """
    py, vy, pz, vz = x[0], x[1], x[2], x[3]
    infl = P[P_INFLATION]
    alpha = P[P_ALPHA]
    beta = P[P_BETA]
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
            h = (dy * dy + dz * dz) - R * R
            hdot = 2.0 * (dy * wy + dz * wz)
            cc = 2.0 * (dy * ay + dz * az) - 2.0 * (wy * wy + wz * wz)
            c[k] = cc - beta * hdot - alpha * h
            G[k, 0] = 2.0 * dy
            G[k, 1] = 2.0 * dz
            k += 1
    if I[I_WALL_BARRIER] != 0:
        # inward normals (1,0), (-1,0), (0,1), (0,-1); h = nᵀp - d - r, ḣ = nᵀv
        hw0 = (py - P[P_Y_MIN]) - infl
        hw1 = (-py - (-P[P_Y_MAX])) - infl
        hw2 = (pz - P[P_Z_MIN]) - infl
        hw3 = (-pz - (-P[P_Z_MAX])) - infl
        c[k] = -beta * vy - alpha * hw0
        c[k + 1] = -beta * (-vy) - alpha * hw1
        c[k + 2] = -beta * vz - alpha * hw2
        c[k + 3] = -beta * (-vz) - alpha * hw3
        G[k, 0], G[k, 1] = 1.0, 0.0
        G[k + 1, 0], G[k + 1, 1] = -1.0, 0.0
        G[k + 2, 0], G[k + 2, 1] = 0.0, 1.0
        G[k + 3, 0], G[k + 3, 1] = 0.0, -1.0
        k += 4
    return k


@njit(cache=True)
def _clf(p11, p12, p22, gamma, e0, e1, d0, d1, L):  # type: ignore[no-untyped-def]
    """``RiccatiCLF.constraint``: ``L`` into ``L[:2]``; returns ``(c, V)``."""
    V = p11 * (e0 * e0 + e1 * e1) + 2.0 * p12 * (e0 * d0 + e1 * d1) + p22 * (d0 * d0 + d1 * d1)
    L[0] = 2.0 * (p12 * e0 + p22 * d0)
    L[1] = 2.0 * (p12 * e1 + p22 * d1)
    c = -gamma * V - 2.0 * (d0 * (p11 * e0 + p12 * d0) + d1 * (p11 * e1 + p12 * d1))
    return c, V


@njit(cache=True)
def position_qp(x, ref, k, G, c, P, I, use_w, w, h, f, A, lo, up, lb, ub, L):  # type: ignore[no-untyped-def]
    """``PositionController.build_qp`` with barrier rows ``G, c`` (``k`` of them) and
    the reference ``ref = (p_ref, v_ref, a_ref)``; ``use_w`` adds the barrier slack
    ``δ_cbf`` with weight ``w``. Returns ``(n, m, V)``."""
    clf_c, V = _clf(
        P[P_P11], P[P_P12], P[P_P22], P[P_GAMMA],
        x[0] - ref[0], x[2] - ref[1], x[1] - ref[2], x[3] - ref[3], L,
    )
    n = 4 if use_w else 3
    m = 1 + k + 2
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
    if use_w:
        f[3] = w
    for r in range(m):
        for i in range(4):
            A[r, i] = 0.0
        lo[r] = -INF
        up[r] = INF
    A[0, 0] = L[0]
    A[0, 1] = L[1]
    A[0, 2] = -1.0
    up[0] = clf_c + (L[0] * ref[4] + L[1] * ref[5])
    shared = I[I_CBF_SLACK] == CBF_SHARED
    for j in range(k):
        A[1 + j, 0] = G[j, 0]
        A[1 + j, 1] = G[j, 1]
        if use_w:
            A[1 + j, 3] = 1.0
        elif shared:
            A[1 + j, 2] = 1.0
        lo[1 + j] = c[j]
    A[1 + k, 0] = 1.0
    A[1 + k, 1] = -tan_tilt
    A[2 + k, 0] = -1.0
    A[2 + k, 1] = -tan_tilt
    up[1 + k] = tan_tilt * g
    up[2 + k] = tan_tilt * g
    lb[0] = -INF
    ub[0] = INF
    lb[1] = -g
    ub[1] = P[P_AZ_MAX]
    for i in range(2, 4):
        lb[i] = 0.0
        ub[i] = INF
    return n, m, V


@njit(cache=True)
def _n_active(n, m, k, A, lo, up, ub, xs):  # type: ignore[no-untyped-def]
    """``len(PositionController._active(...))``: rows at a bound to 1e-6 (relative)."""
    count = 0
    tilt = False
    for r in range(m):
        ax = 0.0
        for i in range(n):
            ax += A[r, i] * xs[i]
        ref = lo[r] if math.isfinite(lo[r]) else up[r]
        tol = 1e-6 * (1.0 + abs(ref))
        hit = abs(ax - lo[r]) <= tol or abs(ax - up[r]) <= tol
        if hit:
            if r <= k:
                count += 1
            else:
                tilt = True
    if tilt:
        count += 1
    if abs(xs[1] - ub[1]) <= 1e-6 * (1 + abs(ub[1])):
        count += 1
    return count


@njit(cache=True)
def position_layer(t, x, ref, k, G, c, P, I, qb, fw, iw, xs, out, a, timing):  # type: ignore[no-untyped-def]
    """``PositionController.solve``: ``a`` (2) and ``out = (status, fallback, clf slack,
    cbf slack, V, n_active)``. ``qb = (h, f, A, lo, up, lb, ub, L)`` are QP buffers.
    Returns the cycles spent in QP solves (0 unless ``timing``)."""
    h, f, A, lo, up, lb, ub, L = qb
    mode = I[I_CBF_SLACK]
    use_w = mode == CBF_SEPARATE
    n, m, V = position_qp(x, ref, k, G, c, P, I, use_w, P[P_CBF_W], h, f, A, lo, up, lb, ub, L)
    c0 = cycles() if timing else 0
    status = solve_qp(h, f, A, lo, up, lb, ub, n, m, xs, fw, iw)
    spent = cycles() - c0 if timing else 0
    out[0] = status
    out[1] = 0.0
    out[2] = 0.0
    out[3] = 0.0
    out[4] = V
    out[5] = 0.0
    if status != OPTIMAL:
        n, m, _ = position_qp(
            x, ref, k, G, c, P, I, True, P[P_FALLBACK_W], h, f, A, lo, up, lb, ub, L
        )
        c0 = cycles() if timing else 0
        retry = solve_qp(h, f, A, lo, up, lb, ub, n, m, xs, fw, iw)
        if timing:
            spent += cycles() - c0
        if retry == OPTIMAL:
            out[1] = 1.0
        else:
            out[1] = 2.0
            g = P[P_G]
            a0 = -BRAKE_GAIN * x[1]
            a1 = -BRAKE_GAIN * x[3]
            a1 = min(max(a1, -g), P[P_AZ_MAX])
            lim = P[P_TAN_TILT] * (a1 + g)
            a0 = min(max(a0, -lim), lim)
            a[0] = a0
            a[1] = a1
            return spent
    out[2] = max(xs[2], 0.0)
    if n > 3:
        out[3] = max(xs[3], 0.0)
    elif mode == CBF_SHARED:
        if k > 0:
            short = -INF
            for j in range(k):
                s = c[j] - (G[j, 0] * xs[0] + G[j, 1] * xs[1])
                if s > short:
                    short = s
            out[3] = max(short, 0.0)
    out[5] = _n_active(n, m, k, A, lo, up, ub, xs)
    a[0] = xs[0]
    a[1] = xs[1]
    return spent


@njit(cache=True)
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


@njit(cache=True)
def wrap_angle(v):  # type: ignore[no-untyped-def]
    """``x`` wrapped to ``(-π, π]``."""
    return math.atan2(math.sin(v), math.cos(v))


@njit(cache=True)
def attitude_qp(x, u1d, phi_d, k, G, c, P, I, h, f, A, lo, up, lb, ub):  # type: ignore[no-untyped-def]
    """``AttitudeController.build_qp`` with ``k`` barrier rows (0: none). Returns
    ``(m, V)``; ``n`` is 4."""
    phi = x[4]
    omega = x[5]
    e = wrap_angle(phi - phi_d)
    p11, p12, p22 = P[P_A_P11], P[P_A_P12], P[P_A_P22]
    V = p11 * (e * e) + 2.0 * p12 * (e * omega) + p22 * (omega * omega)
    Lc = 2.0 * (p12 * e + p22 * omega)
    clf_c = -P[P_A_GAMMA] * V - 2.0 * (omega * (p11 * e + p12 * omega))
    tilt = I[I_ATT_TILT] != 0
    m = 1 + k + (1 if tilt else 0) + 2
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
    for r in range(m):
        for i in range(4):
            A[r, i] = 0.0
        lo[r] = -INF
        up[r] = INF
    A[0, 1] = Lc * gain
    A[0, 2] = -1.0
    up[0] = clf_c
    r = 1
    if k > 0:
        b0 = -math.sin(phi)
        b1 = math.cos(phi)
        for j in range(k):
            A[r + j, 0] = (G[j, 0] * b0 + G[j, 1] * b1) / mass
            A[r + j, 3] = 1.0
            lo[r + j] = c[j] + g * G[j, 1]
        r += k
    if tilt:
        mt = P[P_A_MAX_TILT]
        ht = mt * mt - phi * phi
        hdot = -2.0 * phi * omega
        A[r, 1] = (-2.0 * phi) * gain
        A[r, 3] = 1.0
        lo[r] = 2.0 * omega * omega - P[P_TILT_BETA] * hdot - P[P_TILT_ALPHA] * ht
        r += 1
    A[r, 0] = 1.0
    A[r, 1] = -1.0
    A[r + 1, 0] = 1.0
    A[r + 1, 1] = 1.0
    lo[r] = 0.0
    lo[r + 1] = 0.0
    up[r] = two_fmax
    up[r + 1] = two_fmax
    lb[0] = 0.0
    ub[0] = two_fmax
    lb[1] = -INF
    ub[1] = INF
    lb[2] = 0.0
    ub[2] = INF
    lb[3] = 0.0
    ub[3] = INF
    return m, V


@njit(cache=True)
def attitude_layer(x, u1d, phi_d, k, G, c, P, I, qb, fw, iw, xs, out, u, timing):  # type: ignore[no-untyped-def]
    """``AttitudeController.solve``: ``u`` (2) and ``out = (status, fallback, clf slack,
    cbf slack, V, tilt h)``. Returns the cycles spent in the QP solve (0 unless ``timing``)."""
    h, f, A, lo, up, lb, ub, _L = qb
    m, V = attitude_qp(x, u1d, phi_d, k, G, c, P, I, h, f, A, lo, up, lb, ub)
    c0 = cycles() if timing else 0
    status = solve_qp(h, f, A, lo, up, lb, ub, 4, m, xs, fw, iw)
    spent = cycles() - c0 if timing else 0
    phi = x[4]
    mt = P[P_A_MAX_TILT]
    out[0] = status
    out[1] = 0.0
    out[2] = 0.0
    out[3] = 0.0
    out[4] = V
    out[5] = math.pow(mt, 2.0) - phi * phi
    if status != OPTIMAL:
        out[1] = 2.0
        e = wrap_angle(phi - phi_d)
        acc = -(P[P_A_P12] * e + P[P_A_P22] * x[5]) / P[P_A_R]
        u[0] = min(max(u1d, 0.0), P[P_TWO_FMAX])
        u[1] = acc * P[P_INERTIA]
        return spent
    out[2] = max(xs[2], 0.0)
    out[3] = max(xs[3], 0.0)
    u[0] = xs[0]
    u[1] = xs[1] * P[P_ARM]
    return spent
