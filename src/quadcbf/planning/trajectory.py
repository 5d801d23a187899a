"""Time laws along a planned polyline, and the blend between two references.

A :class:`Polyline` flies each leg with the minimum-jerk law ``s(τ) = 10τ³ - 15τ⁴ + 6τ⁵``
(the built-in line reference's law), at rest at every vertex: ``p_ref``, ``v_ref`` and
``a_ref`` are continuous everywhere, and ``p_ref`` never leaves the polyline (whose legs
were checked against the inflated true geometry). Each leg lasts long enough for both the
peak speed (``1.875 L / T``) and the peak acceleration (``5.7735 L / T²``) limits.

A :class:`Blend` joins an old reference to a new one over ``duration`` seconds with weight
``w = s((t - t0)/duration)``; as ``w``, ``ẇ`` and ``ẅ`` vanish at both ends, the blended
``p_ref``, ``v_ref`` and ``a_ref`` stay continuous across a replan.
"""

from __future__ import annotations

from typing import Any
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
State = tuple[Array, Array, Array]

_PEAK_SPEED = 1.875  # max s'(τ)
_PEAK_ACCEL = 10.0 / np.sqrt(3.0)  # max |s''(τ)|


def minimum_jerk(tau: float) -> tuple[float, float, float]:
    """``s, s', s''`` of the minimum-jerk law at ``τ`` (clipped to [0, 1])."""
    t = min(max(tau, 0.0), 1.0)
    s = t**3 * (10.0 - 15.0 * t + 6.0 * t * t)
    ds = 30.0 * t * t * (1.0 - t) ** 2
    dds = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
    return s, ds, dds


class TimedPath(Protocol):
    """Anything with ``state(t)``."""

    def state(self, t: float) -> State:
        """``(p, v, a)`` at ``t``."""
        ...


class Hold:
    """Rest at ``point``."""

    def __init__(self, point: Array) -> None:
        self.point = np.asarray(point, dtype=float).copy()

    def state(self, t: float) -> State:
        """``(point, 0, 0)``."""
        return self.point.copy(), np.zeros(2), np.zeros(2)


class Polyline:
    """The vertices ``points`` (K×2) flown leg by leg from ``t0`` (at rest until ``t0``)."""

    def __init__(self, points: Array, t0: float, speed: float, accel: float) -> None:
        self.points = np.asarray(points, dtype=float)
        legs = np.diff(self.points, axis=0)
        self.lengths = np.linalg.norm(legs, axis=1)
        keep = self.lengths > 1e-9
        self.legs = legs[keep]
        self.lengths = self.lengths[keep]
        self.durations = np.maximum(
            _PEAK_SPEED * self.lengths / speed, np.sqrt(_PEAK_ACCEL * self.lengths / accel)
        )
        self.t0 = float(t0)
        self.starts = self.t0 + np.concatenate([[0.0], np.cumsum(self.durations)])
        self.bases = np.vstack([self.points[:1], self.points[0] + np.cumsum(self.legs, axis=0)])

    @property
    def t_end(self) -> float:
        """When the last leg ends."""
        return float(self.starts[-1])

    def state(self, t: float) -> State:
        """``(p_ref, v_ref, a_ref)`` at ``t``."""
        if not len(self.legs) or t >= self.t_end:
            return self.bases[-1].copy(), np.zeros(2), np.zeros(2)
        if t <= self.t0:
            return self.bases[0].copy(), np.zeros(2), np.zeros(2)
        k = int(np.searchsorted(self.starts, t, side="right") - 1)
        T = self.durations[k]
        s, ds, dds = minimum_jerk((t - self.starts[k]) / T)
        d = self.legs[k]
        return self.bases[k] + s * d, (ds / T) * d, (dds / (T * T)) * d

    def sample(self, times: Array) -> Array:
        """``p_ref`` at each of ``times`` (K×2)."""
        return np.array([self.state(float(t))[0] for t in times])


