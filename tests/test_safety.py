"""Issue 8: the prioritised relaxation (rows in m/s², the nearest gives last, walls and
ground never give for a farther obstacle) and the re-solve cap that is not silent.

The rows are checked with this file's own formulas of the ground and disc barriers
(docs/maths.md), not with the kernels' rows."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.controllers import HierarchicalController
from quadcbf.kernels import position
from quadcbf.kernels.layout import MAX_RESOLVES
from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import QPStatus
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

SLOW = ["controller.position.cbf.alpha=0.5", "controller.position.cbf.beta=4"]
# a state found by a seeded search: 0.47 m above the ground's margin, falling at 2.1 m/s,
# a disc of radius 0.4 0.77 m away (farther than the ground) closing from above right
X = np.array([5.57989243, -1.97878559, 0.62214616, -2.08523074, 0.0, 0.0])
CENTRE = np.array([6.52461436, 1.54930974])
VELOCITY = np.array([-1.21650297, -1.19389336])
RADIUS = 0.4


def position_answer(relaxation: str) -> tuple[np.ndarray, HierarchicalController]:
    scenario = load_scenario("tuned", [*SLOW, f"controller.position.relaxation={relaxation}"])
    ctrl = HierarchicalController(scenario.controller, scenario.vehicle,
                                  make_reference(scenario), make_arena(scenario), scenario.rates)
    snap = ObstacleSnapshot(position=CENTRE[None], velocity=VELOCITY[None],
                            acceleration=np.zeros((1, 2)), radius=np.array([RADIUS]))
    ctrl.step(0.0, X, snap, part="position")
    a = np.array([ctrl.memory[Memory.ACCEL_Y], ctrl.memory[Memory.ACCEL_Z]])
    return a, ctrl


def shortfalls(a: np.ndarray, ctrl: HierarchicalController) -> tuple[float, float]:
    """``(ground, disc)``: m/s² by which ``a`` falls short of each barrier row."""
    alpha, beta = ctrl.params[Param.CBF_ALPHA], ctrl.params[Param.CBF_BETA]
    inflation = ctrl.params[Param.INFLATION]
    h_ground = X[2] - inflation
    ground = (-beta * X[3] - alpha * h_ground) - a[1]
    d = X[[0, 2]] - CENTRE
    w = X[[1, 3]] - VELOCITY
    R = RADIUS + inflation
    h = d @ d - R * R
    c = -2.0 * (w @ w) - beta * 2.0 * (d @ w) - alpha * h
    disc = (c - 2.0 * d @ a) / (2.0 * np.linalg.norm(d))
    return float(ground), float(disc)


def test_the_setup_is_a_conflict_with_the_nearer_ground() -> None:
    _, ctrl = position_answer("prioritised")
    d = np.linalg.norm(X[[0, 2]] - CENTRE) - RADIUS - ctrl.params[Param.INFLATION]
    assert X[2] - ctrl.params[Param.INFLATION] < d  # the ground is the nearer row
    assert ctrl.memory[Memory.POS_FALLBACK] == Fallback.RELAXED  # the QP is infeasible


def test_uniform_relaxation_gives_the_ground_away() -> None:
    """The v0.2 relaxation (one slack in h-units): the ground gives for the farther disc."""
    a, ctrl = position_answer("uniform")
    ground, _ = shortfalls(a, ctrl)
    assert ground > 0.5


def test_prioritised_relaxation_keeps_the_ground_and_logs_the_disc() -> None:
    a, ctrl = position_answer("prioritised")
    ground, disc = shortfalls(a, ctrl)
    assert ground <= 1e-8
    assert disc <= 1e-8
    # what gave is the left wall, 5.4 m away, whose slow-root row asks a_y >= β|ẏ| - αh
    alpha, beta = ctrl.params[Param.CBF_ALPHA], ctrl.params[Param.CBF_BETA]
    left = (-beta * X[1] - alpha * (X[0] - ctrl.params[Param.INFLATION])) - a[0]
    assert left > 0.1
    assert ctrl.memory[Memory.POS_RELAX_ROW] == 1  # rows: the disc, then left, right, ...
    assert ctrl.memory[Memory.POS_RELAX_MAX] == pytest.approx(left, rel=1e-6)
    # within the thrust and tilt bounds the kernel was given
    g = ctrl.params[Param.GRAVITY]
    assert -g - 1e-9 <= a[1] <= ctrl.params[Param.ACCEL_Z_MAX] + 1e-9
    assert abs(a[0]) <= ctrl.params[Param.TAN_MAX_TILT] * (a[1] + g) + 1e-9


def test_resolve_cap_goes_to_the_full_qp() -> None:
    """At the cap, an answer a left-out row refutes is not taken: every row is put back,
    the QP is solved again, and the step says so."""
    n_rows = 6
    G = np.tile(np.array([[0.0, 1.0]]), (n_rows, 1))
    c = np.zeros(n_rows)
    c[4] = 1.0  # left out, and refuted by a_z = 0
    keep = np.zeros(n_rows, dtype=np.int64)
    keep[0] = 1
    _, ctrl = position_answer("prioritised")
    memory = np.zeros(MEMORY_SIZE)
    position.start(memory, ctrl.params, ctrl.flags)
    memory[Memory.QP_FIRST] = 0.0
    memory[Memory.POS_RESOLVES] = MAX_RESOLVES
    qp_x = np.zeros(4)
    duals = np.zeros(4 + 16)
    kinds = np.zeros(16, dtype=np.int64)
    again = position.digest(
        QPStatus.OPTIMAL.value, X, np.zeros((0, 11)), memory, ctrl.params, ctrl.flags, n_rows,
        G, c, keep, qp_x, duals, 3, 4, kinds, kinds.copy(), kinds.copy(), kinds.copy(),
    )
    assert again
    assert keep.tolist() == [1] * n_rows
    assert memory[Memory.POS_FULL_QP] == 1.0
