"""Constraint selection (paper §IV's pruning) never changes the answer: the rows it leaves
out are inactive at the full QP's answer, a left-out row that would be violated is put
back, flights with and without selection are the same, and the kernel's rows are the NumPy
certificates' rows (``tests/oracle``)."""

from __future__ import annotations

import numpy as np
import pytest

from kernel_buffers import backend_solve
from kernel_buffers import compiled_solve
from kernel_buffers import drive
from kernel_buffers import regions
from oracle.qp import PositionQP
from quadcbf.controllers import HierarchicalController
from quadcbf.kernels.barriers import barrier_rows
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import StepPart
from quadcbf.qp import COMPILED
from quadcbf.runner import run
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import build
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)

SOLVERS = [COMPILED, "daqp"]
FLIGHTS = [
    ("dense12", []),
    ("dynamic15", []),
    ("two_movers", []),
    # a crowded field: 100 small moving obstacles
    (
        "dynamic15",
        [
            "random_obstacles.count=100",
            "random_obstacles.radius=[0.06, 0.12]",
            "random_obstacles.clearance=0.3",
            "duration=8",
        ],
    ),
]


def controller(scenario: Scenario, solver: str, selection: bool) -> HierarchicalController:
    settings = scenario.controller.model_copy(update={
        "solver": solver,
        "position": scenario.controller.position.model_copy(update={"selection": selection}),
    })
    return HierarchicalController(settings, scenario.vehicle, make_reference(scenario),
                                  make_arena(scenario), scenario.rates)