class Blend:
    """``(1 - w) old + w new`` with ``w = s((t - t0)/duration)`` (``new`` after it)."""

    def __init__(self, old: TimedPath, new: TimedPath, t0: float, duration: float) -> None:
        self.old, self.new, self.t0, self.duration = old, new, float(t0), float(duration)

    @property
    def t_end(self) -> float:
        """When the blend is over."""
        return self.t0 + self.duration

    def state(self, t: float) -> State:
        """The blended ``(p, v, a)``."""
        pn, vn, an = self.new.state(t)
        if t >= self.t_end or self.duration <= 0:
            return pn, vn, an
        po, vo, ao = self.old.state(t)
        w, dw, ddw = minimum_jerk((t - self.t0) / self.duration)
        dw /= self.duration
        ddw /= self.duration**2
        dp, dv, da = pn - po, vn - vo, an - ao
        return po + w * dp, vo + w * dv + dw * dp, ao + w * da + 2.0 * dw * dv + ddw * dp


def _bezier5(points: Array, sigma: Array) -> tuple[Array, Array, Array]:
    """Position, first and second derivative of a quintic Bézier (6×2) at ``sigma``."""
    from math import comb

    n = 5
    s = sigma[:, None]
    p = sum(comb(n, k) * s**k * (1 - s) ** (n - k) * points[k] for k in range(n + 1))
    d1 = points[1:] - points[:-1]
    dp = n * sum(comb(n - 1, k) * s**k * (1 - s) ** (n - 1 - k) * d1[k] for k in range(n))
    d2 = d1[1:] - d1[:-1]
    ddp = n * (n - 1) * sum(
        comb(n - 2, k) * s**k * (1 - s) ** (n - 2 - k) * d2[k] for k in range(n - 1)
    )
    return np.asarray(p), np.asarray(dp), np.asarray(ddp)


