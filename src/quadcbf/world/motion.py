"""Motion models of obstacle centres: each gives ``o(t), ȯ(t), ö(t)``.

A motion is anything with ``state(t) -> (o, ȯ, ö)``; the ones here are the paper's constant
velocity (eq. 16) and a few that keep an obstacle inside the arena.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
MotionState = tuple[Vector, Vector, Vector]


@runtime_checkable
class Motion(Protocol):
    """An obstacle centre's path: position, velocity and acceleration at time ``t``."""

    def state(self, t: float) -> MotionState:
        """``(o(t), ȯ(t), ö(t))``, each a 2-vector ``(y, z)``."""
        ...


class Static:
    """``o(t) = o0``."""

    def __init__(self, position: Vector) -> None:
        self.position = np.asarray(position, dtype=float)

    def state(self, t: float) -> MotionState:
        z = np.zeros(2)
        return self.position.copy(), z, z.copy()


class ConstantVelocity:
    """``o(t) = o0 + v (t - t0)`` (paper eq. 16, with an optional start time ``t0``)."""

    def __init__(self, position: Vector, velocity: Vector, t0: float = 0.0) -> None:
        self.position = np.asarray(position, dtype=float)
        self.velocity = np.asarray(velocity, dtype=float)
        self.t0 = float(t0)

    def state(self, t: float) -> MotionState:
        return (
            self.position + self.velocity * (t - self.t0),
            self.velocity.copy(),
            np.zeros(2),
        )


class Sinusoid:
    """``o(t) = c + A ⊙ sin(ω t + ψ)`` per axis: a periodic sweep that stays in the arena.

    ``ȯ = A ⊙ ω cos(ω t + ψ)``, ``ö = -A ⊙ ω² sin(ω t + ψ)``.
    """

    def __init__(
        self, center: Vector, amplitude: Vector, omega: Vector, phase: Vector | None = None
    ) -> None:
        self.center = np.asarray(center, dtype=float)
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.omega = np.asarray(omega, dtype=float)
        self.phase = np.zeros(2) if phase is None else np.asarray(phase, dtype=float)

    def state(self, t: float) -> MotionState:
        arg = self.omega * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        return (
            self.center + self.amplitude * s,
            self.amplitude * self.omega * c,
            -self.amplitude * self.omega**2 * s,
        )


class Waypoints:
    """Piecewise-linear motion through ``points`` at constant ``speed``.

    With ``loop`` it returns to the first point and repeats; otherwise it stops at the
    last one. ``ö`` is zero within a segment: the corners are instantaneous turns, a jump of
    ``ȯ`` that no barrier can anticipate (``ḣ`` jumps, and the high-order CBF's guarantee
    holds only from a state inside its set). For smooth patrols use :class:`Sinusoid`.
    """

    def __init__(self, points: Vector, speed: float, loop: bool = True) -> None:
        pts = np.asarray(points, dtype=float)
        if loop:
            pts = np.vstack([pts, pts[:1]])
        self.points = pts
        self.speed = float(speed)
        self.loop = loop
        seg = np.diff(pts, axis=0)
        self.lengths = np.linalg.norm(seg, axis=1)
        self.cumulative = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.total = float(self.cumulative[-1])

    def state(self, t: float) -> MotionState:
        if self.total == 0.0 or self.speed == 0.0:
            return self.points[0].copy(), np.zeros(2), np.zeros(2)
        s = self.speed * t
        if self.loop:
            s = math.fmod(s, self.total)
            if s < 0:
                s += self.total
        elif s >= self.total:
            return self.points[-1].copy(), np.zeros(2), np.zeros(2)
        k = int(np.searchsorted(self.cumulative, s, side="right") - 1)
        k = min(max(k, 0), len(self.lengths) - 1)
        while self.lengths[k] == 0.0 and k + 1 < len(self.lengths):
            k += 1
        direction = (self.points[k + 1] - self.points[k]) / self.lengths[k]
        pos = self.points[k] + direction * (s - self.cumulative[k])
        return pos, direction * self.speed, np.zeros(2)
