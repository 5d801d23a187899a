"""Obstacle motions and the position reference as parameter arrays, evaluated in numba.

Each obstacle ``j`` has a kind code ``kind[j]`` and a parameter row ``mpar[j]``:

=====================  ====  ==================================================
kind                   code  ``mpar[j]``
=====================  ====  ==================================================
static                 0     ``y, z``
constant velocity      1     ``y0, z0, vy, vz, t0``
sinusoid               2     ``cy, cz, Ay, Az, ωy, ωz, ψy, ψz``
waypoints              3     ``speed, total, loop, offset, segments``
=====================  ====  ==================================================

A waypoint path keeps its (closed, if looping) polyline in the shared arrays ``wp_pts``
(rows ``offset .. offset + segments``), ``wp_len`` and ``wp_cum`` (its segment lengths and
cumulative lengths, taken from :class:`quadcbf.world.motion.Waypoints` itself), so the
arithmetic is that of the Python motion models, operation for operation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.world.motion import ConstantVelocity, Motion, Sinusoid, Static, Waypoints

STATIC, CONSTANT_VELOCITY, SINUSOID, WAYPOINTS = 0, 1, 2, 3
MPAR_WIDTH = 8
SETPOINT, LINE = 0, 1

Array = NDArray[np.float64]


def pack_motions(
    motions: list[Motion],
) -> tuple[NDArray[np.int64], Array, Array, Array, Array]:
    """``(kind, mpar, wp_pts, wp_len, wp_cum)`` of a list of motion models.

    Raises :class:`QuadcbfError` for a motion model the fast path does not know.
    """
    n = len(motions)
    kind = np.zeros(n, dtype=np.int64)
    mpar = np.zeros((n, MPAR_WIDTH))
    pts: list[Array] = []
    lens: list[Array] = []
    cums: list[Array] = []
    offset = 0
    for j, mo in enumerate(motions):
        if isinstance(mo, Static):
            kind[j] = STATIC
            mpar[j, :2] = mo.position
        elif isinstance(mo, ConstantVelocity):
            kind[j] = CONSTANT_VELOCITY
            mpar[j, :5] = (*mo.position, *mo.velocity, mo.t0)
        elif isinstance(mo, Sinusoid):
            kind[j] = SINUSOID
            mpar[j, :8] = (*mo.center, *mo.amplitude, *mo.omega, *mo.phase)
        elif isinstance(mo, Waypoints):
            kind[j] = WAYPOINTS
            segs = len(mo.lengths)
            mpar[j, :5] = (mo.speed, mo.total, 1.0 if mo.loop else 0.0, offset, segs)
            pts.append(np.asarray(mo.points, dtype=float))
            lens.append(np.append(np.asarray(mo.lengths, dtype=float), 0.0))
            cums.append(np.asarray(mo.cumulative, dtype=float))
            offset += segs + 1
        else:
            raise QuadcbfError(
                f"fast path: obstacle {j} has a motion model it does not support "
                f"({type(mo).__name__}); use the default path"
            )
    wp_pts = np.vstack(pts) if pts else np.zeros((1, 2))
    wp_len = np.concatenate(lens) if lens else np.zeros(1)
    wp_cum = np.concatenate(cums) if cums else np.zeros(1)
    return kind, mpar, np.ascontiguousarray(wp_pts), wp_len, wp_cum


@njit(cache=True, error_model="numpy")
def _waypoints(t, p, wp_pts, wp_len, wp_cum, out, j):  # type: ignore[no-untyped-def]
    speed = p[0]
    total = p[1]
    loop = p[2] != 0.0
    off = int(p[3])
    segs = int(p[4])
    if total == 0.0 or speed == 0.0:
        out[j, 0] = wp_pts[off, 0]
        out[j, 1] = wp_pts[off, 1]
        out[j, 2] = out[j, 3] = out[j, 4] = out[j, 5] = 0.0
        return
    s = speed * t
    if loop:
        s = np.fmod(s, total)  # exact, as math.fmod
        if s < 0:
            s += total
    elif s >= total:
        out[j, 0] = wp_pts[off + segs, 0]
        out[j, 1] = wp_pts[off + segs, 1]
        out[j, 2] = out[j, 3] = out[j, 4] = out[j, 5] = 0.0
        return
    # searchsorted(cumulative, s, side="right") - 1
    k = -1
    for i in range(segs + 1):
        if wp_cum[off + i] <= s:
            k = i
        else:
            break
    k = min(max(k, 0), segs - 1)
    while wp_len[off + k] == 0.0 and k + 1 < segs:
        k += 1
    length = wp_len[off + k]
    dy = (wp_pts[off + k + 1, 0] - wp_pts[off + k, 0]) / length
    dz = (wp_pts[off + k + 1, 1] - wp_pts[off + k, 1]) / length
    along = s - wp_cum[off + k]
    out[j, 0] = wp_pts[off + k, 0] + dy * along
    out[j, 1] = wp_pts[off + k, 1] + dz * along
    out[j, 2] = dy * speed
    out[j, 3] = dz * speed
    out[j, 4] = 0.0
    out[j, 5] = 0.0


@njit(cache=True, error_model="numpy")
def obstacle_states(t, kind, mpar, wp_pts, wp_len, wp_cum, out):  # type: ignore[no-untyped-def]
    """``out[j] = (oy, oz, ȯy, ȯz, öy, öz)`` of every obstacle at time ``t``."""
    for j in range(kind.shape[0]):
        p = mpar[j]
        kd = kind[j]
        if kd == STATIC:
            out[j, 0] = p[0]
            out[j, 1] = p[1]
            out[j, 2] = out[j, 3] = out[j, 4] = out[j, 5] = 0.0
        elif kd == CONSTANT_VELOCITY:
            dt = t - p[4]
            out[j, 0] = p[0] + p[2] * dt
            out[j, 1] = p[1] + p[3] * dt
            out[j, 2] = p[2]
            out[j, 3] = p[3]
            out[j, 4] = 0.0
            out[j, 5] = 0.0
        elif kd == SINUSOID:
            for ax in range(2):
                arg = p[4 + ax] * t + p[6 + ax]
                s = math.sin(arg)
                c = math.cos(arg)
                amp = p[2 + ax]
                w = p[4 + ax]
                out[j, ax] = p[ax] + amp * s
                out[j, 2 + ax] = amp * w * c
                out[j, 4 + ax] = -amp * (w * w) * s
        else:
            _waypoints(t, p, wp_pts, wp_len, wp_cum, out, j)


@njit(cache=True, error_model="numpy")
def reference_state(t, rkind, rpar, out):  # type: ignore[no-untyped-def]
    """``out = (p_ref, v_ref, a_ref)`` (6 numbers) of the set-point or straight line.

    ``rpar = (goal_y, goal_z, start_y, start_z, delta_y, delta_z, duration)``; the line
    is :class:`quadcbf.controllers.reference.StraightLine` (minimum-jerk time law).
    """
    if rkind == SETPOINT:
        out[0] = rpar[0]
        out[1] = rpar[1]
        for i in range(2, 6):
            out[i] = 0.0
        return
    T = rpar[6]
    tau = min(max(t / T, 0.0), 1.0)
    s = math.pow(tau, 3.0) * (10 - 15 * tau + 6 * math.pow(tau, 2.0))
    if t >= T or t <= 0:
        ds = 0.0
        dds = 0.0
    else:
        ds = (30 * math.pow(tau, 2.0) - 60 * math.pow(tau, 3.0) + 30 * math.pow(tau, 4.0)) / T
        dds = (60 * tau - 180 * math.pow(tau, 2.0) + 120 * math.pow(tau, 3.0)) / math.pow(T, 2.0)
    for ax in range(2):
        d = rpar[4 + ax]
        out[ax] = rpar[2 + ax] + s * d
        out[2 + ax] = ds * d
        out[4 + ax] = dds * d
