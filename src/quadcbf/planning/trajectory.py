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
