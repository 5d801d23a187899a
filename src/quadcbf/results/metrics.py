"""Metrics of one flight, computed from its log and the true geometry of the scenario.

Clearance is measured on the logged true obstacle centres (``obs_y``, ``obs_z``, written by
the simulator from the world's motion models), never on the controller's barrier values:
``clearance_j(t)`` is the gap between the vehicle's disc and obstacle ``j``'s true shape
(``|p - o_j| - r_j - r_v`` for a disc; the exact distance to the ellipse minus ``r_v`` for an
ellipse); negative is a collision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.results.log import RunLog
from quadcbf.world.geometry import gaps
from quadcbf.world.obstacles import Disc
from quadcbf.world.obstacles import Ellipse

#: m: twice the default safety margin; ``time_below_0p1m_s`` counts the time closer than this.
NEAR_CLEARANCE = 0.1


@dataclass(frozen=True)
class Geometry:
    """What the metrics need to know of the scenario besides the log."""

    start: tuple[float, float]
    goal: tuple[float, float]
    obstacle_radii: tuple[float, ...]
    vehicle_radius: float
    arena: tuple[float, float, float, float]  # y_min, y_max, z_min, z_max
    goal_tolerance: float
    obstacle_shapes: tuple[Disc | Ellipse, ...] = ()  # default: discs of obstacle_radii

    @property
    def shapes(self) -> tuple[Disc | Ellipse, ...]:
        """Each obstacle's true shape."""
        return self.obstacle_shapes or tuple(Disc(r) for r in self.obstacle_radii)


def percentiles(x: NDArray[np.float64], qs: tuple[float, ...]) -> list[float]:
    """``np.percentile(x, qs)`` (its default, linear method) of a 1-D array of finite
    numbers, to the bit, from one partition: percentile ``q`` is read at the virtual index
    ``i = (n - 1) q / 100`` between the sorted values ``a = x₍⌊i⌋₎`` and ``b = x₍⌊i⌋+1₎`` with
    ``γ = i - ⌊i⌋``, as ``a + (b - a) γ`` (``b - (b - a)(1 - γ)`` for ``γ >= ½``), NumPy's
    own arithmetic. About half the cost of the NumPy call on a flight's 10⁴ timings."""
    n = x.size
    if n == 0 or x.ndim != 1:
        raise ValueError(f"percentiles: expected a non-empty 1-D array, got shape {x.shape}")
    where = []
    for q in qs:
        index = (n - 1) * (q / 100.0)
        below = math.floor(index)
        where.append((below, min(below + 1, n - 1), index - below))
    ordered = np.partition(x, sorted({k for lo, hi, _ in where for k in (lo, hi)}))
    out = []
    for lo, hi, gamma in where:
        a, b = float(ordered[lo]), float(ordered[hi])
        step = b - a
        out.append(b - step * (1.0 - gamma) if gamma >= 0.5 else a + step * gamma)
    return out


def _percentiles(x: NDArray[np.float64]) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"mean": float("nan"), "p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    p50, p99 = percentiles(x, (50.0, 99.0))
    return {"mean": float(np.mean(x)), "p50": p50, "p99": p99, "max": float(np.max(x))}


def _distance(dy: NDArray[np.float64], dz: NDArray[np.float64]) -> NDArray[np.float64]:
    """``|(dy, dz)|`` per step: ``np.linalg.norm(np.column_stack([dy, dz]), axis=1)`` to the
    bit (the same ``sqrt(dy² + dz²)``), without its stacked copy (a seventh of its cost)."""
    return np.sqrt(dy * dy + dz * dz)


def clearances(log: RunLog, geometry: Geometry) -> NDArray[np.float64]:
    """``T × N`` gaps between the vehicle's disc and each obstacle's true shape."""
    if not geometry.obstacle_radii or log["obs_y"].shape[1] < len(geometry.obstacle_radii):
        return np.zeros((len(log), 0))
    return gaps(
        geometry.shapes, log["obs_y"], log["obs_z"], log["y"], log["z"], geometry.vehicle_radius
    )


