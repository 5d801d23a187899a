"""Obstacle motion laws and the position reference law, compiled (numba).

Each obstacle ``j`` has a law code ``kind[j]`` (:class:`~quadcbf.kernels.layout.MotionKind`)
and a parameter row ``mpar[j]``:

=====================  ==================================================
law                    ``mpar[j]``
=====================  ==================================================
static                 ``y, z``
constant velocity      ``y0, z0, vy, vz, t0``: ``o = o0 + v (t - t0)`` (paper eq. 16)
sinusoid               ``cy, cz, Ay, Az, ωy, ωz, ψy, ψz``: ``o = c + A ⊙ sin(ω t + ψ)``
waypoints              ``speed, total, loop, offset, segments``
=====================  ==================================================

A waypoint path keeps its (closed, if looping) polyline in the shared arrays ``wp_pts``
(rows ``offset .. offset + segments``), ``wp_len`` and ``wp_cum`` (segment lengths, with a
trailing 0, and cumulative lengths): constant speed along the polyline, ``ö = 0`` within a
segment (the corners are instantaneous turns).

:func:`obstacle_states` writes ``o, ȯ, ö`` into the first six columns of an obstacle table
(:class:`~quadcbf.kernels.layout.Obstacle`); :func:`reference_state` writes
``p_ref, v_ref, a_ref`` into a controller's memory.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadcbf.kernels.finite import all_finite
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import MotionKind
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import ReferenceKind
from quadcbf.kernels.options import UNCOUNTED

#: Width of a motion parameter row.
MPAR_WIDTH = 8


@njit(cache=True, error_model="numpy", inline="always")
def finite_table(obstacles):  # type: ignore[no-untyped-def]
    """Whether every entry of an obstacle table is finite."""
    return all_finite(obstacles)


@njit(**UNCOUNTED)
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


@njit(**UNCOUNTED)
def obstacle_states(t, kind, mpar, wp_pts, wp_len, wp_cum, out):  # type: ignore[no-untyped-def]
    """``out[j, :6] = (oy, oz, ȯy, ȯz, öy, öz)`` of every obstacle at time ``t``."""
    for j in range(kind.shape[0]):
        state_of(t, j, kind, mpar, wp_pts, wp_len, wp_cum, out)


@njit(**UNCOUNTED)
def states_of(t, index, count, kind, mpar, wp_pts, wp_len, wp_cum, out):  # type: ignore[no-untyped-def]
    """:func:`obstacle_states` of the obstacles ``index[:count]`` only."""
    for i in range(count):
        state_of(t, index[i], kind, mpar, wp_pts, wp_len, wp_cum, out)


@njit(cache=True, error_model="numpy", inline="always")
def state_of(t, j, kind, mpar, wp_pts, wp_len, wp_cum, out):  # type: ignore[no-untyped-def]
    """``out[j, :6] = (oy, oz, ȯy, ȯz, öy, öz)`` of obstacle ``j`` at time ``t``."""
    p = mpar[j]
    kd = kind[j]
    if kd == MotionKind.STATIC.value:
        out[j, 0] = p[0]
        out[j, 1] = p[1]
        out[j, 2] = out[j, 3] = out[j, 4] = out[j, 5] = 0.0
    elif kd == MotionKind.CONSTANT_VELOCITY.value:
        dt = t - p[4]
        out[j, 0] = p[0] + p[2] * dt
        out[j, 1] = p[1] + p[3] * dt
        out[j, 2] = p[2]
        out[j, 3] = p[3]
        out[j, 4] = 0.0
        out[j, 5] = 0.0
    elif kd == MotionKind.SINUSOID.value:
        arg = p[4] * t + p[6]
        s = math.sin(arg)
        c = math.cos(arg)
        for ax in range(2):
            w = p[4 + ax]
            if ax == 1 and (w != p[4] or p[7] != p[6]):
                # the z axis has its own frequency or phase (the generators' sweeps share
                # them: one sin and cos then serve both axes, bit for bit the same)
                arg = w * t + p[7]
                s = math.sin(arg)
                c = math.cos(arg)
            amp = p[2 + ax]
            out[j, ax] = p[ax] + amp * s
            out[j, 2 + ax] = amp * w * c
            out[j, 4 + ax] = -amp * (w * w) * s
    else:
        _waypoints(t, p, wp_pts, wp_len, wp_cum, out, j)


#: relative widening of :func:`law_bounds` (the rounding of the states it bounds)
BOUND_SLACK = 1e-12


@njit(**UNCOUNTED)
def law_bounds(kind, mpar):  # type: ignore[no-untyped-def]
    """``(v̄, ā)``: bounds on every obstacle's speed ``|ȯ|`` and on the acceleration ``|ö|``
    that :func:`obstacle_states` writes, at every time. Static: 0, 0; constant velocity:
    ``|v|``, 0; sinusoid: ``|(A_y ω_y, A_z ω_z)|``, ``|(A_y ω_y², A_z ω_z²)|``; waypoints:
    the path's speed, 0 (its corners are instantaneous turns, written as ``ö = 0``). Each
    is widened by ``BOUND_SLACK`` (relative). An obstacle therefore moves at most ``v̄ τ``
    in any ``τ`` seconds (its position is continuous: a looping path is closed)."""
    speed = 0.0
    accel = 0.0
    for j in range(kind.shape[0]):
        p = mpar[j]
        kd = kind[j]
        if kd == MotionKind.CONSTANT_VELOCITY.value:
            speed = max(speed, math.hypot(p[2], p[3]))
        elif kd == MotionKind.SINUSOID.value:
            speed = max(speed, math.hypot(p[2] * p[4], p[3] * p[5]))
            accel = max(accel, math.hypot(p[2] * p[4] * p[4], p[3] * p[5] * p[5]))
        elif kd != MotionKind.STATIC.value and p[1] != 0.0:  # a waypoint path that moves
            speed = max(speed, abs(p[0]))
    return speed * (1.0 + BOUND_SLACK), accel * (1.0 + BOUND_SLACK)


@njit(**UNCOUNTED)
def reference_state(t, params, flags_reference, memory):  # type: ignore[no-untyped-def]
    """``p_ref, v_ref, a_ref`` at time ``t`` into ``memory[Memory.REF_*]``.

    Set-point: ``p_ref = goal``, ``v_ref = a_ref = 0``. Line: ``p_ref = start + s(τ) Δ``
    with ``Δ = goal - start``, ``τ = clip(t / T, 0, 1)``, the minimum-jerk law
    ``s = 10τ³ - 15τ⁴ + 6τ⁵`` and its derivatives (zero outside ``0 < t < T``); ``T`` is
    chosen when the parameters are packed so that the peak speed ``1.875 |Δ| / T`` is the
    reference's speed. An external reference (written by the caller) is left alone.
    """
    if flags_reference == ReferenceKind.EXTERNAL.value:
        return
    if flags_reference == ReferenceKind.SETPOINT.value:
        memory[Memory.REF_PY] = params[Param.REF_GOAL_Y]
        memory[Memory.REF_PZ] = params[Param.REF_GOAL_Z]
        memory[Memory.REF_VY] = 0.0
        memory[Memory.REF_VZ] = 0.0
        memory[Memory.REF_AY] = 0.0
        memory[Memory.REF_AZ] = 0.0
        return
    T = params[Param.REF_DURATION]
    tau = min(max(t / T, 0.0), 1.0)
    s = math.pow(tau, 3.0) * (10 - 15 * tau + 6 * math.pow(tau, 2.0))
    if t >= T or t <= 0:
        ds = 0.0
        dds = 0.0
    else:
        ds = (30 * math.pow(tau, 2.0) - 60 * math.pow(tau, 3.0) + 30 * math.pow(tau, 4.0)) / T
        dds = (60 * tau - 180 * math.pow(tau, 2.0) + 120 * math.pow(tau, 3.0)) / math.pow(T, 2.0)
    dy = params[Param.REF_DELTA_Y]
    dz = params[Param.REF_DELTA_Z]
    memory[Memory.REF_PY] = params[Param.REF_START_Y] + s * dy
    memory[Memory.REF_PZ] = params[Param.REF_START_Z] + s * dz
    memory[Memory.REF_VY] = ds * dy
    memory[Memory.REF_VZ] = ds * dz
    memory[Memory.REF_AY] = dds * dy
    memory[Memory.REF_AZ] = dds * dz
