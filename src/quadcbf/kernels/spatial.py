"""A uniform grid over the obstacle table (a spatial hash with one bucket per cell).

:func:`build` bins every obstacle by its centre with a counting sort: ``order`` lists the
obstacles cell by cell, ``starts[cell] : starts[cell + 1]`` is a cell's slice of it, and
``cell_of[j]`` is obstacle ``j``'s cell. :func:`within` visits only the cells whose nearest
possible point (:func:`nearest`) is close enough. Moving obstacles stay binned where they
were when the grid was built; a caller that knows how far they can have gone since widens
the cells it visits by that much (:mod:`.near`).

The geometry of the grid is ``(y0, z0, cell, n_y, n_z)``: cell ``(iy, iz)`` (index
``iy * n_z + iz``) covers ``[y0 + iy cell, y0 + (iy + 1) cell) × [z0 + iz cell, ...)``;
obstacles beyond the last cell go into the border cells (clamped), which only widens their
cell (the bounds use the cells' true extents: :func:`nearest` of a border cell is taken to
infinity on its open side).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.options import COUNTED
from quadcbf.kernels.options import UNCOUNTED


@njit(**COUNTED)
def geometry(table, per_cell):  # type: ignore[no-untyped-def]
    """``(y0, z0, cell, n_y, n_z)`` of a grid over the centres of ``table`` with about
    ``per_cell`` obstacles per cell on average (at least one cell)."""
    n = table.shape[0]
    if n == 0:
        return 0.0, 0.0, 1.0, 1, 1
    y_lo = y_hi = table[0, Obstacle.CENTRE_Y]
    z_lo = z_hi = table[0, Obstacle.CENTRE_Z]
    for j in range(1, n):
        y = table[j, Obstacle.CENTRE_Y]
        z = table[j, Obstacle.CENTRE_Z]
        y_lo = min(y_lo, y)
        y_hi = max(y_hi, y)
        z_lo = min(z_lo, z)
        z_hi = max(z_hi, z)
    span_y = max(y_hi - y_lo, 1e-9)
    span_z = max(z_hi - z_lo, 1e-9)
    cells = max(1.0, n / max(per_cell, 1.0))
    cell = math.sqrt(span_y * span_z / cells)
    cell = max(cell, max(span_y, span_z) / 1024.0, 1e-9)
    n_y = min(int(span_y / cell) + 1, 1024)
    n_z = min(int(span_z / cell) + 1, 1024)
    return y_lo, z_lo, cell, n_y, n_z


@njit(cache=True, error_model="numpy", inline="always")
def cell_index(y, z, y0, z0, cell, n_y, n_z):  # type: ignore[no-untyped-def]
    """The (clamped) cell of point ``(y, z)``."""
    iy = math.floor((y - y0) / cell)
    iz = math.floor((z - z0) / cell)
    iy = min(max(iy, 0), n_y - 1)
    iz = min(max(iz, 0), n_z - 1)
    return iy * n_z + iz


@njit(**COUNTED)
def build(table, y0, z0, cell, n_y, n_z, starts, order, cell_of):  # type: ignore[no-untyped-def]
    """Bin ``table``'s obstacles into the grid (counting sort; see the module docstring).
    ``starts`` has ``n_y n_z + 1`` entries, ``order`` and ``cell_of`` one per obstacle."""
    n_cells = n_y * n_z
    n = table.shape[0]
    starts[: n_cells + 1] = 0
    for j in range(n):
        q = cell_index(table[j, Obstacle.CENTRE_Y], table[j, Obstacle.CENTRE_Z], y0, z0, cell,
                       n_y, n_z)
        cell_of[j] = q
        starts[q + 1] += 1
    for q in range(n_cells):
        starts[q + 1] += starts[q]
    fill = starts[:n_cells].copy()
    for j in range(n):
        q = cell_of[j]
        order[fill[q]] = j
        fill[q] += 1


@njit(cache=True, error_model="numpy", inline="always")
def nearest(py, pz, q, y0, z0, cell, n_y, n_z):  # type: ignore[no-untyped-def]
    """The smallest distance from ``(py, pz)`` to any point that cell ``q`` can hold (border
    cells extend to infinity on their open sides, where clamped obstacles go)."""
    iy = q // n_z
    iz = q - iy * n_z
    lo_y = y0 + iy * cell if iy > 0 else -math.inf
    hi_y = y0 + (iy + 1) * cell if iy < n_y - 1 else math.inf
    lo_z = z0 + iz * cell if iz > 0 else -math.inf
    hi_z = z0 + (iz + 1) * cell if iz < n_z - 1 else math.inf
    dy = max(lo_y - py, 0.0, py - hi_y)
    dz = max(lo_z - pz, 0.0, pz - hi_z)
    return math.sqrt(dy * dy + dz * dz)


@njit(cache=True, error_model="numpy", inline="always")
def _cell_range(low, high, origin, cell, count):  # type: ignore[no-untyped-def]
    """The (clamped) cell indices ``first, last`` along one axis that ``[low, high]``
    touches."""
    first = min(max(math.floor((low - origin) / cell), 0), count - 1)
    last = min(max(math.floor((high - origin) / cell), 0), count - 1)
    return first, last


@njit(**UNCOUNTED)
def within(py, pz, radius, cell_reach, table, y0, z0, cell, n_y, n_z, starts, order, out):  # type: ignore[no-untyped-def]
    """The obstacles whose centre in ``table`` is within ``radius`` of ``(py, pz)``, into
    ``out``, among those binned in the cells whose nearest point is within ``cell_reach``
    (cell by cell, visiting only the square of cells around it); returns how many.

    With ``cell_reach = radius`` and the table the grid was built from, that is every
    obstacle within ``radius``. With ``radius = inf``, every obstacle of those cells (the
    table is not read then)."""
    count = 0
    every = radius == math.inf
    r2 = radius * radius
    iy_first, iy_last = _cell_range(py - cell_reach, py + cell_reach, y0, cell, n_y)
    iz_first, iz_last = _cell_range(pz - cell_reach, pz + cell_reach, z0, cell, n_z)
    for iy in range(iy_first, iy_last + 1):
        for iz in range(iz_first, iz_last + 1):
            q = iy * n_z + iz
            if nearest(py, pz, q, y0, z0, cell, n_y, n_z) > cell_reach:
                continue
            for s in range(starts[q], starts[q + 1]):
                if every:
                    out[count] = order[s]
                    count += 1
                else:
                    count = take_if_within(table, order[s], py, pz, r2, out, count)
    return count


@njit(cache=True, error_model="numpy", inline="always")
def take_if_within(table, j, py, pz, radius2, out, count):  # type: ignore[no-untyped-def]
    """Append obstacle ``j`` to ``out[:count]`` when its centre is within ``sqrt(radius2)``
    of ``(py, pz)``; returns the new count."""
    dy = table[j, Obstacle.CENTRE_Y] - py
    dz = table[j, Obstacle.CENTRE_Z] - pz
    if dy * dy + dz * dz <= radius2:
        out[count] = j
        return count + 1
    return count


def make(table: np.ndarray, per_cell: float = 4.0):  # type: ignore[no-untyped-def]
    """A built grid of ``table`` (for tests and tools): ``(geometry, starts, order,
    cell_of)``."""
    y0, z0, cell, n_y, n_z = geometry(table, per_cell)
    n = table.shape[0]
    starts = np.zeros(n_y * n_z + 1, dtype=np.int64)
    order = np.zeros(n, dtype=np.int64)
    cell_of = np.zeros(n, dtype=np.int64)
    build(table, y0, z0, cell, n_y, n_z, starts, order, cell_of)
    return (y0, z0, cell, n_y, n_z), starts, order, cell_of
