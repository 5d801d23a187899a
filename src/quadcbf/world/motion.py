"""Motion models of obstacle centres: each gives ``o(t), ȯ(t), ö(t)``.

A motion is anything with ``state(t) -> (o, ȯ, ö)``; the built-in ones (the paper's constant
velocity, eq. 16, and a few that keep an obstacle inside the arena) are parameter rows of
the compiled motion laws of :mod:`quadcbf.kernels.motion`, which both engines evaluate:
their ``state`` calls the same kernel.
"""

from __future__ import annotations

from typing import Protocol
from typing import runtime_checkable

import numpy as np
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.errors import finite_array
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import MotionKind
from quadcbf.kernels.motion import MPAR_WIDTH
from quadcbf.kernels.motion import obstacle_states

Vector = NDArray[np.float64]
MotionState = tuple[Vector, Vector, Vector]


@runtime_checkable
class Motion(Protocol):
    """An obstacle centre's path: position, velocity and acceleration at time ``t``."""

    def state(self, t: float) -> MotionState:
        """``(o(t), ȯ(t), ö(t))``, each a 2-vector ``(y, z)``."""
        ...


class BuiltinMotion:
    """A motion law of the kernels: a law code and its parameter row."""

    law: MotionKind
    points: Vector  # waypoints only: the (closed, if looping) polyline

    def __init__(self) -> None:
        self.parameters = np.zeros(MPAR_WIDTH)
        self.points = np.zeros((1, 2))
        self.lengths = np.zeros(1)
        self.cumulative = np.zeros(1)

    def state(self, t: float) -> MotionState:
        table = np.zeros((1, OBSTACLE_COLUMNS))
        kind = np.array([int(self.law)], dtype=np.int64)
        obstacle_states(
            float(t),
            kind,
            self.parameters[None, :],
            self.points,
            np.append(self.lengths, 0.0),
            self.cumulative,
            table,
        )
        row = table[0]
        return row[0:2].copy(), row[2:4].copy(), row[4:6].copy()


class Static(BuiltinMotion):
    """``o(t) = o0``."""

    law = MotionKind.STATIC

    def __init__(self, position: Vector) -> None:
        super().__init__()
        self.position = finite_array("position", position, (2,))
        self.parameters[:2] = self.position


class ConstantVelocity(BuiltinMotion):
    """``o(t) = o0 + v (t - t0)`` (paper eq. 16, with an optional start time ``t0``)."""

    law = MotionKind.CONSTANT_VELOCITY

    def __init__(self, position: Vector, velocity: Vector, t0: float = 0.0) -> None:
        super().__init__()
        self.position = finite_array("position", position, (2,))
        self.velocity = finite_array("velocity", velocity, (2,))
        self.t0 = float(finite_array("t0", np.array(t0), ()))
        self.parameters[:5] = (*self.position, *self.velocity, self.t0)


class Sinusoid(BuiltinMotion):
    """``o(t) = c + A ⊙ sin(ω t + ψ)`` per axis: a periodic sweep that stays in the arena;
    ``ȯ = A ⊙ ω cos(ω t + ψ)``, ``ö = -A ⊙ ω² sin(ω t + ψ)``."""

    law = MotionKind.SINUSOID

    def __init__(
        self, center: Vector, amplitude: Vector, omega: Vector, phase: Vector | None = None
    ) -> None:
        super().__init__()
        self.center = finite_array("center", center, (2,))
        self.amplitude = finite_array("amplitude", amplitude, (2,))
        self.omega = finite_array("omega", omega, (2,))
        self.phase = np.zeros(2) if phase is None else finite_array("phase", phase, (2,))
        self.parameters[:8] = (*self.center, *self.amplitude, *self.omega, *self.phase)


class Waypoints(BuiltinMotion):
    """Piecewise-linear motion through ``points`` at constant ``speed``.

    With ``loop`` it returns to the first point and repeats; otherwise it stops at the
    last one. ``ö`` is zero within a segment: the corners are instantaneous turns, a jump of
    ``ȯ`` that no barrier can anticipate. For smooth patrols use :class:`Sinusoid`.
    """

    law = MotionKind.WAYPOINTS

    def __init__(self, points: Vector, speed: float, loop: bool = True) -> None:
        super().__init__()
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise QuadcbfError(
                f"points: expected at least 2 points of shape (k, 2), got {pts.shape}"
            )
        if not np.all(np.isfinite(pts)):
            raise QuadcbfError("points: must be finite")
        if not (np.isfinite(speed) and speed >= 0):
            raise QuadcbfError(f"speed: must be finite and non-negative, got {speed}")
        if loop:
            pts = np.vstack([pts, pts[:1]])
        self.points = np.ascontiguousarray(pts)
        self.speed = float(speed)
        self.loop = loop
        self.lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        self.cumulative = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.total = float(self.cumulative[-1])
        self.parameters[:5] = (self.speed, self.total, 1.0 if loop else 0.0, 0.0, len(self.lengths))


def pack_motions(
    motions: list[BuiltinMotion],
) -> tuple[NDArray[np.int64], Vector, Vector, Vector, Vector]:
    """``(law, parameters, wp_pts, wp_len, wp_cum)`` of built-in motions, the arrays of
    :func:`quadcbf.kernels.motion.obstacle_states` (the waypoint polylines concatenated)."""
    n = len(motions)
    law = np.zeros(n, dtype=np.int64)
    parameters = np.zeros((n, MPAR_WIDTH))
    points: list[Vector] = [np.zeros((0, 2))]
    lengths: list[Vector] = [np.zeros(0)]
    cumulative: list[Vector] = [np.zeros(0)]
    offset = 0
    for j, motion in enumerate(motions):
        law[j] = int(motion.law)
        parameters[j] = motion.parameters
        if isinstance(motion, Waypoints):
            parameters[j, 3] = offset
            points.append(motion.points)
            lengths.append(np.append(motion.lengths, 0.0))
            cumulative.append(motion.cumulative)
            offset += len(motion.lengths) + 1
    wp_pts = np.vstack(points) if offset else np.zeros((1, 2))
    wp_len = np.concatenate(lengths) if offset else np.zeros(1)
    wp_cum = np.concatenate(cumulative) if offset else np.zeros(1)
    return law, parameters, np.ascontiguousarray(wp_pts), wp_len, wp_cum
