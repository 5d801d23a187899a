"""The rectangular arena: walls at the sides, the ground below, a ceiling above."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Arena:
    """The box ``y_min <= y <= y_max``, ``z_min <= z <= z_max`` (paper: 10 m × 10 m).

    Each side is a half-plane barrier ``h = nᵀp - d`` with inward normal ``n``.
    """

    y_min: float = 0.0
    y_max: float = 10.0
    z_min: float = 0.0
    z_max: float = 10.0

    def half_planes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Inward normals ``N`` (4×2) and offsets ``d`` so that inside is ``N p >= d``."""
        normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        offsets = np.array([self.y_min, -self.y_max, self.z_min, -self.z_max])
        return normals, offsets

    def wall_distances(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distances of ``p`` to the four sides (left, right, ground, ceiling)."""
        normals, offsets = self.half_planes()
        return np.asarray(normals @ np.asarray(p, dtype=float) - offsets)

    def contains(self, p: NDArray[np.float64], radius: float = 0.0) -> bool:
        """Whether a disc of ``radius`` at ``p`` lies inside the arena."""
        return bool(np.all(self.wall_distances(p) >= radius))
