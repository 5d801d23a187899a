"""Obstacles (paper §II-A: discs; and rotated ellipses) and the field of them, sampled as
the obstacle table the kernels read (:class:`~quadcbf.kernels.layout.Obstacle` columns)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import Obstacle as Column
from quadcbf.kernels.layout import Shape
from quadcbf.kernels.motion import obstacle_states
from quadcbf.world.motion import BuiltinMotion
from quadcbf.world.motion import Motion
from quadcbf.world.motion import Static
from quadcbf.world.motion import pack_motions

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Disc:
    """A disc of ``radius`` (m) around the centre."""

    radius: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise QuadcbfError(f"radius: must be finite and positive, got {self.radius}")

    @property
    def bound(self) -> float:
        """Radius of the smallest centred disc that holds the shape."""
        return self.radius


@dataclass(frozen=True)
class Ellipse:
    """An ellipse of semi-axes ``semi_axes = (a, b)`` (m) along its own axes, turned by
    ``angle`` (rad, counter-clockwise from the world's ``y`` axis) around the centre."""

    semi_axes: tuple[float, float]
    angle: float = 0.0

    def __post_init__(self) -> None:
        a, b = self.semi_axes
        if not all(math.isfinite(v) and v > 0 for v in (a, b)):
            raise QuadcbfError(f"semi_axes: must be finite and positive, got {self.semi_axes}")
        if not math.isfinite(self.angle):
            raise QuadcbfError(f"angle: must be finite, got {self.angle}")

    @property
    def bound(self) -> float:
        """Radius of the smallest centred disc that holds the shape."""
        return max(self.semi_axes)


ShapeSpec = Disc | Ellipse


def shape_columns(shape: ShapeSpec) -> tuple[float, float, float, float, float]:
    """``(SHAPE, SIZE_A, SIZE_B, ANGLE, BOUND)`` of a shape's table row."""
    if isinstance(shape, Ellipse):
        return (
            float(Shape.ELLIPSE),
            shape.semi_axes[0],
            shape.semi_axes[1],
            shape.angle,
            shape.bound,
        )
    return float(Shape.DISC), shape.radius, shape.radius, 0.0, shape.radius


@dataclass(frozen=True)
class Obstacle:
    """A shape (a :class:`Disc`, or a disc's radius, or an :class:`Ellipse`) whose centre
    follows ``motion``."""

    shape: ShapeSpec | float
    motion: Motion
    name: str = ""

    @property
    def geometry(self) -> ShapeSpec:
        """The shape (a bare radius read as a disc)."""
        return self.shape if isinstance(self.shape, Disc | Ellipse) else Disc(float(self.shape))

    @property
    def radius(self) -> float:
        """Radius of the smallest centred disc that holds the shape."""
        return self.geometry.bound

    @property
    def is_static(self) -> bool:
        """Whether the centre never moves."""
        return isinstance(self.motion, Static)


class ObstacleSnapshot:
    """All obstacles at one instant: centres ``o``, ``ȯ``, ``ö`` (N×2) and their shapes.

    This is what a controller receives; it may come from a simulator, a motion-capture
    system or a predictor. Discs give ``radius`` (N,); ellipses give ``semi_axes`` (N×2)
    and ``angle`` (N,) (rad), with ``radius`` left out or the bounding radius. Every input
    is checked: shapes, finiteness, positive sizes.
    """

    __slots__ = ("table",)

    def __init__(
        self,
        position: Array,
        velocity: Array,
        acceleration: Array,
        radius: Array | None = None,
        semi_axes: Array | None = None,
        angle: Array | None = None,
    ) -> None:
        pos = np.asarray(position, dtype=float)
        n = pos.shape[0] if pos.ndim == 2 else -1
        table = np.zeros((max(n, 0), OBSTACLE_COLUMNS))
        for name, value, col in (
            ("position", pos, Column.CENTRE_Y),
            ("velocity", velocity, Column.VELOCITY_Y),
            ("acceleration", acceleration, Column.ACCEL_Y),
        ):
            arr = np.asarray(value, dtype=float)
            if arr.ndim != 2 or arr.shape != (n, 2):
                raise QuadcbfError(f"obstacles.{name}: expected shape (N, 2), got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise QuadcbfError(f"obstacles.{name}: must be finite")
            table[:, col : col + 2] = arr
        if semi_axes is None:
            if radius is None:
                raise QuadcbfError("obstacles.radius: give the radii (or semi_axes)")
            r = _sizes("radius", radius, (n,))
            table[:, Column.SHAPE] = Shape.DISC
            table[:, Column.SIZE_A] = r
            table[:, Column.SIZE_B] = r
            table[:, Column.BOUND] = r
        else:
            ab = _sizes("semi_axes", semi_axes, (n, 2))
            turn = np.zeros(n) if angle is None else np.asarray(angle, dtype=float)
            if turn.shape != (n,) or not np.all(np.isfinite(turn)):
                raise QuadcbfError(f"obstacles.angle: expected {n} finite angles")
            table[:, Column.SHAPE] = Shape.ELLIPSE
            table[:, Column.SIZE_A] = ab[:, 0]
            table[:, Column.SIZE_B] = ab[:, 1]
            table[:, Column.ANGLE] = turn
            table[:, Column.BOUND] = ab.max(axis=1)
        self.table = table

    @classmethod
    def from_table(cls, table: Array) -> ObstacleSnapshot:
        """A snapshot over a ready obstacle table (no checks: for callers that built it)."""
        snap = cls.__new__(cls)
        snap.table = table
        return snap

    @property
    def count(self) -> int:
        """Number of obstacles."""
        return int(self.table.shape[0])

    @property
    def position(self) -> Array:
        """Centres ``o`` (N×2)."""
        return self.table[:, Column.CENTRE_Y : Column.CENTRE_Y + 2]

    @property
    def velocity(self) -> Array:
        """``ȯ`` (N×2)."""
        return self.table[:, Column.VELOCITY_Y : Column.VELOCITY_Y + 2]

    @property
    def acceleration(self) -> Array:
        """``ö`` (N×2)."""
        return self.table[:, Column.ACCEL_Y : Column.ACCEL_Y + 2]

    @property
    def radius(self) -> Array:
        """Radius of each disc; the bounding radius of each ellipse (N,)."""
        return self.table[:, Column.BOUND]

    @staticmethod
    def empty() -> ObstacleSnapshot:
        """A snapshot with no obstacles."""
        return ObstacleSnapshot.from_table(np.zeros((0, OBSTACLE_COLUMNS)))


def _sizes(name: str, value: Array, shape: tuple[int, ...]) -> Array:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise QuadcbfError(f"obstacles.{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise QuadcbfError(f"obstacles.{name}: must be finite and positive")
    return arr


class ObstacleField:
    """The obstacles of a scenario; ``at(t)`` samples them all at once.

    Built-in motions are evaluated together by the compiled motion laws; any other motion
    model is asked one by one.
    """

    def __init__(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = list(obstacles)
        n = len(self.obstacles)
        self.base = np.zeros((n, OBSTACLE_COLUMNS))
        for j, ob in enumerate(self.obstacles):
            self.base[j, Column.SHAPE :] = shape_columns(ob.geometry)
        self.builtin = [
            j for j, ob in enumerate(self.obstacles) if isinstance(ob.motion, BuiltinMotion)
        ]
        builtin = set(self.builtin)  # once: a set per obstacle made this O(N²)
        self.custom = [j for j in range(n) if j not in builtin]
        motions = [self.obstacles[j].motion for j in self.builtin]
        self.law, self.parameters, self.wp_pts, self.wp_len, self.wp_cum = pack_motions(
            [m for m in motions if isinstance(m, BuiltinMotion)]
        )
        self._static = all(ob.is_static for ob in self.obstacles)
        self._cache: ObstacleSnapshot | None = None
        self._rows = np.array(self.builtin, dtype=np.int64)

    @property
    def radius(self) -> Array:
        """Bounding radius of each obstacle (N,)."""
        return self.base[:, Column.BOUND].copy()

    @property
    def all_builtin(self) -> bool:
        """Whether the compiled motion laws move every obstacle."""
        return not self.custom

    def __len__(self) -> int:
        return len(self.obstacles)

    def at(self, t: float) -> ObstacleSnapshot:
        """The true obstacle state at time ``t``."""
        if self._static and self._cache is not None:
            return self._cache
        table = self.base.copy()
        if self.all_builtin:
            obstacle_states(
                t, self.law, self.parameters, self.wp_pts, self.wp_len, self.wp_cum, table
            )
        else:
            part = table[self._rows]
            obstacle_states(
                t, self.law, self.parameters, self.wp_pts, self.wp_len, self.wp_cum, part
            )
            table[self._rows] = part
            for j in self.custom:
                o, v, a = self.obstacles[j].motion.state(t)
                table[j, Column.CENTRE_Y : Column.CENTRE_Y + 2] = o
                table[j, Column.VELOCITY_Y : Column.VELOCITY_Y + 2] = v
                table[j, Column.ACCEL_Y : Column.ACCEL_Y + 2] = a
        snap = ObstacleSnapshot.from_table(table)
        if self._static:
            self._cache = snap
        return snap
