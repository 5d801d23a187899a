"""The static world as an inflated occupancy grid, searched with a compiled graph search.

Why a grid and not a visibility graph: the obstacles are discs *and* rotated ellipses, and
the walls are barriers too; the true geometry (:mod:`quadcbf.world.geometry`, the kernel the
collision test uses) gives the gap of any point to any shape, so an inflated grid is exact
up to its resolution for every shape, while exact tangents exist only for discs. The
search is scipy's compiled Dijkstra (:func:`scipy.sparse.csgraph.dijkstra`) run once from
the goal over the 8-connected free cells: it gives the same optimal grid path as A*, and
also the whole cost-to-go field, which is the planner's progress measure. The grid path is
then made any-angle by line-of-sight shortcutting against the true geometry (the result
Theta* aims at), see :func:`shortcut`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from quadcbf.world.geometry import gaps
from quadcbf.world.obstacles import Disc
from quadcbf.world.obstacles import Ellipse

Array = NDArray[np.float64]
Shape = Disc | Ellipse

# (di, dj, length in cells) of the 8-connected moves
_MOVES = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2.0)), (1, -1, np.sqrt(2.0)))


# Both compiled loops are compiled when this module is imported (explicit signatures), never
# inside a replan: the planner's timeout is wall-clock, and a first call that compiled
# would count the compilation as planning (a fresh process's first flight would fall back).
@njit("void(f8[:, ::1], f8, f8, f8, f8, f8[:, ::1], f8[::1])", cache=True)
def _stamp(gap: Array, y0: float, z0: float, h: float, clearance: float, centres: Array,
           radii: Array) -> None:
    """Lower each cell's ``gap`` (in place) to its centre's distance from disc ``k``
    (``|centre − centres[k]| − radii[k]``), for the cells within ``radii[k] + clearance +
    h`` of it (the box of cells around the disc)."""
    nz, ny = gap.shape
    for k in range(len(radii)):
        cy, cz, r = centres[k, 0], centres[k, 1], radii[k]
        reach = r + clearance + h
        j0 = max(0, math.floor((cy - reach - y0) / h))
        j1 = min(ny, math.ceil((cy + reach - y0) / h) + 1)
        i0 = max(0, math.floor((cz - reach - z0) / h))
        i1 = min(nz, math.ceil((cz + reach - z0) / h) + 1)
        for i in range(i0, i1):
            dz = z0 + (i + 0.5) * h - cz
            for j in range(j0, j1):
                d = math.hypot(y0 + (j + 0.5) * h - cy, dz) - r
                if d < gap[i, j]:
                    gap[i, j] = d


@njit("Tuple((b1[::1], f8[:, ::1], i8[::1]))(f8[::1], f8[:, ::1], f8, f8[:, ::1], f8, f8, "
      "f8, f8)", cache=True)
def _grid_sight(origin: Array, targets: Array, step: float, gap: Array, y0: float, z0: float,
                h: float, clearance: float) -> tuple[NDArray[np.bool_], Array, NDArray[np.int64]]:
    """The grid's verdict on the segments from ``origin`` to each of ``targets``, sampled
    at ``k / (n − 1)`` of the way, ``n = max(2, ⌈length / step⌉ + 1)``: a sample's gap lies
    within the nearest cell centre's gap ± the distance to it (the gap is 1-Lipschitz).
    Returns ``blocked`` (a sample proven below ``clearance``) and the samples left unsure
    (their lower bound below ``clearance``) of the other segments, with their segments."""
    nz, ny = gap.shape
    total = 0
    for k in range(len(targets)):
        dy, dz = targets[k, 0] - origin[0], targets[k, 1] - origin[1]
        total += max(2, math.ceil(math.sqrt(dy * dy + dz * dz) / step) + 1)
    blocked = np.zeros(len(targets), dtype=np.bool_)
    unsure = np.empty((total, 2))
    owner = np.empty(total, dtype=np.int64)
    n = 0
    for k in range(len(targets)):
        dy, dz = targets[k, 0] - origin[0], targets[k, 1] - origin[1]
        count = max(2, math.ceil(math.sqrt(dy * dy + dz * dz) / step) + 1)
        first = n
        for m in range(count):
            s = m / (count - 1)
            py, pz = origin[0] + s * dy, origin[1] + s * dz
            j, i = math.floor((py - y0) / h), math.floor((pz - z0) / h)
            inside = 0 <= j < ny and 0 <= i < nz
            j, i = min(max(j, 0), ny - 1), min(max(i, 0), nz - 1)
            ey, ez = py - (y0 + (j + 0.5) * h), pz - (z0 + (i + 0.5) * h)
            dist = math.sqrt(ey * ey + ez * ez)
            lower = gap[i, j] - dist if inside else -np.inf
            upper = gap[i, j] + dist if inside else np.inf
            if upper < clearance:
                blocked[k] = True
                n = first  # its unsure samples need no exact check
                break
            if lower < clearance:
                unsure[n, 0], unsure[n, 1] = py, pz
                owner[n] = k
                n += 1
    return blocked, unsure[:n], owner[:n]


#: point-shape pairs per batch of :meth:`World.clearance` (three float arrays of this size)
_PAIRS = 1 << 20


@dataclass(frozen=True)
class World:
    """What the planner avoids: shapes with their centres, and the arena box."""

    shapes: tuple[Shape, ...]
    centres: Array  # N×2
    arena: tuple[float, float, float, float]  # y_min, y_max, z_min, z_max

    def with_discs(self, centres: Array, radius: float) -> World:
        """This world plus discs of ``radius`` at ``centres`` (K×2)."""
        c = np.asarray(centres, dtype=float).reshape(-1, 2)
        return World(
            self.shapes + tuple(Disc(radius) for _ in range(len(c))),
            np.vstack([self.centres.reshape(-1, 2), c]),
            self.arena,
        )

    def clearance(self, points: Array) -> Array:
        """Gap of each point (K×2) to the nearest shape or side of the arena."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        y_min, y_max, z_min, z_max = self.arena
        walls = np.min(
            np.column_stack([p[:, 0] - y_min, y_max - p[:, 0], p[:, 1] - z_min, z_max - p[:, 1]]),
            axis=1,
        )
        if not self.shapes:
            return walls
        n = len(self.shapes)
        nearest = np.empty(len(p))
        chunk = max(1, _PAIRS // n)  # points × shapes per batch, so memory stays bounded
        for a in range(0, len(p), chunk):
            k = len(p[a:a + chunk])
            cy = np.ascontiguousarray(np.broadcast_to(self.centres[:, 0], (k, n)))
            cz = np.ascontiguousarray(np.broadcast_to(self.centres[:, 1], (k, n)))
            nearest[a:a + k] = gaps(self.shapes, cy, cz, p[a:a + chunk, 0], p[a:a + chunk, 1],
                                    0.0).min(axis=1)
        return np.minimum(walls, nearest)

    def segment_free(self, a: Array, b: Array, clearance: float, step: float) -> bool:
        """Whether every sample (spacing ≤ ``step``) of the segment ``a``-``b`` keeps
        ``clearance`` from every shape and side."""
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        s = np.linspace(0.0, 1.0, n)[:, None]
        return bool(np.all(self.clearance(a + s * (b - a)) >= clearance))


class Grid:
    """Cell centres ``(y_min + (j + ½)h, z_min + (i + ½)h)``; a cell is free when its centre
    keeps ``clearance`` (vehicle radius + safety margin + inflation) from everything."""

    def __init__(self, world: World, resolution: float, clearance: float) -> None:
        y_min, y_max, z_min, z_max = world.arena
        self.h = float(resolution)
        self.ny = max(1, int(np.floor((y_max - y_min) / self.h)))
        self.nz = max(1, int(np.floor((z_max - z_min) / self.h)))
        self.origin = np.array([y_min, z_min])
        self.world = world
        self.clearance = float(clearance)
        jj, ii = np.meshgrid(np.arange(self.ny), np.arange(self.nz))
        self.centres = np.column_stack(
            [y_min + (jj.ravel() + 0.5) * self.h, z_min + (ii.ravel() + 0.5) * self.h]
        )
        self.gap = world.clearance(self.centres).reshape(self.nz, self.ny)
        self.free = self.gap >= self.clearance
        self._graph = self._edges(self.free)

    def with_discs(self, world: World, centres: Array, radii: Array) -> Grid:
        """This grid for ``world`` = this grid's world plus discs of ``radii`` at
        ``centres``, without recomputing the gaps of the old shapes: each disc lowers the
        cell gaps only within ``radius + clearance + h`` of its centre (beyond, its gap
        exceeds the clearance by more than a cell, so neither the free cells nor the lower
        bound of :meth:`lower_bound` change)."""
        out = object.__new__(Grid)
        out.__dict__.update(self.__dict__)
        out.world = world
        gap = self.gap.copy()
        y0, z0 = self.origin
        _stamp(gap, float(y0), float(z0), self.h, self.clearance,
               np.ascontiguousarray(np.asarray(centres, float).reshape(-1, 2)),
               np.ascontiguousarray(np.ravel(radii), dtype=float))
        out.gap = gap
        out.free = gap >= self.clearance
        out._graph = out._edges(out.free)
        return out

    def bounds(self, points: Array) -> tuple[Array, Array]:
        """Lower and upper bounds of each point's gap: the nearest cell centre's gap minus
        and plus the distance to it (the gap is 1-Lipschitz). The lower bound is ``-inf``
        and the upper ``+inf`` off the grid. On a grid made by :meth:`with_discs` the
        stored gap is never below the true one, so the upper bound holds, and the lower
        bound holds where it is below the clearance + half a cell, so
        ``lower >= clearance`` still proves a point free."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        jj, ii = np.floor((p - self.origin) / self.h).astype(int).T
        inside = (jj >= 0) & (jj < self.ny) & (ii >= 0) & (ii < self.nz)
        jj, ii = np.clip(jj, 0, self.ny - 1), np.clip(ii, 0, self.nz - 1)
        c = self.origin + (np.column_stack([jj, ii]) + 0.5) * self.h
        g = self.gap[ii, jj]
        d = np.linalg.norm(p - c, axis=1)
        return np.where(inside, g - d, -np.inf), np.where(inside, g + d, np.inf)

    def lower_bound(self, points: Array) -> Array:
        """A lower bound of each point's gap (the gap is 1-Lipschitz: the gap of the
        nearest cell centre minus the distance to it); ``-inf`` off the grid. On a grid
        made by :meth:`with_discs` it is a lower bound where it is below the clearance +
        half a cell, so ``lower_bound >= clearance`` still proves a point free."""
        return self.bounds(points)[0]

    def index(self, p: Array) -> tuple[int, int]:
        """``(i, j)`` of the cell holding ``p`` (clipped into the grid)."""
        j, i = np.floor((np.asarray(p) - self.origin) / self.h).astype(int)
        return int(np.clip(i, 0, self.nz - 1)), int(np.clip(j, 0, self.ny - 1))

    def nearest_free(self, p: Array) -> int | None:
        """Flat index of the free cell nearest ``p`` (``None``: no free cell)."""
        i, j = self.index(p)
        if self.free[i, j]:
            return i * self.ny + j
        flat = np.flatnonzero(self.free.ravel())
        if flat.size == 0:
            return None
        d = np.linalg.norm(self.centres[flat] - np.asarray(p), axis=1)
        return int(flat[np.argmin(d)])

    def _edges(self, free: NDArray[np.bool_]) -> csr_matrix:
        nz, ny = free.shape
        idx = np.arange(nz * ny).reshape(nz, ny)
        rows, cols, w = [], [], []
        for di, dj, length in _MOVES:
            i0, i1 = 0, nz - di
            j0, j1 = max(0, -dj), ny - max(0, dj)
            a = free[i0:i1, j0:j1] & free[i0 + di : i1 + di, j0 + dj : j1 + dj]
            if di and dj:  # no corner cutting: both orthogonal neighbours free
                a &= free[i0 + di : i1 + di, j0:j1] & free[i0:i1, j0 + dj : j1 + dj]
            src = idx[i0:i1, j0:j1][a]
            dst = idx[i0 + di : i1 + di, j0 + dj : j1 + dj][a]
            rows += [src, dst]
            cols += [dst, src]
            w += [np.full(2 * src.size, length * self.h)]
        r = np.concatenate(rows) if rows else np.zeros(0, dtype=int)
        c = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
        ww = np.concatenate(w) if w else np.zeros(0)
        return csr_matrix((ww, (r, c)), shape=(nz * ny, nz * ny))

    def cost_to_go(self, goal: Array) -> tuple[Array, NDArray[np.int64]] | None:
        """Grid distance of every cell to the goal's cell and the predecessor towards the
        goal (``None``: the goal has no free cell)."""
        g = self.nearest_free(goal)
        if g is None:
            return None
        dist, pred = dijkstra(self._graph, directed=False, indices=g, return_predecessors=True)
        return np.asarray(dist), np.asarray(pred, dtype=np.int64)


def grid_path(
    grid: Grid, field: tuple[Array, NDArray[np.int64]], start: Array, goal: Array
) -> Array | None:
    """The grid's shortest path from ``start`` to ``goal`` (vertices, K×2, with the exact
    start and goal as end points), from the cost-to-go ``field``; ``None``: none exists."""
    dist, pred = field
    s = grid.nearest_free(start)
    if s is None or not np.isfinite(dist[s]):
        return None
    cells = [s]
    while pred[cells[-1]] >= 0:
        cells.append(int(pred[cells[-1]]))
    pts = grid.centres[np.array(cells)]
    return np.vstack([np.asarray(start, float), pts, np.asarray(goal, float)])


def shortcut(
    world: World, path: Array, clearance: float, step: float, grid: Grid | None = None
) -> Array:
    """Line-of-sight shortcutting: from each kept vertex, jump to the farthest later vertex
    the straight segment to which keeps ``clearance`` of the true geometry (sampled every
    ``step``; all candidate segments of a vertex are checked in one batch). Where no
    segment is free (the exact start or goal inside the inflation) the next vertex is
    kept. With the ``grid`` of ``world``, samples its gap field already proves free
    (:meth:`Grid.lower_bound`) skip the true-geometry check (same answer, faster)."""
    out = [path[0]]
    i, n = 0, len(path)
    while i < n - 1:
        cand = np.arange(i + 2, n)
        nxt = i + 1
        if cand.size:
            ok = np.flatnonzero(visible(world, path[i], path[cand], clearance, step, grid))
            if ok.size:
                nxt = int(cand[ok[-1]])
        out.append(path[nxt])
        i = nxt
    return np.array(out)


def visible(world: World, origin: Array, targets: Array, clearance: float, step: float,
            grid: Grid | None = None) -> NDArray[np.bool_]:
    """For each of ``targets`` (K×2): whether the straight segment from ``origin`` keeps
    ``clearance`` of the true geometry at samples every ``step`` (all segments in one
    batch). With the ``grid`` of ``world``, samples its gap field proves free or blocked
    (:meth:`Grid.bounds`, the gap being 1-Lipschitz) skip the true-geometry check (same
    answer, faster)."""
    origin = np.ascontiguousarray(origin, dtype=float)
    targets = np.ascontiguousarray(targets, dtype=float).reshape(-1, 2)
    if grid is None:
        d = targets - origin
        counts = np.maximum(2, np.ceil(np.linalg.norm(d, axis=1) / step).astype(int) + 1)
        seg = np.repeat(np.arange(len(targets)), counts)
        starts = np.repeat(np.cumsum(counts) - counts, counts)
        s = (np.arange(seg.size) - starts) / np.repeat(counts - 1, counts)
        bad = world.clearance(origin + s[:, None] * d[seg]) < clearance
        blocked = np.zeros(len(targets), dtype=bool)
        np.logical_or.at(blocked, seg, bad)
        return ~blocked
    # proven free / proven blocked by the grid's bounds (compiled, a segment stops at its
    # first sample proven blocked); exact checks for the samples left unsure
    blocked, unsure, owner = _grid_sight(origin, targets, float(step), grid.gap,
                                         float(grid.origin[0]), float(grid.origin[1]),
                                         grid.h, float(clearance))
    if owner.size:
        np.logical_or.at(blocked, owner, world.clearance(unsure) < clearance)
    return ~blocked


def path_length(path: Array) -> float:
    """Length of a polyline (K×2)."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(path), axis=0), axis=1)))


def static_world(
    shapes: Sequence[Shape], centres: Array, arena: tuple[float, float, float, float]
) -> World:
    """A :class:`World` of fixed shapes."""
    return World(tuple(shapes), np.asarray(centres, dtype=float).reshape(-1, 2), arena)
