"""Compiled assembly of the two layers' QPs into reusable DAQP-format buffers.

The maths is that of :mod:`quadcbf.certificates` (the readable NumPy reference, which the
tests hold these kernels to); here it is written as loops that numba compiles, because
building the matrices with vectorised NumPy costs 3-5× the DAQP solve itself (DESIGN §4).

DAQP format: ``bl <= [x; A x] <= bu``: the first ``n`` entries of ``bu``/``bl`` are the
simple bounds of ``x``, the rest belong to the rows of ``A`` (row-major, ``m × n``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
BIG = 1e30  # DAQP's "no bound"

# barrier row kinds
OBSTACLE, WALL = 0, 1


@njit(cache=True)
def barrier_rows(
    state: Array,
    obs_pos: Array,
    obs_vel: Array,
    obs_acc: Array,
    obs_rad: Array,
    params: Array,
    obstacle_mode: int,
    use_walls: bool,
    selection: bool,
    G: Array,
    c: Array,
    h: Array,
    keep: NDArray[np.bool_],
) -> int:
    """Fill rows ``G a >= c`` of ``ḧ + βḣ + αh >= 0`` for every obstacle, then the walls,
    and mark in ``keep`` those that constraint selection lets into the QP.

    ``params = [inflation, α, β, horizon, accel_bound, y_min, y_max, z_min, z_max,
    accel_guess]``;
    ``obstacle_mode``: 0 none, 1 time-varying, 2 time-invariant (``ȯ = ö = 0``).

    Obstacle ``j``: ``d = p - o``, ``w = v - ȯ``, ``h = |d|² - R²``, ``ḣ = 2dᵀw``,
    ``G = 2d``, ``c = 2dᵀö - 2|w|² - βḣ - αh``. Wall ``i`` (inward normal ``n``, offset
    ``e``): ``h = nᵀp - e - r``, ``G = n``, ``c = -βnᵀv - αh``.

    Selection keeps a row when its gap to the safety boundary (``|d| - R``, or ``h`` for a
    wall) could close within the horizon ``T`` under the worst relative motion,
    ``gap <= max(closing speed, 0) T + ½ (a_bound + |ö|) T²``, or when the row could bind
    for an acceleration as large as ``accel_guess`` (the last answer's size plus a margin),
    ``c > -|G| accel_guess``. Rows left out are checked against the answer afterwards
    (:func:`violated_rows`), so selection never changes it. Returns the number of rows.
    """
    py = state[0]
    vy = state[1]
    pz = state[2]
    vz = state[3]
    inflation = params[0]
    alpha = params[1]
    beta = params[2]
    T = params[3]
    abound = params[4]
    guess = params[9]
    k = 0
    if obstacle_mode != 0:
        for j in range(obs_rad.shape[0]):
            dy = py - obs_pos[j, 0]
            dz = pz - obs_pos[j, 1]
            if obstacle_mode == 1:
                wy = vy - obs_vel[j, 0]
                wz = vz - obs_vel[j, 1]
                ay = obs_acc[j, 0]
                az = obs_acc[j, 1]
            else:
                wy = vy
                wz = vz
                ay = 0.0
                az = 0.0
            R = obs_rad[j] + inflation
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
    if use_walls:
        # walls = [y_min, y_max, z_min, z_max]; normals (1,0), (-1,0), (0,1), (0,-1)
        for i in range(4):
            if i == 0:
                ny, nz, off = 1.0, 0.0, params[5]
            elif i == 1:
                ny, nz, off = -1.0, 0.0, -params[6]
            elif i == 2:
                ny, nz, off = 0.0, 1.0, params[7]
            else:
                ny, nz, off = 0.0, -1.0, -params[8]
            hi = (ny * py + nz * pz) - off - inflation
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


@njit(cache=True)
def violated_rows(
    n_rows: int, G: Array, c: Array, keep: NDArray[np.bool_], ay: float, az: float, tol: float
) -> int:
    """Add to ``keep`` every left-out row that ``a`` violates; returns how many."""
    added = 0
    for k in range(n_rows):
        if not keep[k] and G[k, 0] * ay + G[k, 1] * az < c[k] - tol * (1.0 + abs(c[k])):
            keep[k] = True
            added += 1
    return added


@njit(cache=True)
def position_qp(
    state: Array,
    p_ref: Array,
    v_ref: Array,
    a_ref: Array,
    params: Array,
    slack_linear: bool,
    cbf_slack_mode: int,
    cbf_weight: float,
    n_rows: int,
    G: Array,
    c: Array,
    keep: NDArray[np.bool_],
    H: Array,
    f: Array,
    A: Array,
    bu: Array,
    bl: Array,
    rows: NDArray[np.int64],
) -> tuple[int, float]:
    """Position-level QP (see :mod:`quadcbf.controllers.position`) into DAQP buffers.

    ``params = [p11, p12, p22, γ, tan φ_max, g, a_z,max, p]``; ``cbf_slack_mode``: 0 hard
    barriers, 1 shared with the CLF slack, 2 a separate slack of weight ``cbf_weight``
    (then ``n = 4``). ``rows[i]`` is the barrier row of QP row ``1 + i``. Returns the number
    of QP rows ``m`` and ``V_p``.
    """
    p11 = params[0]
    p12 = params[1]
    p22 = params[2]
    gamma = params[3]
    tan_tilt = params[4]
    g = params[5]
    az_max = params[6]
    slack_weight = params[7]
    ey = state[0] - p_ref[0]
    ez = state[2] - p_ref[1]
    edy = state[1] - v_ref[0]
    edz = state[3] - v_ref[1]
    n = 4 if cbf_slack_mode == 2 else 3
    for i in range(n):
        f[i] = 0.0
        for j in range(n):
            H[i, j] = 0.0
    H[0, 0] = 2.0
    H[1, 1] = 2.0
    if slack_linear:
        f[2] = slack_weight
    else:
        H[2, 2] = 2.0 * slack_weight
    if n == 4:
        f[3] = cbf_weight
    # simple bounds
    bl[0] = -BIG
    bu[0] = BIG
    bl[1] = -g
    bu[1] = min(az_max, BIG)
    bl[2] = 0.0
    bu[2] = BIG
    if n == 4:
        bl[3] = 0.0
        bu[3] = BIG
    # CLF: V = p11|e|² + 2p12 e·ė + p22|ė|²; L = 2(p12 e + p22 ė)
    V = (
        p11 * (ey * ey + ez * ez)
        + 2.0 * p12 * (ey * edy + ez * edz)
        + p22 * (edy * edy + edz * edz)
    )
    Ly = 2.0 * (p12 * ey + p22 * edy)
    Lz = 2.0 * (p12 * ez + p22 * edz)
    cV = -gamma * V - 2.0 * (edy * (p11 * ey + p12 * edy) + edz * (p11 * ez + p12 * edz))
    m = 0
    A[m, 0] = Ly
    A[m, 1] = Lz
    A[m, 2] = -1.0
    if n == 4:
        A[m, 3] = 0.0
    bu[n + m] = cV + (Ly * a_ref[0] + Lz * a_ref[1])
    bl[n + m] = -BIG
    m += 1
    for k in range(n_rows):
        if not keep[k]:
            continue
        A[m, 0] = G[k, 0]
        A[m, 1] = G[k, 1]
        A[m, 2] = 1.0 if cbf_slack_mode == 1 else 0.0
        if n == 4:
            A[m, 3] = 1.0
        bl[n + m] = c[k]
        bu[n + m] = BIG
        rows[m - 1] = k
        m += 1
    for s in (1.0, -1.0):
        A[m, 0] = s
        A[m, 1] = -tan_tilt
        A[m, 2] = 0.0
        if n == 4:
            A[m, 3] = 0.0
        bu[n + m] = tan_tilt * g
        bl[n + m] = -BIG
        m += 1
    return m, V


@njit(cache=True)
def attitude_qp(
    state: Array,
    phi_d: float,
    u1d: float,
    params: Array,
    n_rows: int,
    G: Array,
    c: Array,
    keep: NDArray[np.bool_],
    use_barriers: bool,
    tilt: bool,
    H: Array,
    f: Array,
    A: Array,
    bu: Array,
    bl: Array,
) -> tuple[int, float, float]:
    """Attitude-level QP (see :mod:`quadcbf.controllers.attitude`) into DAQP buffers.

    Decision ``(u1, μ = u2/l, δ_CLF, δ_CBF)``; ``params = [p11, p12, p22, γ_o, φ_max,
    α_tilt, β_tilt, m, g, l/Ixx, 2 F_max, w, λ_CLF, λ_CBF]``. Returns ``m``, ``V_o`` and the
    tilt barrier ``h = φ_max² - φ²``.
    """
    phi = state[4]
    omega = state[5]
    p11 = params[0]
    p12 = params[1]
    p22 = params[2]
    gamma = params[3]
    max_tilt = params[4]
    tilt_alpha = params[5]
    tilt_beta = params[6]
    mass = params[7]
    g = params[8]
    gain = params[9]
    two_fmax = params[10]
    for i in range(4):
        f[i] = 0.0
        for j in range(4):
            H[i, j] = 0.0
    H[0, 0] = 2.0
    H[1, 1] = 2.0 * params[11]
    f[0] = -2.0 * u1d
    f[2] = params[12]
    f[3] = params[13]
    bl[0] = 0.0
    bu[0] = min(two_fmax, BIG)
    bl[1] = -BIG
    bu[1] = BIG
    bl[2] = 0.0
    bu[2] = BIG
    bl[3] = 0.0
    bu[3] = BIG
    e = math.atan2(math.sin(phi - phi_d), math.cos(phi - phi_d))
    V = p11 * e * e + 2.0 * p12 * e * omega + p22 * omega * omega
    L = 2.0 * (p12 * e + p22 * omega)
    cV = -gamma * V - 2.0 * omega * (p11 * e + p12 * omega)
    m = 0
    A[m, 0] = 0.0
    A[m, 1] = L * gain
    A[m, 2] = -1.0
    A[m, 3] = 0.0
    bu[4 + m] = cV
    bl[4 + m] = -BIG
    m += 1
    if use_barriers:
        by = -math.sin(phi)
        bz = math.cos(phi)
        for k in range(n_rows):
            if not keep[k]:
                continue
            A[m, 0] = (G[k, 0] * by + G[k, 1] * bz) / mass
            A[m, 1] = 0.0
            A[m, 2] = 0.0
            A[m, 3] = 1.0
            bl[4 + m] = c[k] + g * G[k, 1]
            bu[4 + m] = BIG
            m += 1
    h_tilt = max_tilt * max_tilt - phi * phi
    if tilt:
        hd = -2.0 * phi * omega
        A[m, 0] = 0.0
        A[m, 1] = (-2.0 * phi) * gain
        A[m, 2] = 0.0
        A[m, 3] = 1.0
        bl[4 + m] = 2.0 * omega * omega - tilt_beta * hd - tilt_alpha * h_tilt
        bu[4 + m] = BIG
        m += 1
    for s in (-1.0, 1.0):
        A[m, 0] = 1.0
        A[m, 1] = s
        A[m, 2] = 0.0
        A[m, 3] = 0.0
        bl[4 + m] = 0.0
        bu[4 + m] = min(two_fmax, BIG)
        m += 1
    return m, V, h_tilt


@njit(cache=True)
def active_rows(
    n: int, m: int, A: Array, x: Array, bl: Array, bu: Array, tol: float, out: NDArray[np.int64]
) -> int:
    """Write into ``out`` the indices of the QP rows (of ``m``) that hold with equality at
    ``x`` (relative tolerance ``tol``); returns how many."""
    count = 0
    for i in range(m):
        ax = 0.0
        for j in range(n):
            ax += A[i, j] * x[j]
        lo = bl[n + i]
        hi = bu[n + i]
        if abs(ax - lo) <= tol * (1.0 + abs(lo)) or abs(ax - hi) <= tol * (1.0 + abs(hi)):
            out[count] = i
            count += 1
    return count


@njit(cache=True)
def attitude_violated_rows(
    n_rows: int,
    G: Array,
    c: Array,
    keep: NDArray[np.bool_],
    phi: float,
    mass: float,
    g: float,
    u1: float,
    slack: float,
    tol: float,
) -> int:
    """Add to ``keep`` every left-out barrier row that ``(u1, δ_CBF)`` violates."""
    by = -math.sin(phi)
    bz = math.cos(phi)
    added = 0
    for k in range(n_rows):
        if keep[k]:
            continue
        lhs = (G[k, 0] * by + G[k, 1] * bz) / mass * u1 + slack
        rhs = c[k] + g * G[k, 1]
        if lhs < rhs - tol * (1.0 + abs(rhs)):
            keep[k] = True
            added += 1
    return added


def warm_up() -> None:
    """Compile every kernel (numba caches them on disk after the first run)."""
    z2 = np.zeros((1, 2))
    z1 = np.ones(1)
    x = np.array([5.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    G = np.zeros((8, 2))
    v = np.zeros(8)
    keep = np.ones(8, dtype=np.bool_)
    params = np.array([0.1, 1.0, 2.0, 1.0, 10.0, 0.0, 10.0, 0.0, 10.0, 1.0])
    n = barrier_rows(x, z2 + 1, z2, z2, z1, params, 1, True, True, G, v, v.copy(), keep)
    violated_rows(n, G, v, keep, 0.0, 0.0, 1e-9)
    H = np.zeros((4, 4))
    f = np.zeros(4)
    A = np.zeros((16, 4))
    bu = np.zeros(20)
    bl = np.zeros(20)
    rows = np.zeros(16, dtype=np.int64)
    pp = np.array([1.0, 1.0, 1.0, 1.0, 0.7, 9.81, 10.0, 10.0])
    position_qp(x, z1, z1, z1, pp, True, 0, 1e4, n, G, v, keep, H, f, A, bu, bl, rows)
    ap = np.array([1.0, 1.0, 1.0, 1.0, 0.7, 1.0, 2.0, 0.3, 9.81, 1e4, 7.0, 0.01, 1e4, 1e4])
    attitude_qp(x, 0.0, 3.0, ap, n, G, v, keep, True, True, H, f, A, bu, bl)
    attitude_violated_rows(n, G, v, keep, 0.0, 0.3, 9.81, 3.0, 0.0, 1e-9)
    active_rows(4, 4, A, f, bl, bu, 1e-6, rows)