class SmoothPath:
    """The vertices ``points`` (K×2) flown *through* their corners, from ``t0`` at
    ``start_speed`` (0: from rest) to rest at the last vertex.

    **Geometry.** Each interior corner is replaced by a quintic Bézier blend whose first
    three and last three control points lie on the incoming and outgoing legs, at up to
    ``corner`` metres (and half of each leg) from the vertex: the path is G² (tangent and
    curvature continuous, curvature zero where a blend meets a straight leg). When
    ``world`` is given, every blend is checked against the true geometry and halved until
    its samples keep ``clearance`` (down to 1 cm: nearly a stop at the vertex).

    **Time law.** The speed along arc length is limited by ``speed`` and by the lateral
    budget ``v² |κ| ≤ accel``; a forward-backward pass with tangential acceleration
    ``accel`` gives the trapezoidal profile, from rest to rest. That profile ``s₀(t)`` is
    then averaged over a sliding window ``smooth`` seconds long (``s(t) = mean of s₀ over
    [t - smooth, t]``), which makes ``s̈`` continuous and keeps ``|ṡ| ≤ speed`` and
    ``|s̈| ≤ accel``. ``p_ref = P(s)``, ``v_ref = ṡ T(s)``, ``a_ref = s̈ T(s) + ṡ² κN(s)``
    are continuous and ``p_ref`` stays on the checked path.

    **Starting in motion** (a replan of a moving vehicle). With ``start_speed = v₀ > 0``
    (capped by the speed limit at the start) the forward pass starts from ``v₀²`` instead
    of 0, and before ``t0`` the profile is taken as ``s₀(t) = v₀ (t − t0)``: motion at
    ``v₀`` along the first tangent ``T₀``, on the straight lead-in ``P(s) = P(0) + s T₀``
    (``s < 0``). The window's average is then continuous through ``t0`` as well: the
    reference starts ``v₀·smooth/2`` behind the first vertex, at speed ``v₀`` and with no
    acceleration, so a replan does not brake the vehicle to rest.
    """

    def __init__(
        self,
        points: Array,
        t0: float,
        speed: float,
        accel: float,
        *,
        corner: float = 1.0,
        smooth: float = 0.4,
        world: Any = None,
        clearance: float = 0.0,
        ds: float = 0.01,
        dt: float = 0.01,
        start_speed: float = 0.0,
    ) -> None:
        if not (np.isfinite(start_speed) and start_speed >= 0.0):
            raise ValueError(f"start_speed: must be finite and >= 0, got {start_speed}")
        pts = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
        self.points = pts[keep]
        self.t0 = float(t0)
        self.smooth = float(smooth)
        p, tan, kap = self._geometry(corner, world, clearance, ds)
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])
        self.p, self.tan, self.kap = p, tan, kap
        self.length = float(self.s[-1])
        # speed limit along s, then forward-backward pass (from rest to rest)
        curv = np.linalg.norm(kap, axis=1)
        vmax = np.minimum(speed, np.sqrt(accel / np.maximum(curv, 1e-12)))
        cap = vmax**2
        self.start_speed = min(float(start_speed), float(vmax[0]))
        cap[0], cap[-1] = self.start_speed**2, 0.0
        # forward-backward pass in v²: w_i = min_j (cap_j + 2a|s_i - s_j|) over j before
        # (forward) and after (backward) i, exactly, by running minima
        two_a_s = 2.0 * accel * self.s
        fwd = two_a_s + np.minimum.accumulate(cap - two_a_s)
        bwd = -two_a_s + np.minimum.accumulate((cap + two_a_s)[::-1])[::-1]
        v = np.sqrt(np.maximum(np.minimum(fwd, bwd), 0.0))
        dsi = np.diff(self.s)
        if self.length <= 1e-9:
            self.start_speed = 0.0
            self.times = np.array([0.0, dt])
            self.sr = np.zeros(2)
            self.vr = np.zeros(2)
            self.ar = np.zeros(2)
            self._duration = 0.0
            return
        dti = 2.0 * dsi / np.maximum(v[:-1] + v[1:], 1e-9)
        tt = np.concatenate([[0.0], np.cumsum(dti)])
        duration = float(tt[-1])
        m = max(1, round(self.smooth / dt)) if self.smooth > 0 else 0
        grid = np.arange(0.0, duration + m * dt + dt, dt)
        v0 = np.interp(grid, tt, v)  # the profile in time, then s₀ = ∫ v₀ (consistent)
        s0 = np.concatenate([[0.0], np.cumsum(0.5 * (v0[1:] + v0[:-1]) * dt)])
        scale = self.length / max(float(s0[-1]), 1e-12)
        s0, v0 = s0 * scale, v0 * scale
        if m:
            # before t0: at rest (start_speed 0) or moving at it, s₀(t) = v₀ (t − t0)
            v_in = self.start_speed * scale
            pad_s = np.concatenate([v_in * dt * np.arange(-m, 0), s0])
            pad_v = np.concatenate([np.full(m, v_in), v0])
            cum = np.concatenate([[0.0], np.cumsum(0.5 * (pad_s[1:] + pad_s[:-1]) * dt)])
            tau = m * dt
            sr = (cum[m:] - cum[:-m]) / tau
            vr = (pad_s[m:] - pad_s[:-m]) / tau
            ar = (pad_v[m:] - pad_v[:-m]) / tau
        else:
            sr, vr = s0, v0
            ar = np.gradient(v0, dt)
        self.times, self.sr, self.vr, self.ar = grid, np.minimum(sr, self.length), vr, ar
        self._duration = float(grid[-1])

    def _geometry(self, corner: float, world: Any, clearance: float, ds: float
                  ) -> tuple[Array, Array, Array]:
        pts = self.points
        if len(pts) < 2:
            z = np.zeros((1, 2))
            return pts[:1].copy() if len(pts) else z, np.array([[1.0, 0.0]]), z
        legs = np.diff(pts, axis=0)
        lens = np.linalg.norm(legs, axis=1)
        units = legs / lens[:, None]
        pieces: list[tuple[Array, Array, Array]] = []
        cursor = pts[0]
        for k in range(1, len(pts) - 1):
            u1, u2, v = units[k - 1], units[k], pts[k]
            d = min(corner, 0.5 * lens[k - 1], 0.5 * lens[k])
            if float(u1 @ u2) > 1 - 1e-9:  # collinear: no blend
                continue
            while True:
                ctrl = np.array([v - d * u1, v - (2 * d / 3) * u1, v - (d / 3) * u1,
                                 v + (d / 3) * u2, v + (2 * d / 3) * u2, v + d * u2])
                n = max(8, int(np.ceil(3 * d / ds)))
                bp, bd, bdd = _bezier5(ctrl, np.linspace(0, 1, n))
                if world is None or d <= 0.01 or np.all(world.clearance(bp) >= clearance):
                    break
                d *= 0.5
            pieces.append(self._line(cursor, ctrl[0], ds))
            speed = np.linalg.norm(bd, axis=1)
            tan = bd / speed[:, None]
            normal = bdd - np.sum(bdd * tan, axis=1)[:, None] * tan
            pieces.append((bp, tan, normal / (speed**2)[:, None]))
            cursor = ctrl[-1]
        pieces.append(self._line(cursor, pts[-1], ds))
        p = np.vstack([q[0] for q in pieces])
        tan = np.vstack([q[1] for q in pieces])
        kap = np.vstack([q[2] for q in pieces])
        keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-12])
        return p[keep], tan[keep], kap[keep]

    def shifted(self, t0: float) -> SmoothPath:
        """The same path and time law, started at ``t0``."""
        import copy

        out = copy.copy(self)
        out.t0 = float(t0)
        return out

    @staticmethod
    def _line(a: Array, b: Array, ds: float) -> tuple[Array, Array, Array]:
        length = float(np.linalg.norm(b - a))
        n = max(2, int(np.ceil(length / ds)) + 1)
        s = np.linspace(0.0, 1.0, n)[:, None]
        u = (b - a) / length if length > 1e-12 else np.array([1.0, 0.0])
        return a + s * (b - a), np.tile(u, (n, 1)), np.zeros((n, 2))

    @property
    def t_end(self) -> float:
        """When the path is over (at rest at the last vertex)."""
        return self.t0 + self._duration

    def state(self, t: float) -> State:
        """``(p_ref, v_ref, a_ref)`` at ``t``."""
        tau = float(t) - self.t0
        if tau <= 0.0:
            if self.start_speed == 0.0:
                return self.points[0].copy(), np.zeros(2), np.zeros(2)
            s = self.sr[0] + self.vr[0] * tau  # on the lead-in, at the start speed
            return self.points[0] + s * self.tan[0], self.vr[0] * self.tan[0], np.zeros(2)
        if tau >= self._duration:
            return self.points[-1].copy(), np.zeros(2), np.zeros(2)
        s = float(np.interp(tau, self.times, self.sr))
        ds = float(np.interp(tau, self.times, self.vr))
        dds = float(np.interp(tau, self.times, self.ar))
        p = np.array([np.interp(s, self.s, self.p[:, 0]), np.interp(s, self.s, self.p[:, 1])])
        if s < 0.0:  # the lead-in of a path started in motion
            p = p + s * self.tan[0]
        u = np.array([np.interp(s, self.s, self.tan[:, 0]), np.interp(s, self.s, self.tan[:, 1])])
        k = np.array([np.interp(s, self.s, self.kap[:, 0]), np.interp(s, self.s, self.kap[:, 1])])
        return p, ds * u, dds * u + ds * ds * k

    def sample(self, times: Array) -> Array:
        """``p_ref`` at each of ``times`` (K×2)."""
        tau = np.asarray(times, dtype=float) - self.t0
        s = np.interp(tau, self.times, self.sr, right=self.length)
        s = np.where(tau < 0.0, self.sr[0] + self.vr[0] * np.minimum(tau, 0.0), s)
        lead = np.minimum(s, 0.0)[:, None] * self.tan[0]  # zero unless started in motion
        return np.column_stack([np.interp(s, self.s, self.p[:, 0]),
                                np.interp(s, self.s, self.p[:, 1])]) + lead
