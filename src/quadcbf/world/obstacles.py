"""Circular obstacles (paper §II-A) and the field of them, sampled as arrays."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.world.motion import ConstantVelocity, Motion, Sinusoid, Static

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Obstacle:
    """A disc of ``radius`` whose centre follows ``motion``."""

    radius: float
    motion: Motion
    name: str = ""

    @property
    def is_static(self) -> bool:
        """Whether the centre never moves."""
        return isinstance(self.motion, Static)


@dataclass(frozen=True)
class ObstacleSnapshot:
    """All obstacles at one instant: centres ``o``, ``ȯ``, ``ö`` (N×2) and radii (N,).

    This is what a controller receives; it may come from a simulator, a motion-capture
    system or a predictor.
    """

    position: Array
    velocity: Array
    acceleration: Array
    radius: Array

    @property
    def count(self) -> int:
        """Number of obstacles."""
        return int(self.radius.shape[0])

    @staticmethod
    def empty() -> ObstacleSnapshot:
        """A snapshot with no obstacles."""
        z = np.zeros((0, 2))
        return ObstacleSnapshot(z, z.copy(), z.copy(), np.zeros(0))


class ObstacleField:
    """The obstacles of a scenario; ``at(t)`` samples them all at once.

    Static, constant-velocity and sinusoidal motions are evaluated together as arrays; any
    other motion model is asked one by one.
    """

    def __init__(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = list(obstacles)
        self.radius = np.array([o.radius for o in self.obstacles], dtype=float)
        self._static = all(o.is_static for o in self.obstacles)
        self._cache: ObstacleSnapshot | None = None
        n = len(self.obstacles)
        motions = [o.motion for o in self.obstacles]
        self._fixed = np.zeros((n, 2))
        self._cv = np.array(
            [i for i, m in enumerate(motions) if isinstance(m, ConstantVelocity)], dtype=int
        )
        self._sin = np.array(
            [i for i, m in enumerate(motions) if isinstance(m, Sinusoid)], dtype=int
        )
        self._other = [
            i
            for i, m in enumerate(motions)
            if not isinstance(m, ConstantVelocity | Sinusoid | Static)
        ]
        for i, m in enumerate(motions):
            if isinstance(m, Static):
                self._fixed[i] = m.position
        cv = [motions[i] for i in self._cv]
        self._cv_p0 = np.array([m.position for m in cv]).reshape(-1, 2)
        self._cv_t0 = np.array([m.t0 for m in cv]).reshape(-1, 1)
        self._cv_v = np.array([m.velocity for m in cv]).reshape(-1, 2)
        sn = [motions[i] for i in self._sin]
        self._s_c = np.array([m.center for m in sn]).reshape(-1, 2)
        self._s_a = np.array([m.amplitude for m in sn]).reshape(-1, 2)
        self._s_w = np.array([m.omega for m in sn]).reshape(-1, 2)
        self._s_ph = np.array([m.phase for m in sn]).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.obstacles)

    def at(self, t: float) -> ObstacleSnapshot:
        """The true obstacle state at time ``t``."""
        if self._static and self._cache is not None:
            return self._cache
        pos = self._fixed.copy()
        vel = np.zeros_like(pos)
        acc = np.zeros_like(pos)
        if self._cv.size:
            pos[self._cv] = self._cv_p0 + self._cv_v * (t - self._cv_t0)
            vel[self._cv] = self._cv_v
        if self._sin.size:
            arg = self._s_w * t + self._s_ph
            sn, cs = np.sin(arg), np.cos(arg)
            pos[self._sin] = self._s_c + self._s_a * sn
            vel[self._sin] = self._s_a * self._s_w * cs
            acc[self._sin] = -self._s_a * self._s_w**2 * sn
        for i in self._other:
            pos[i], vel[i], acc[i] = self.obstacles[i].motion.state(t)
        snap = ObstacleSnapshot(pos, vel, acc, self.radius)
        if self._static:
            self._cache = snap
        return snap
