"""The compiled fast path flies the default path's flights: every built-in scenario, seeded
random fields and every controller setting, compared step by step on the full log; it
refuses what it does not implement; and its speed is measured (printed, not asserted)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest

from conftest import flown
from quadcbf.errors import QuadcbfError
from quadcbf.fast import check_supported, fly_fast, run_fast, warm_up
from quadcbf.fast import flight as fast_flight
from quadcbf.results.log import TIMING_COLUMNS
from quadcbf.runner import RunResult, run
from quadcbf.scenarios import Scenario, builtin_names, load_scenario, resolve

POSITION_TOL = 1e-6  # m, at every logged step
COUNTS = (
    "position_solves", "position_qp_failures", "position_relaxed", "position_emergency",
    "attitude_solves", "attitude_qp_failures", "attitude_emergency", "saturated_steps",
    "collision", "goal_reached",
)


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up()


def assert_same_flight(default: RunResult, fast: RunResult) -> float:
    """Same outcome, length and counts; positions within 1e-6 m at every step; every other
    column close. Returns the largest position difference."""
    a, b = default.log, fast.log
    assert fast.simulation.outcome == default.simulation.outcome
    assert fast.simulation.collided_with == default.simulation.collided_with
    assert len(b) == len(a)
    assert fast.simulation.t_end == default.simulation.t_end
    dp = float(max(np.max(np.abs(a["y"] - b["y"])), np.max(np.abs(a["z"] - b["z"]))))
    assert dp <= POSITION_TOL, dp
    for name in a.columns:
        if name in TIMING_COLUMNS:
            continue
        x, y = a[name], b[name]
        assert x.shape == y.shape, name
        if x.dtype.kind == "f":
            np.testing.assert_allclose(y, x, rtol=1e-6, atol=1e-6, equal_nan=True, err_msg=name)
        elif name == "n_active_p":  # decided by the multipliers of two different solvers
            assert np.mean(x != y) <= 1e-3, name
        else:
            np.testing.assert_array_equal(y, x, err_msg=name)
    for key in COUNTS:
        assert fast.metrics[key] == default.metrics[key], key
    for key, value in default.metrics.items():
        if key.endswith("_us") or key == "control_period_time_p50_us":
            continue
        other = fast.metrics[key]
        if isinstance(value, float):
            assert other == pytest.approx(value, rel=1e-6, abs=1e-6), key
        else:
            assert other == value, key
    return dp


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_scenarios_fly_the_same(name: str) -> None:
    default = flown(name)
    fast = run_fast(load_scenario(name))
    assert fast.scenario == default.scenario
    assert_same_flight(default, fast)


RANDOM_FIELDS = [
    ("dense6", ["random_obstacles={kind: dense, count: 14}", "seed=5", "duration=12"]),
    ("dense6", ["random_obstacles={kind: sparse, count: 12}", "seed=11", "duration=12"]),
    ("dynamic15", ["seed=2", "duration=10"]),  # collides, with relaxed position QPs
    ("dynamic15", ["seed=24", "duration=10", "random_obstacles.radius=[0.25, 0.5]"]),
    ("dynamic15", ["random_obstacles.count=30", "random_obstacles.radius=[0.2, 0.4]",
                   "seed=3", "duration=10"]),
]


@pytest.mark.parametrize(("name", "overrides"), RANDOM_FIELDS)
def test_random_fields_fly_the_same(name: str, overrides: list[str]) -> None:
    scenario = load_scenario(name, overrides)
    assert_same_flight(run(scenario), run_fast(scenario))


SETTINGS = [
    ["controller.position.selection=false"],
    ["controller.position.selection_horizon=0.1"],
    ["controller.position.cbf_slack=separate"],
    ["controller.position.cbf_slack=shared"],
    ["controller.position.clf_slack=quadratic"],
    ["controller.position.obstacle_barrier=time_invariant"],
    ["controller.position.obstacle_barrier=none"],
    ["controller.position.wall_barrier=false"],
    ["controller.thrust_mapping=norm"],
    ["vehicle.thrust_to_weight=null"],
    ["vehicle.thrust_to_weight=1.3", "vehicle.radius=0.15"],
    ["controller.attitude.obstacle_barrier=false"],
    ["controller.attitude.tilt_barrier=false"],
    ["rates.plant_substeps=3", "rates.position=50", "rates.attitude=500"],
    ["stop_at_goal=false"],
    # aggressive gains, tight tilt: 50 relaxed position QPs on this flight (at 0.2 rad the
    # QPs sit on the feasibility edge and rounding flips their status: see the docs)
    ["controller.position.cbf={alpha: 40, beta: 13}", "controller.position.max_tilt=0.3"],
    ["reference={kind: line, speed: 2.0}"],
]


@pytest.mark.parametrize("overrides", SETTINGS, ids=lambda o: " ".join(o)[:60])
def test_every_setting_flies_the_same(overrides: list[str]) -> None:
    # fifteen moving obstacles; with the defaults this flight relaxes 127 position QPs
    # and ends in a collision
    scenario = load_scenario("dynamic15", [*overrides, "seed=2", "duration=10"])
    assert_same_flight(run(scenario), run_fast(scenario))


def test_waypoint_and_sinusoid_motions_fly_the_same() -> None:
    data: dict[str, Any] = {
        "duration": 8.0,
        "start": (1.0, 5.0),
        "goal": (9.0, 5.0),
        "obstacles": [
            {"radius": 0.5, "motion": {"kind": "waypoints", "points": [(4, 2), (4, 8), (6, 8)],
                                       "speed": 1.5, "loop": True}},
            {"radius": 0.4, "motion": {"kind": "waypoints", "points": [(6, 7), (6, 3)],
                                       "speed": 0.8, "loop": False}},
            {"radius": 0.4, "motion": {"kind": "waypoints", "points": [(7, 1), (7, 1)],
                                       "speed": 0.8}},
            {"radius": 0.5, "motion": {"kind": "sinusoid", "center": (5, 5),
                                       "amplitude": (0.0, 2.5), "omega": (0.0, 0.9),
                                       "phase": (0.0, 1.0)}},
            {"radius": 0.3, "motion": {"kind": "constant_velocity", "position": (8, 9),
                                       "velocity": (-0.3, -0.5), "t0": 1.0}},
        ],
    }
    scenario = Scenario.model_validate(data)
    assert_same_flight(run(scenario), run_fast(scenario))


def test_unsupported_settings_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = load_scenario("tuned", ["controller.solver=quadprog"])
    with pytest.raises(QuadcbfError, match=r"controller\.solver"):
        run_fast(scenario)
    # a setting added to the schema later is refused unless it has its default value
    known = dict(fast_flight.KNOWN_FIELDS)
    key = ("controller", "position")
    known[key] = known[key] - {"safety_margin"}
    monkeypatch.setattr(fast_flight, "KNOWN_FIELDS", known)
    check_supported(load_scenario("tuned"))
    with pytest.raises(QuadcbfError, match=r"controller\.position\.safety_margin"):
        check_supported(load_scenario("tuned", ["controller.position.safety_margin=0.1"]))
    # so is a value a known setting may take later
    tuned = load_scenario("tuned")
    odd = tuned.model_copy(
        update={"controller": tuned.controller.model_copy(update={"thrust_mapping": "cubic"})}
    )
    with pytest.raises(QuadcbfError, match=r"controller\.thrust_mapping.*cubic"):
        run_fast(odd)


def test_log_is_complete_and_random_field_is_resolved() -> None:
    scenario = load_scenario("dynamic10", ["duration=2"])
    sim = fly_fast(scenario)
    default = resolve(scenario)
    assert len(sim.log) == 2001
    assert set(sim.log.columns) == set(flown("tuned").log.columns)
    assert sim.log["obs_y"].shape == (2001, len(default.obstacles))
    # timing columns: measured on x86-64 (the cycle counter), NaN elsewhere
    if fast_flight.clock.AVAILABLE:
        st = sim.log["step_time"]
        assert np.all(np.isfinite(st)) and np.all(st > 0) and np.median(st) < 1e-3
        sp = sim.log["solve_time_p"]
        assert np.all(np.isfinite(sp[sim.log["position_updated"]]))
        assert np.all(np.isnan(sp[~sim.log["position_updated"]]))
    untimed = fly_fast(scenario, timing=False)
    assert np.all(np.isnan(untimed.log["step_time"]))
    np.testing.assert_array_equal(untimed.log["y"], sim.log["y"])


def test_speed_of_a_campaign_trial(capsys: pytest.CaptureFixture[str]) -> None:
    """A 10 s flight with 15 moving obstacles, 100 Hz position / 1 kHz attitude loop (the
    campaign's trial). Measured and printed, never asserted."""
    scenarios = [
        load_scenario("dynamic15", ["duration=10", f"seed={s}", "random_obstacles.clearance=0.3"])
        for s in range(10)
    ]
    run_fast(scenarios[0])
    start = time.perf_counter()
    results = [run_fast(s) for s in scenarios]
    per_trial = (time.perf_counter() - start) / len(scenarios)
    ticks = sum(len(r.log) for r in results) / len(results)
    step = np.median(np.concatenate([r.log["step_time"] for r in results]))
    with capsys.disabled():
        print(
            f"\n[fast path] 10 s flight, 15 moving obstacles: {per_trial * 1e3:.1f} ms per "
            f"trial (run_fast: resolve, fly, metrics) = {per_trial / ticks * 1e6:.2f} µs per "
            f"1 kHz tick; controller step median {step * 1e6:.2f} µs; 1000 trials on 2 "
            f"cores ≈ {1000 * per_trial / 2:.0f} s"
        )
