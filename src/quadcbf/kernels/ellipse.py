"""The distance from a point to an ellipse, with the foot point's normal and curvature.

In the ellipse's own frame (semi-axes ``a`` along ``u``, ``b`` along ``v``), the point
``q`` closest to ``p`` on the boundary ``(u/a)² + (v/b)² = 1`` is
``q = (a² p_u / (s + a²), b² p_v / (s + b²))`` where ``s`` is the root of

    F(s) = (a p_u / (s + a²))² + (b p_v / (s + b²))² - 1

on ``s > -min(a², b²)``: ``s > 0`` outside, ``s < 0`` inside (``s`` is the Lagrange
multiplier of the projection; ``p - q = s ∇(½ quadratic form)``). ``F`` is convex and
decreasing there, so a Newton iteration safeguarded by bisection finds it to machine
precision. The signed distance is ``±|p - q|``, the outward unit normal at ``q`` is
``n ∝ (q_u / a², q_v / b²)``, and the boundary's curvature at ``q`` is
``κ = 1 / (a² b² (q_u²/a⁴ + q_v²/b⁴)^{3/2})``.

Outside the ellipse the distance ``d(p)`` is smooth (the ellipse is convex with a smooth
boundary, so every outside point has one foot point), with ``∇d = n`` and
``∇²d = κ / (1 + κ d) · t tᵀ`` (``t`` the unit tangent): what the ellipse barrier needs.
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels.options import UNCOUNTED

MAX_ITERATIONS = 100


@njit(**UNCOUNTED)
def _excess(s, a2, b2, au, bv):  # type: ignore[no-untyped-def]
    """``F(s)`` and ``F'(s)`` of the module docstring (``au = a p_u``, ``bv = b p_v``)."""
    ru = au / (s + a2)
    rv = bv / (s + b2)
    value = ru * ru + rv * rv - 1.0
    slope = -2.0 * (ru * ru / (s + a2) + rv * rv / (s + b2))
    return value, slope


@njit(**UNCOUNTED)
def _foot_point_major_first(pu, pv, a, b):  # type: ignore[no-untyped-def]
    """:func:`foot_point` for ``a >= b``."""
    a2 = a * a
    b2 = b * b
    au = a * pu
    bv = b * pv
    level = (pu / a) ** 2 + (pv / b) ** 2 - 1.0
    if level < 0.0 and abs(pv) <= 1e-12 * a and abs(pu) < (a2 - b2) / a:
        # inside, on the medial axis: F has no root above -b²; the foot points are the pair
        # (a² p_u / (a² - b²), ±b sqrt(1 - (q_u/a)²)), at the limit s = -b²
        qu = a2 * pu / (a2 - b2)
        qv = math.copysign(b * math.sqrt(max(1.0 - (qu / a) ** 2, 0.0)), pv)
    else:
        if level >= 0.0:
            lo = 0.0
            hi = math.sqrt(au * au + bv * bv)  # F(hi) <= 0
        else:
            lo = -b2
            hi = 0.0
        s = lo
        if hi > lo:
            # the root: Newton from the bracket's end where F is positive, kept in the bracket
            s = lo if level >= 0.0 else 0.5 * (lo + hi)
            for _ in range(MAX_ITERATIONS):
                value, slope = _excess(s, a2, b2, au, bv)
                if value > 0.0:
                    lo = s
                else:
                    hi = s
                step = s - value / slope if slope < 0.0 else 0.5 * (lo + hi)
                if not (lo < step < hi):
                    step = 0.5 * (lo + hi)
                done = abs(step - s) <= 1e-15 * (1.0 + abs(s)) or hi - lo <= 1e-15 * (1.0 + abs(s))
                s = step
                if done:
                    break
        qu = a2 * pu / (s + a2)
        qv = b2 * pv / (s + b2) if s + b2 > 0.0 else 0.0
        # the boundary point itself, projected back onto the ellipse against round-off
        scale = math.sqrt((qu / a) ** 2 + (qv / b) ** 2)
        if scale > 0.0:
            qu /= scale
            qv /= scale
    nu = qu / a2
    nv = qv / b2
    norm = math.hypot(nu, nv)
    nu /= norm
    nv /= norm
    dist = math.hypot(pu - qu, pv - qv)
    if level < 0.0:
        dist = -dist
    kappa = 1.0 / (a2 * b2 * math.pow((qu * qu) / (a2 * a2) + (qv * qv) / (b2 * b2), 1.5))
    return dist, qu, qv, nu, nv, kappa


@njit(**UNCOUNTED)
def foot_point(pu, pv, a, b):  # type: ignore[no-untyped-def]
    """``(signed distance, q_u, q_v, n_u, n_v, κ)`` of the point ``(pu, pv)`` and the
    ellipse of semi-axes ``a, b`` centred at the origin, all in the ellipse's frame.

    Inside, on the medial axis (the segment of the major axis between the centres of
    curvature of its ends), the point has two nearest boundary points; the one on its own
    side of the major axis is returned."""
    if a >= b:
        return _foot_point_major_first(pu, pv, a, b)
    dist, qv, qu, nv, nu, kappa = _foot_point_major_first(pv, pu, b, a)
    return dist, qu, qv, nu, nv, kappa


@njit(**UNCOUNTED)
def distance(py, pz, cy, cz, a, b, angle):  # type: ignore[no-untyped-def]
    """``(signed distance, n_y, n_z, κ)`` from the world point ``(py, pz)`` to the ellipse of
    centre ``(cy, cz)``, semi-axes ``a, b``, turned by ``angle`` from the ``y`` axis;
    ``n`` is the outward unit normal at the foot point (world frame)."""
    ca = math.cos(angle)
    sa = math.sin(angle)
    dy = py - cy
    dz = pz - cz
    pu = ca * dy + sa * dz
    pv = -sa * dy + ca * dz
    dist, _qu, _qv, nu, nv, kappa = foot_point(pu, pv, a, b)
    return dist, ca * nu - sa * nv, sa * nu + ca * nv, kappa