def nearest_obstacle(
    log: RunLog, geometry: Geometry, logged_clearance: bool = False
) -> tuple[NDArray[np.float64], NDArray[Any]] | None:
    """Per step, the smallest gap between the vehicle's disc and any obstacle's true shape
    and the first obstacle at it (``None`` without obstacles).

    From the per-obstacle :func:`clearances` when the log has them; else, or when
    ``logged_clearance`` says the log's ``clearance`` / ``clearance_obstacle`` columns were
    measured on this very ``geometry`` (a flight's own collision check, the same
    true-geometry gaps: ``tests/test_scale_log.py``), those columns, which saves the
    ``T x N`` recomputation."""
    if not geometry.obstacle_radii:
        return None
    logged = "clearance" in log.columns and "clearance_obstacle" in log.columns
    if logged_clearance and logged:
        return log["clearance"], log["clearance_obstacle"]
    gaps = clearances(log, geometry)
    if gaps.shape[1]:
        return np.min(gaps, axis=1), np.argmin(gaps, axis=1)
    if logged:
        # a log without per-obstacle columns (results/log.py): the kernel's per-step
        # smallest true-geometry gap stands for them
        return log["clearance"], log["clearance_obstacle"]
    return None


def compute_metrics(
    log: RunLog, geometry: Geometry, outcome: str, logged_clearance: bool = False
) -> dict[str, Any]:
    """All metrics of a flight as a flat JSON-ready dict (see ``docs/metrics.md``);
    ``logged_clearance``: the log's per-step clearance columns were measured on
    ``geometry`` (:func:`nearest_obstacle`)."""
    t = log["t"]
    n = len(log)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    y, z = log["y"], log["z"]
    goal = np.asarray(geometry.goal)
    start = np.asarray(geometry.start)
    dist0 = float(np.linalg.norm(goal - start))
    err = _distance(y - goal[0], z - goal[1])
    final_error = float(err[-1])
    inside = np.flatnonzero(err <= geometry.goal_tolerance)
    m: dict[str, Any] = {
        "outcome": outcome,
        "goal_reached": outcome == "goal_reached",
        "time_to_goal": float(t[-1]) if outcome == "goal_reached" else None,
        "first_time_in_tolerance": float(t[inside[0]]) if inside.size else None,
        "t_end": float(t[-1]),
        "final_error_m": final_error,
        "final_error_pct": 100.0 * final_error / dist0 if dist0 > 0 else 0.0,
        "mean_error_pct": 100.0 * float(np.mean(err)) / dist0 if dist0 > 0 else 0.0,
        "path_length_m": float(np.sum(_distance(np.diff(y), np.diff(z)))),
        "max_speed": float(np.max(np.hypot(log["vy"], log["vz"]))),
        "max_abs_roll": float(np.max(np.abs(log["phi"]))),
    }
    nearest = nearest_obstacle(log, geometry, logged_clearance)
    if nearest is not None:
        # the first smallest gap in row-major order: the first step holding the overall
        # minimum, then the first obstacle at it (what argmin over the whole T x N gaps gives)
        nearest_gap, nearest_index = nearest
        k = int(np.argmin(nearest_gap))
        m["min_clearance_m"] = float(nearest_gap[k])
        m["min_clearance_obstacle"] = int(nearest_index[k])
        m["min_clearance_time"] = float(t[k])
        m["mean_clearance_m"] = float(np.mean(nearest_gap))
    else:
        m["min_clearance_m"] = None
        m["min_clearance_obstacle"] = None
        m["min_clearance_time"] = None
        m["mean_clearance_m"] = None
    y_min, y_max, z_min, z_max = geometry.arena
    nearest_wall = np.minimum(np.minimum(y - y_min, y_max - y), np.minimum(z - z_min, z_max - z))
    m["min_wall_clearance_m"] = float(np.min(nearest_wall) - geometry.vehicle_radius)
    # the overall clearance: obstacles, side walls, ground and ceiling alike (negative
    # whenever the flight touched anything; min_clearance_m covers the obstacles only)
    m["min_clearance_all_m"] = (
        m["min_wall_clearance_m"]
        if m["min_clearance_m"] is None
        else min(m["min_clearance_m"], m["min_wall_clearance_m"])
    )
    # issue 8: how long the flight rode within twice the default safety margin (0.1 m) of
    # anything (obstacles' true shapes, walls, ground, ceiling)
    near = nearest_wall - geometry.vehicle_radius
    if nearest is not None:
        near = np.minimum(near, nearest[0])
    m["time_below_0p1m_s"] = float(np.count_nonzero(near < NEAR_CLEARANCE) * dt)
    m["collision"] = bool(
        (nearest is not None and m["min_clearance_m"] < 0.0) or m["min_wall_clearance_m"] < 0.0
    )
    upd = log["position_updated"]
    for layer, key, mask in (("position", "p", upd), ("attitude", "o", np.ones(n, dtype=bool))):
        status = log[f"status_{key}"][mask]
        fallback = log[f"fallback_{key}"][mask]
        m[f"{layer}_solves"] = int(mask.sum())
        m[f"{layer}_qp_failures"] = int(np.count_nonzero(status != 0))
        m[f"{layer}_relaxed"] = int(np.count_nonzero(fallback == 1))
        m[f"{layer}_emergency"] = int(np.count_nonzero(fallback == 2))
        m[f"{layer}_backup"] = int(np.count_nonzero(fallback == 3))
    for name in ("delta_p_clf", "delta_p_cbf", "delta_o_clf", "delta_o_cbf"):
        x = log[name]
        m[f"{name}_max"] = float(np.max(x)) if n else 0.0
        m[f"{name}_integral"] = float(np.sum(x) * dt)
        m[f"{name}_steps"] = int(np.count_nonzero(x > 1e-9))
    m["position_barrier_relaxed_steps"] = int(np.count_nonzero(log["delta_p_cbf"][upd] > 1e-9))
    m["attitude_barrier_relaxed_steps"] = int(np.count_nonzero(log["delta_o_cbf"] > 1e-9))
    _relaxation_metrics(m, log, upd, n_obstacles=len(geometry.shapes))
    m["saturated_steps"] = int(np.count_nonzero(log["saturated"]))
    m["roll_rate_rms"] = float(np.sqrt(np.mean(log["omega"] ** 2)))
    m["u2_total_variation"] = float(np.sum(np.abs(np.diff(log["u2"]))))
    m["u1_total_variation"] = float(np.sum(np.abs(np.diff(log["u1"]))))
    for name, col in (
        ("position_solve_time", log["solve_time_p"][upd]),
        ("attitude_solve_time", log["solve_time_o"]),
        ("step_time", log["step_time"]),
    ):
        for stat, value in _percentiles(col).items():
            m[f"{name}_{stat}_us"] = value * 1e6
    # a control period = one position update and the attitude steps until the next one
    ticks = np.cumsum(upd) - 1
    period = np.bincount(ticks[ticks >= 0], weights=log["step_time"][ticks >= 0])
    m["control_period_time_p50_us"] = float(np.median(period) * 1e6) if period.size else None
    return m


