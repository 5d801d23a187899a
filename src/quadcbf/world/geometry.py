"""The true geometry of a flight: gaps between the vehicle's disc and the obstacles' shapes
(the kernel the simulators' collision check uses, :func:`quadcbf.kernels.barriers.shape_gap`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.barriers import shape_gaps
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import Obstacle as Column
from quadcbf.world.obstacles import Disc
from quadcbf.world.obstacles import Ellipse
from quadcbf.world.obstacles import shape_columns

Array = NDArray[np.float64]


def shape_rows(shapes: Sequence[Disc | Ellipse]) -> Array:
    """Obstacle-table rows holding only the shapes (centres at the origin)."""
    rows = np.zeros((len(shapes), OBSTACLE_COLUMNS))
    for j, shape in enumerate(shapes):
        rows[j, Column.SHAPE :] = shape_columns(shape)
    return rows


def gaps(
    shapes: Sequence[Disc | Ellipse],
    centre_y: Array,
    centre_z: Array,
    y: Array,
    z: Array,
    radius: float,
) -> Array:
    """``T × N`` gaps between a disc of ``radius`` at ``(y[k], z[k])`` and obstacle ``j``
    centred at ``(centre_y[k, j], centre_z[k, j])``; negative where they overlap."""
    y = np.ascontiguousarray(y, dtype=float)
    z = np.ascontiguousarray(z, dtype=float)
    out = np.zeros((y.shape[0], len(shapes)))
    if len(shapes):
        shape_gaps(
            y,
            z,
            np.ascontiguousarray(centre_y, dtype=float),
            np.ascontiguousarray(centre_z, dtype=float),
            shape_rows(shapes),
            float(radius),
            out,
        )
    return out


def point_gaps(
    shapes: Sequence[Disc | Ellipse],
    centres: Sequence[tuple[float, float]],
    point: tuple[float, float],
) -> Array:
    """The distance from ``point`` to each of ``shapes`` centred at its entry of
    ``centres`` (negative inside), in one pass."""
    return gaps(
        shapes,
        np.array([[c[0] for c in centres]], dtype=float).reshape(1, len(centres)),
        np.array([[c[1] for c in centres]], dtype=float).reshape(1, len(centres)),
        np.array([point[0]], dtype=float),
        np.array([point[1]], dtype=float),
        0.0,
    )[0]


def shape_gap(
    shape: Disc | Ellipse, centre: tuple[float, float], point: tuple[float, float]
) -> float:
    """The distance from ``point`` to the shape centred at ``centre`` (negative inside)."""
    return float(point_gaps([shape], [centre], point)[0])
