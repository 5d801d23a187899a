"""A 2-D lidar (issue 13): beams over a field of view, cast against the true scene, returned
as points, each point a small static disc obstacle for the controller.

``Lidar(fov, beams, max_range, rate, noise, point_radius, seed)``; :meth:`Lidar.scan` casts
``beams`` rays from the sensor at ``(y, z)`` looking along ``heading`` (rad, from +y towards
+z) over ``fov`` rad against the discs and ellipses of an obstacle table
(:class:`~quadcbf.world.obstacles.ObstacleSnapshot` ``.table``) and the arena's sides, keeps
the hits nearer than ``max_range``, adds seeded Gaussian range noise (std ``noise`` m) and
returns the hit points; :meth:`Lidar.snapshot` makes them discs of ``point_radius`` (static:
a scan is a new set of obstacles). :meth:`Lidar.due` says whether a scan is due at time
``t`` at ``rate`` Hz. Exact ray-shape intersections (a quadratic per beam and shape, in the
ellipse's frame for an ellipse), vectorised over beams × obstacles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Shape
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]


def ray_ranges(
    origin: tuple[float, float], directions: Array, table: Array,
    arena: tuple[float, float, float, float] | None = None,
) -> Array:
    """The distance along each unit ray ``directions[k]`` from ``origin`` to the first
    surface it meets (``inf`` if none): obstacles of ``table`` and, if given, the arena's
    sides ``(y_min, y_max, z_min, z_max)`` seen from inside."""
    oy, oz = origin
    dy, dz = directions[:, 0][:, None], directions[:, 1][:, None]
    best = np.full(directions.shape[0], np.inf)
    if table.shape[0]:
        cy = table[:, Obstacle.CENTRE_Y][None, :]
        cz = table[:, Obstacle.CENTRE_Z][None, :]
        ellipse = table[:, Obstacle.SHAPE] == Shape.ELLIPSE.value
        a = table[:, Obstacle.SIZE_A]
        b = np.where(ellipse, table[:, Obstacle.SIZE_B], a)
        angle = np.where(ellipse, table[:, Obstacle.ANGLE], 0.0)
        cos, sin = np.cos(angle)[None, :], np.sin(angle)[None, :]
        # origin and direction in each shape's frame, scaled so that the shape is a unit disc
        py, pz = oy - cy, oz - cz
        ly = (cos * py + sin * pz) / a[None, :]
        lz = (-sin * py + cos * pz) / b[None, :]
        uy = (cos * dy + sin * dz) / a[None, :]
        uz = (-sin * dy + cos * dz) / b[None, :]
        qa = uy * uy + uz * uz
        qb = 2.0 * (ly * uy + lz * uz)
        qc = ly * ly + lz * lz - 1.0
        disc = qb * qb - 4.0 * qa * qc
        root = np.sqrt(np.maximum(disc, 0.0))
        near = (-qb - root) / (2.0 * qa)
        far = (-qb + root) / (2.0 * qa)
        s = np.where(near >= 0.0, near, np.where(far >= 0.0, 0.0, np.inf))  # inside: 0
        s = np.where(disc >= 0.0, s, np.inf)
        best = np.minimum(best, s.min(axis=1))
    if arena is not None:
        y_min, y_max, z_min, z_max = arena
        d0, d1 = directions[:, 0], directions[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            for num, den in ((y_min - oy, d0), (y_max - oy, d0), (z_min - oz, d1),
                             (z_max - oz, d1)):
                s = np.where(den != 0.0, num / den, np.inf)
                best = np.minimum(best, np.where(s >= 0.0, s, np.inf))
    return best


@dataclass
class Lidar:
    """A seeded 2-D lidar (see the module docstring)."""

    fov: float = 2.0 * math.pi
    beams: int = 360
    max_range: float = 8.0
    rate: float = 20.0
    noise: float = 0.0
    point_radius: float = 0.05
    seed: int | tuple[int, ...] = 0
    rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (0.0 < self.fov <= 2.0 * math.pi and self.beams >= 1 and self.max_range > 0
                and self.rate > 0 and self.noise >= 0 and self.point_radius > 0):
            raise ValueError("lidar: fov in (0, 2π], beams >= 1, range, rate, radius > 0, "
                             "noise >= 0")
        self.rng = np.random.default_rng(self.seed)

    def directions(self, heading: float = 0.0) -> Array:
        """The beams' unit directions, evenly over the field of view (a full circle: no
        beam twice)."""
        full = self.fov >= 2.0 * math.pi - 1e-12
        span = np.linspace(-self.fov / 2, self.fov / 2, self.beams, endpoint=not full)
        angles = heading + span
        return np.column_stack([np.cos(angles), np.sin(angles)])

    def due(self, t: float, last: float | None) -> bool:
        """Whether a scan is due at ``t`` when the last was at ``last``."""
        return last is None or t - last >= 1.0 / self.rate - 1e-9

    def scan(
        self, origin: tuple[float, float], table: Array, heading: float = 0.0,
        arena: tuple[float, float, float, float] | None = None,
    ) -> Array:
        """The hit points ``(K, 2)`` of one scan (range noise drawn from the seeded rng).
        Only the obstacles whose bounding disc reaches within ``max_range`` are cast
        against (the others cannot be hit in range: the same points)."""
        directions = self.directions(heading)
        reach = np.hypot(table[:, Obstacle.CENTRE_Y] - origin[0],
                         table[:, Obstacle.CENTRE_Z] - origin[1]) - table[:, Obstacle.BOUND]
        ranges = ray_ranges(origin, directions, table[reach <= self.max_range], arena)
        hit = ranges <= self.max_range
        noisy = ranges[hit] + (self.rng.normal(0.0, self.noise, int(hit.sum()))
                               if self.noise > 0 else 0.0)
        noisy = np.maximum(noisy, 0.0)
        return np.asarray(origin)[None, :] + noisy[:, None] * directions[hit]

    def snapshot(self, points: Array) -> ObstacleSnapshot:
        """The points as static discs of ``point_radius``."""
        n = points.shape[0]
        return ObstacleSnapshot(points.reshape(n, 2), np.zeros((n, 2)), np.zeros((n, 2)),
                                radius=np.full(n, self.point_radius))
