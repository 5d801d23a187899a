"""Constraint selection (paper §IV's pruning) never changes the answer: the rows it leaves
out are inactive at the full QP's answer, a left-out row that would be violated is put
back, and flights with and without selection are the same."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.controllers import assembly as kernels
from quadcbf.controllers.position import PositionController
from quadcbf.runner import run
from quadcbf.scenarios import build, load_scenario, resolve
from quadcbf.world.obstacles import ObstacleSnapshot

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


@pytest.mark.parametrize(("name", "overrides"), FLIGHTS)
def test_selection_never_leaves_out_a_row_the_full_qp_needs(
    name: str, overrides: list[str]
) -> None:
    scenario = resolve(load_scenario(name, overrides))
    setup = build(scenario)
    pos = setup.controller.position
    assert pos.settings.selection
    full = PositionController(
        pos.settings.model_copy(update={"selection": False}),
        pos.vehicle,
        pos.reference,
        pos.arena,
        pos.solver,
    )
    stats = {"steps": 0, "left_out": 0, "resolves": 0, "worst": np.inf}
    original = pos.solve

    def checked(t: float, state: np.ndarray, obstacles: ObstacleSnapshot, rows=None):
        kept = rows.keep[: rows.count].copy()  # selection's choice, before verification
        a, diag = original(t, state, obstacles, rows)
        a_full, diag_full = full.solve(t, state, obstacles)
        # the same answer as the QP with every row
        np.testing.assert_allclose(a, a_full, rtol=0, atol=1e-9)
        assert diag.status == diag_full.status and diag.fallback == diag_full.fallback
        if diag.fallback == 0 and diag.resolves == 0:
            out = ~kept
            if out.any():
                slack = rows.G[: rows.count][out] @ a_full - rows.c[: rows.count][out]
                # every left-out row holds strictly at the full answer: it is inactive
                assert slack.min() > 0.0, slack.min()
                stats["worst"] = min(stats["worst"], float(slack.min()))
            stats["left_out"] += int(out.sum())
        stats["steps"] += 1
        stats["resolves"] += diag.resolves
        return a, diag

    pos.solve = checked  # type: ignore[method-assign]
    setup.simulator.run(scenario.start_state())
    assert stats["steps"] > 300
    assert stats["left_out"] > stats["steps"], "selection left nothing out: nothing tested"


def test_a_left_out_row_that_the_answer_violates_is_put_back() -> None:
    """Force selection to leave out every row: the verification must find the violated
    ones, re-solve, and return the full answer."""
    scenario = resolve(load_scenario("tuned"))
    pos = build(scenario).controller.position
    state = np.array([2.0, 1.5, 2.2, 1.5, 0.0, 0.0])  # flying at obstacle 0
    snap = build(scenario).obstacles.at(0.0)
    full = PositionController(
        pos.settings.model_copy(update={"selection": False}),
        pos.vehicle,
        pos.reference,
        pos.arena,
        pos.solver,
    )
    a_full, d_full = full.solve(0.0, state, snap)
    assert any(n.startswith("obstacle") for n in d_full.active), d_full.active
    rows = pos.fill_rows(state, snap)
    rows.keep[: rows.count] = False
    a, diag = pos.solve(0.0, state, snap, rows)
    assert diag.resolves >= 1
    np.testing.assert_allclose(a, a_full, atol=1e-9)


@pytest.mark.parametrize("name", ["dense12", "dynamic15", "crossing"])
def test_flights_with_and_without_selection_are_the_same(name: str) -> None:
    on = run(load_scenario(name)).log
    off = run(load_scenario(name, ["controller.position.selection=false"])).log
    assert len(on) == len(off)
    for col in ("y", "z", "phi", "u1", "u2"):
        np.testing.assert_allclose(on[col], off[col], rtol=0, atol=1e-9, err_msg=col)


def test_the_kernel_rows_equal_the_numpy_certificates() -> None:
    """The compiled rows are the readable certificates' rows (the reference)."""
    scenario = resolve(load_scenario("dynamic15"))
    setup = build(scenario)
    pos = setup.controller.position
    rng = np.random.default_rng(0)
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
        rows = pos.fill_rows(state, snap)
        ref = pos.barriers(np.array([state[0], state[2]]), np.array([state[1], state[3]]), snap)
        assert rows.count == ref.count
        np.testing.assert_allclose(rows.G[: rows.count], ref.G, rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(rows.c[: rows.count], ref.c, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(rows.h[: rows.count], ref.h, rtol=1e-12, atol=1e-12)
    _ = kernels  # the module under test
