"""Test oracle: the readable NumPy reference of the disc and wall barrier rows (and the
tilt barrier), kept to check the compiled kernels of :mod:`quadcbf.kernels.barriers`.

Control barrier functions of relative degree two and their linear QP constraints.

Every barrier here is imposed as the high-order condition (paper eqs. 6, 12, 19, with the
typo ``ḣ + βḣ`` read as ``ḧ + βḣ``)

    ḧ + β ḣ + α h >= 0,

which is linear in the vehicle's acceleration ``a = (ÿ, z̈)`` for the position barriers and
in the roll acceleration for the tilt barrier. Position barriers are returned as rows
``G a >= c`` so that either layer can substitute its own decision variables for ``a``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.world import Arena
from quadcbf.world import ObstacleSnapshot

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BarrierRows:
    """Barriers ``h``, ``ḣ`` and the rows ``G a >= c`` of ``ḧ + βḣ + αh >= 0``.

    ``G`` is M×2, ``c``, ``h``, ``hdot`` are (M,); ``kind`` tells obstacle (0) from wall (1)
    rows and ``index`` the obstacle or wall number.
    """

    G: Array
    c: Array
    h: Array
    hdot: Array
    kind: NDArray[np.int64]
    index: NDArray[np.int64]

    @property
    def count(self) -> int:
        """Number of rows."""
        return int(self.c.shape[0])


OBSTACLE, WALL = 0, 1


def obstacle_barriers(
    p: Array,
    v: Array,
    obstacles: ObstacleSnapshot,
    inflation: float,
    alpha: float,
    beta: float,
    time_varying: bool = True,
) -> BarrierRows:
    """Time-varying obstacle barriers (paper eqs. 16-17, 19), vectorised over obstacles.

    With ``d = p - o(t)``, ``w = v - ȯ(t)`` and ``R = r_obstacle + inflation``:

        h = |d|² - R²,   ḣ = 2dᵀw,   ḧ = 2|w|² + 2dᵀ(a - ö),

    so ``ḧ + βḣ + αh >= 0`` is ``(2d)ᵀa >= 2dᵀö - 2|w|² - βḣ - αh``. The time-invariant
    baseline (``time_varying=False``) treats each obstacle as fixed where it is now
    (``ȯ = ö = 0``).
    """
    d = p[None, :] - obstacles.position
    if time_varying:
        w = v[None, :] - obstacles.velocity
        acc = obstacles.acceleration
    else:
        w = np.broadcast_to(v, d.shape)
        acc = np.zeros_like(d)
    R = obstacles.radius + inflation
    h = np.einsum("ij,ij->i", d, d) - R * R
    hdot = 2.0 * np.einsum("ij,ij->i", d, w)
    c = 2.0 * np.einsum("ij,ij->i", d, acc) - 2.0 * np.einsum("ij,ij->i", w, w)
    c = c - beta * hdot - alpha * h
    n = obstacles.count
    return BarrierRows(
        G=2.0 * d,
        c=c,
        h=h,
        hdot=hdot,
        kind=np.full(n, OBSTACLE, dtype=np.int64),
        index=np.arange(n, dtype=np.int64),
    )


def wall_barriers(
    p: Array, v: Array, arena: Arena, inflation: float, alpha: float, beta: float
) -> BarrierRows:
    """Arena sides as half-plane barriers ``h = nᵀp - d - r`` (inward normal ``n``).

    ``ḣ = nᵀv``, ``ḧ = nᵀa``: the row is ``nᵀa >= -βnᵀv - αh``.
    """
    normals, offsets = arena.half_planes()
    h = normals @ p - offsets - inflation
    hdot = normals @ v
    c = -beta * hdot - alpha * h
    return BarrierRows(
        G=normals.copy(),
        c=c,
        h=h,
        hdot=hdot,
        kind=np.full(4, WALL, dtype=np.int64),
        index=np.arange(4, dtype=np.int64),
    )


def stack_barriers(*rows: BarrierRows) -> BarrierRows:
    """All rows of several barrier sets, in order."""
    if not rows:
        z = np.zeros(0)
        zi = np.zeros(0, dtype=np.int64)
        return BarrierRows(np.zeros((0, 2)), z, z, z, zi, zi)
    return BarrierRows(
        G=np.vstack([r.G for r in rows]),
        c=np.concatenate([r.c for r in rows]),
        h=np.concatenate([r.h for r in rows]),
        hdot=np.concatenate([r.hdot for r in rows]),
        kind=np.concatenate([r.kind for r in rows]),
        index=np.concatenate([r.index for r in rows]),
    )


@dataclass(frozen=True)
class TiltBarrier:
    """``h = φ_max² - φ²`` and its row ``g φ̈ >= c`` of ``ḧ + βḣ + αh >= 0``."""

    h: float
    hdot: float
    g: float
    c: float


def tilt_barrier(
    phi: float, omega: float, max_tilt: float, alpha: float, beta: float
) -> TiltBarrier:
    """Tilt barrier ``h = φ_max² - φ²``: ``ḣ = -2φφ̇``, ``ḧ = -2φ̇² - 2φφ̈``.

    The condition is ``(-2φ) φ̈ >= 2φ̇² - βḣ - αh``.
    """
    h = max_tilt * max_tilt - phi * phi
    hdot = -2.0 * phi * omega
    return TiltBarrier(
        h=h, hdot=hdot, g=-2.0 * phi, c=2.0 * omega * omega - beta * hdot - alpha * h
    )
