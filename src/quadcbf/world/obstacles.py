"""Circular obstacles (paper §II-A) and the field of them, sampled as arrays."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.world.motion import Motion, Static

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
    """The obstacles of a scenario; ``at(t)`` samples them all at once."""

    def __init__(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = list(obstacles)
        self.radius = np.array([o.radius for o in self.obstacles], dtype=float)
        self._static = all(o.is_static for o in self.obstacles)
        self._cache: ObstacleSnapshot | None = None

    def __len__(self) -> int:
        return len(self.obstacles)

    def at(self, t: float) -> ObstacleSnapshot:
        """The true obstacle state at time ``t``."""
        if self._static and self._cache is not None:
            return self._cache
        n = len(self.obstacles)
        pos = np.empty((n, 2))
        vel = np.empty((n, 2))
        acc = np.empty((n, 2))
        for i, ob in enumerate(self.obstacles):
            pos[i], vel[i], acc[i] = ob.motion.state(t)
        snap = ObstacleSnapshot(pos, vel, acc, self.radius)
        if self._static:
            self._cache = snap
        return snap
