"""Feasibility maps of the position QP (computed here, drawn by
:mod:`quadcbf.figures.feasibility`): where in the plane some virtual acceleration meets
every hard row, for a given vehicle velocity and obstacle configuration.

At each cell centre ``p`` of a grid over the arena the vehicle's state is
``x = [p_y, v_y, p_z, v_z, 0, 0]`` and the position QP is assembled by the kernels
themselves (:func:`quadcbf.kernels.step.begin` on a :class:`HierarchicalController`'s
buffers, constraint selection off so that every barrier row is in it). Its *hard rows* are
kept: every obstacle and wall barrier row ``G_j a >= c_j`` (without any barrier slack), the
two tilt-cone rows ``±a_y - tan φ_max a_z <= tan φ_max g`` and the thrust bounds
``-g <= a_z <= a_z,max``; the CLF row (it has its slack) is dropped. The cell is
*feasible* when the linear program "find ``a`` with all of them" has a solution
(:func:`scipy.optimize.linprog`, HiGHS; each row divided by its norm first). Cells where
the vehicle's disc overlaps an obstacle or leaves the arena are not classified.

The obstacles are the scenario's at time ``t``; an *obstacle speed scale* ``s`` plays their
motion ``s`` times faster, so the table's velocities are multiplied by ``s`` and their
accelerations by ``s²`` (``o(s t)`` differentiated); ``s = 0`` freezes them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers.reference import SetPoint
from quadcbf.errors import QuadcbfError
from quadcbf.kernels import step as kernel
from quadcbf.kernels.barriers import collision
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Phase
from quadcbf.kernels.layout import RowKind
from quadcbf.kernels.layout import State
from quadcbf.kernels.layout import StepPart
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios import validate
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_obstacles
from quadcbf.scenarios.loader import apply_overrides

Array = NDArray[np.float64]

#: Rows of zero gradient hold when ``lower <= ROW_TOL`` and ``upper >= -ROW_TOL``.
ROW_TOL = 1e-9


@dataclass(frozen=True)
class HardRows:
    """``lower <= A a <= upper`` (``A`` is ``m × 2``) and ``bounds[i] = (lo, hi)`` of
    ``a_i``: the hard rows of one position QP."""

    A: Array
    lower: Array
    upper: Array
    bounds: tuple[tuple[float, float], tuple[float, float]]


_HARD = (RowKind.OBSTACLE.value, RowKind.WALL.value, RowKind.TILT.value)


def position_rows(
    controller: HierarchicalController, t: float, state: Array, table: Array
) -> HardRows:
    """The hard rows of the first position QP the kernels assemble at ``(t, state)`` with
    the obstacle table ``table`` (module docstring)."""
    x = np.asarray(state, dtype=float)
    if x.shape != (STATE_SIZE,) or not np.all(np.isfinite(x)):
        raise QuadcbfError(f"state: expected {STATE_SIZE} finite numbers, got {state!r}")
    controller.ensure_capacity(table.shape[0])
    controller.reset()
    controller.memory[Memory.STEP_PART] = float(StepPart.FULL.value)
    phase = kernel.begin(
        float(t), x, np.ascontiguousarray(table), controller.params, controller.flags,
        controller.memory, controller.scratch_f, controller.scratch_i,
    )
    if phase != Phase.POSITION_QP.value:
        raise QuadcbfError(f"state: the kernels refused the step at {x!r}")
    r = controller.regions
    m = int(controller.memory[Memory.QP_M])
    hard = np.isin(r.qp_row_kind[:m], _HARD)
    return HardRows(
        r.qp_A[:m, :2][hard].copy(),
        r.qp_lower[:m][hard].copy(),
        r.qp_upper[:m][hard].copy(),
        ((float(r.qp_lb[0]), float(r.qp_ub[0])), (float(r.qp_lb[1]), float(r.qp_ub[1]))),
    )


def feasible(rows: HardRows) -> bool:
    """Whether some ``a`` meets every row and bound (a linear program; rows divided by
    their norm, rows of zero gradient checked as constants)."""
    norms = np.hypot(rows.A[:, 0], rows.A[:, 1])
    flat = norms == 0.0
    if np.any(rows.lower[flat] > ROW_TOL) or np.any(rows.upper[flat] < -ROW_TOL):
        return False
    A = rows.A[~flat] / norms[~flat, None]
    lower, upper = rows.lower[~flat] / norms[~flat], rows.upper[~flat] / norms[~flat]
    up, low = np.isfinite(upper), np.isfinite(lower)
    A_ub = np.vstack([A[up], -A[low]])
    b_ub = np.concatenate([upper[up], -lower[low]])
    bounds = [tuple(None if math.isinf(v) else v for v in b) for b in rows.bounds]
    result = linprog(np.zeros(2), A_ub=A_ub if len(b_ub) else None,
                     b_ub=b_ub if len(b_ub) else None, bounds=bounds, method="highs")
    if result.status == 0:
        return True
    if result.status == 2:
        return False
    raise QuadcbfError(f"feasibility: the LP solver failed ({result.message})")


@dataclass(frozen=True)
class FeasibilityMap:
    """``feasible[i, k]``: 1 where the position QP's hard rows can be met with the vehicle
    at ``(ys[k], zs[i])``, 0 where they cannot, NaN where the vehicle would be in contact."""

    ys: Array
    zs: Array
    feasible: Array
    table: Array
    arena: tuple[float, float, float, float]
    vehicle_radius: float

    @property
    def fraction(self) -> float:
        """The feasible share of the classified cells."""
        known = np.isfinite(self.feasible)
        return float(np.mean(self.feasible[known])) if np.any(known) else math.nan


def scenario_for(
    scenario: str | Scenario, alpha: float, beta: float, overrides: Sequence[str] = ()
) -> Scenario:
    """The resolved scenario with ``(α, β)`` of the position barriers, constraint selection
    off and ``overrides`` applied (bad values: :class:`QuadcbfError` naming the field)."""
    changes = [*overrides, f"controller.position.cbf.alpha={alpha!r}",
               f"controller.position.cbf.beta={beta!r}", "controller.position.selection=false"]
    if isinstance(scenario, Scenario):
        return resolve(validate(apply_overrides(scenario.model_dump(mode="json"), changes)))
    return resolve(load_scenario(scenario, changes))


def feasibility_map(
    scenario: Scenario, velocity: tuple[float, float], speed_scale: float, resolution: int,
    t: float = 0.0,
) -> FeasibilityMap:
    """The map of a resolved ``scenario`` (module docstring) on ``resolution`` cells along
    the arena's width (square cells), vehicle velocity ``velocity``, obstacles at ``t`` with
    their motion played ``speed_scale`` times faster."""
    vy, vz = (float(v) for v in velocity)
    if not (math.isfinite(vy) and math.isfinite(vz)):
        raise QuadcbfError(f"velocity: expected two finite numbers, got {velocity!r}")
    if not (math.isfinite(speed_scale) and speed_scale >= 0.0):
        raise QuadcbfError(f"speed scale: expected a finite number >= 0, got {speed_scale!r}")
    if not (isinstance(resolution, int) and 2 <= resolution <= 1000):
        raise QuadcbfError(f"resolution: expected a whole number in 2..1000, got {resolution!r}")
    if not (math.isfinite(t) and t >= 0.0):
        raise QuadcbfError(f"time: expected a finite time >= 0, got {t!r}")
    arena = make_arena(scenario)
    controller = HierarchicalController(
        scenario.controller, scenario.vehicle, SetPoint(np.array(scenario.goal)), arena,
        scenario.rates, timing=False,
    )
    table = make_obstacles(scenario).at(t).table.copy()
    table[:, Obstacle.VELOCITY_Y : Obstacle.VELOCITY_Z + 1] *= speed_scale
    table[:, Obstacle.ACCEL_Y : Obstacle.ACCEL_Z + 1] *= speed_scale * speed_scale
    width = arena.y_max - arena.y_min
    cell = width / resolution
    ys = arena.y_min + cell * (np.arange(resolution) + 0.5)
    n_z = max(2, round((arena.z_max - arena.z_min) / cell))
    zs = arena.z_min + (arena.z_max - arena.z_min) / n_z * (np.arange(n_z) + 0.5)
    box = np.array([arena.y_min, arena.y_max, arena.z_min, arena.z_max])
    radius = scenario.vehicle.collision_radius
    grid = np.full((n_z, resolution), np.nan)
    x = np.zeros(STATE_SIZE)
    x[State.VY], x[State.VZ] = vy, vz
    for i, z in enumerate(zs):
        for k, y in enumerate(ys):
            x[State.Y], x[State.Z] = y, z
            if collision(x, table, radius, box)[0] != Hit.NONE.value:
                continue
            grid[i, k] = 1.0 if feasible(position_rows(controller, t, x, table)) else 0.0
    return FeasibilityMap(ys, zs, grid, table,
                          (arena.y_min, arena.y_max, arena.z_min, arena.z_max), radius)


def feasibility_grid(
    scenario: str | Scenario,
    velocity: tuple[float, float],
    gains: Sequence[tuple[float, float]],
    speed_scales: Sequence[float],
    resolution: int,
    t: float = 0.0,
    overrides: Sequence[str] = (),
) -> list[list[FeasibilityMap]]:
    """``maps[r][c]``: the map with gains ``gains[r]`` and speed scale ``speed_scales[c]``."""
    if not gains or not speed_scales:
        raise QuadcbfError("feasibility: give at least one (alpha, beta) pair and one speed scale")
    maps = []
    for alpha, beta in gains:
        resolved = scenario_for(scenario, alpha, beta, overrides)
        maps.append([feasibility_map(resolved, velocity, float(scale), resolution, t)
                     for scale in speed_scales])
    return maps
