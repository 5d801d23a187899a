"""Static maps from an occupancy image (issue 13): a PNG whose dark pixels are occupied,
``resolution`` m per pixel, pixel ``(row, col)`` centred at
``origin + ((col + ½) res, (rows - 1 - row + ½) res)`` (the image's top is up, +z).

:func:`occupied_points` returns the centres of the occupied pixels (only the boundary ones,
those with a free 4-neighbour, by default: the inside of a wall cannot be reached without
crossing its boundary); :func:`snapshot` makes them static discs of radius
``res / √2`` (each covers its pixel); :func:`write_png` writes a boolean grid as such a PNG.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]


def read_grid(path: str | Path, threshold: int = 128) -> NDArray[np.bool_]:
    """The occupancy grid of a PNG (grey value below ``threshold``: occupied)."""
    from PIL import Image

    with Image.open(path) as image:
        grey = np.asarray(image.convert("L"), dtype=np.int64)
    return grey < threshold


def write_png(grid: NDArray[np.bool_], path: str | Path) -> None:
    """Write ``grid`` (True: occupied) as a black-on-white PNG."""
    from PIL import Image

    Image.fromarray(np.where(grid, 0, 255).astype(np.uint8), mode="L").save(path)


def occupied_points(
    grid: NDArray[np.bool_], resolution: float, origin: tuple[float, float] = (0.0, 0.0),
    boundary_only: bool = True,
) -> Array:
    """Centres ``(K, 2)`` of the occupied pixels (row-major order)."""
    if resolution <= 0:
        raise ValueError("occupancy: resolution must be positive")
    occ = np.asarray(grid, dtype=bool)
    if boundary_only:
        padded = np.pad(occ, 1, constant_values=False)
        inner = (padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:])
        occ = occ & ~inner
    rows, cols = np.nonzero(occ)
    n_rows = grid.shape[0]
    y = origin[0] + (cols + 0.5) * resolution
    z = origin[1] + (n_rows - 1 - rows + 0.5) * resolution
    return np.column_stack([y, z]).astype(float)


def snapshot(points: Array, resolution: float) -> ObstacleSnapshot:
    """The points as static discs that cover their pixels (radius ``res / √2``)."""
    n = points.shape[0]
    return ObstacleSnapshot(points.reshape(n, 2), np.zeros((n, 2)), np.zeros((n, 2)),
                            radius=np.full(n, resolution / math.sqrt(2.0)))