def _relaxation_metrics(
    m: dict[str, Any], log: RunLog, upd: NDArray[Any], n_obstacles: int
) -> None:
    """Issue 8's counters: which barrier rows gave and by how much (m/s²), walls apart, and
    the re-solve caps that sent a layer to its full QP."""
    for layer, key, mask in (("position", "p", upd), ("attitude", "o", np.ones(len(upd), bool))):
        if f"relax_{key}" not in log.columns:
            continue
        give = log[f"relax_{key}"][mask]
        row = log[f"relax_row_{key}"][mask]
        gave = give > 1e-6
        m[f"{layer}_rows_gave_steps"] = int(np.count_nonzero(gave))
        m[f"{layer}_row_give_max_ms2"] = float(np.max(give)) if give.size else 0.0
        wall = gave & (row >= n_obstacles)
        m[f"{layer}_wall_gave_steps"] = int(np.count_nonzero(wall))
        m[f"{layer}_wall_give_max_ms2"] = float(np.max(give[wall])) if wall.any() else 0.0
        m[f"{layer}_full_qp_steps"] = int(np.count_nonzero(log[f"full_qp_{key}"][mask] > 0))


def shortest_path_metrics(
    path_length_m: float,
    shapes: tuple[Disc | Ellipse, ...],
    centres: NDArray[np.float64],
    arena: tuple[float, float, float, float],
    start: tuple[float, float],
    goal: tuple[float, float],
    vehicle_radius: float,
    resolution: float = 0.05,
) -> dict[str, Any]:
    """The flown path against the shortest path that keeps the vehicle's disc off the
    static ``shapes`` (centred at ``centres``) and the sides: computed by the planner's
    grid search at ``resolution`` with true-geometry shortcutting (an upper bound on the
    exact shortest path within about one cell per turn)."""
    from quadcbf.planning.grid import path_length
    from quadcbf.planning.planner import shortest_static_path

    best = shortest_static_path(
        shapes, centres, arena, np.asarray(start), np.asarray(goal), vehicle_radius, resolution
    )
    length = None if best is None else path_length(best)
    return {
        "shortest_path_m": length,
        "path_length_ratio": (path_length_m / length) if length else None,
    }