def kernel_rows(
    ctrl: HierarchicalController, x: np.ndarray, snap: ObstacleSnapshot
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(G, c, h, keep)`` of the kernel at ``x`` with the controller's present guess of
    the answer's size (what its next step will select)."""
    n = snap.count + 4
    G, c, h = np.zeros((n, 2)), np.zeros(n), np.zeros(n)
    keep = np.zeros(n, dtype=np.int64)
    k = barrier_rows(x, snap.table, ctrl.params, ctrl.flags, ctrl.memory[Memory.ACCEL_GUESS],
                     G, c, h, keep)
    return G[:k], c[:k], h[:k], keep[:k].astype(bool)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize(("name", "overrides"), FLIGHTS)
def test_selection_never_leaves_out_a_row_the_full_qp_needs(
    name: str, overrides: list[str], solver: str
) -> None:
    scenario = resolve(load_scenario(name, [REACTIVE, *overrides]))
    assert scenario.controller.position.selection
    field = build(scenario).obstacles
    log = run(scenario, engine="compiled").log  # the recorded states
    selecting = controller(scenario, solver, True)
    full = controller(scenario, solver, False)
    stats = {"steps": 0, "left_out": 0, "resolves": 0}
    columns = [log[c] for c in ("y", "vy", "z", "vz", "phi", "omega")]
    for k in np.flatnonzero(log["position_updated"]):
        t = float(log["t"][k])
        x = np.array([col[k] for col in columns])
        snap = field.at(t)
        G, c, _h, kept = kernel_rows(selecting, x, snap)  # selection's choice, before checks
        cmd = selecting.step(t, x, snap, part="position")
        ref = full.step(t, x, snap, part="position")
        diag, diag_full = cmd.position, ref.position
        assert diag_full.rows_in_qp == diag_full.rows_total == len(c)
        # the same answer as the QP with every row
        np.testing.assert_allclose(cmd.a, ref.a, rtol=0, atol=1e-9)
        assert diag.status == diag_full.status and diag.fallback == diag_full.fallback
        if diag.fallback == 0 and diag.resolves == 0:
            out = ~kept
            if out.any():
                slack = G[out] @ ref.a - c[out]
                # every left-out row holds strictly at the full answer: it is inactive
                assert slack.min() > 0.0, slack.min()
            assert diag.rows_in_qp == int(kept.sum())
            stats["left_out"] += int(out.sum())
        stats["steps"] += 1
        stats["resolves"] += diag.resolves
    assert stats["steps"] > 300
    assert stats["left_out"] > stats["steps"], "selection left nothing out: nothing tested"


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_left_out_row_that_the_answer_violates_is_put_back(solver: str) -> None:
    """Force selection to leave out every row: the verification must find the violated
    ones, re-solve, and return the full answer."""
    scenario = resolve(load_scenario("tuned", [REACTIVE]))
    state = np.array([2.0, 1.5, 2.2, 1.5, 0.0, 0.0])  # flying at obstacle 0
    snap = build(scenario).obstacles.at(0.0)
    ref = controller(scenario, solver, False).step(0.0, state, snap, part="position")
    assert any(n.startswith("obstacle") for n in ref.position.active), ref.position.active

    def leave_out_everything(ctrl: HierarchicalController) -> None:
        regions(ctrl).rows_keep[:] = 0

    selecting = controller(scenario, solver, True)
    solve = compiled_solve if solver == COMPILED else backend_solve(solver)
    assert drive(selecting, 0.0, state, snap, solve, StepPart.POSITION,
                 edit=leave_out_everything) == 0
    memory = selecting.memory
    assert memory[Memory.POS_RESOLVES] >= 1
    assert memory[Memory.POS_ROWS_IN_QP] >= 1  # rows were put back
    a = memory[Memory.ACCEL_Y : Memory.ACCEL_Z + 1]
    np.testing.assert_allclose(a, ref.a, rtol=0, atol=1e-9)
    # and without the check the answer would have been another one
    blind = controller(scenario, solver, True)
    seen: list[int] = []
    drive(blind, 0.0, state, snap, solve, StepPart.POSITION, edit=leave_out_everything,
          seen=lambda phase, qp: seen.append(qp.m))
    assert seen[0] == 3  # the first QP had no barrier row at all
    assert len(seen) >= 2  # and was solved again


@pytest.mark.parametrize("engine", ["compiled", "python"])
@pytest.mark.parametrize("name", ["dense12", "dynamic15", "crossing"])
def test_flights_with_and_without_selection_are_the_same(name: str, engine: str) -> None:
    extra = [] if engine == "compiled" else ["controller.solver=daqp"]
    on = run(load_scenario(name, [REACTIVE, *extra]), engine=engine)
    off = run(load_scenario(name, [REACTIVE, *extra, "controller.position.selection=false"]),
              engine=engine)
    assert on.engine == off.engine == engine
    assert on.simulation.outcome == off.simulation.outcome
    assert len(on.log) == len(off.log)
    for col in ("y", "z", "phi", "u1", "u2"):
        np.testing.assert_allclose(on.log[col], off.log[col], rtol=0, atol=1e-9, err_msg=col)


@pytest.mark.parametrize(
    "overrides",
    [[], ["controller.position.obstacle_barrier=time_invariant"],
     ["controller.position.wall_barrier=false"], ["controller.position.selection=false"]],
    ids=["time_varying", "time_invariant", "no_walls", "no_selection"],
)
def test_the_kernel_rows_equal_the_numpy_certificates(overrides: list[str]) -> None:
    """The compiled rows are the readable certificates' rows (the reference)."""
    scenario = resolve(load_scenario("dynamic15", [REACTIVE, *overrides]))
    setup = build(scenario)
    ctrl = setup.controller
    oracle = PositionQP(scenario.controller.position, scenario.vehicle, setup.arena)
    rng = np.random.default_rng(0)
    kept = 0
    for _ in range(200):
        state = np.array(
            [
                rng.uniform(0.5, 9.5),
                rng.normal(),
                rng.uniform(0.5, 9.5),
                rng.normal(),
                rng.normal(0, 0.3),
                rng.normal(),
            ]
        )
        snap = setup.obstacles.at(float(rng.uniform(0, 20)))
        G, c, h, keep = kernel_rows(ctrl, state, snap)
        ref = oracle.barriers(np.array([state[0], state[2]]), np.array([state[1], state[3]]),
                              snap)
        assert len(c) == ref.count
        np.testing.assert_allclose(G, ref.G, rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(c, ref.c, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(h, ref.h, rtol=1e-12, atol=1e-12)
        kept += int(keep.sum())
        if not scenario.controller.position.selection:
            assert keep.all()
    assert kept > 0
