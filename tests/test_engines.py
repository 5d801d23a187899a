"""The two engines (``python``: the step loop in Python; ``compiled``: the whole flight in
one compiled loop) fly v0.1.0's flights: every built-in scenario against the v0.1.0 logs
(``tests/fixtures/v0_1_0``, DAQP flights of the v0.1 code), python vs compiled bit for bit,
and DAQP on the python engine as v0.1.0 flew; seeded random fields and every controller
setting (compiled vs python bit for bit, vs DAQP to 1e-6 m); the engine switch and its
refusals; the CLI's ``--engine``; and the compiled engine's speed (printed, not asserted)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from quadcbf.cli import main
from quadcbf.controllers import HierarchicalController
from quadcbf.engine import run_flight
from quadcbf.engine import warm_up
from quadcbf.errors import QuadcbfError
from quadcbf.kernels import clock
from quadcbf.results.log import TIMING_COLUMNS
from quadcbf.runner import RunResult
from quadcbf.runner import run
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import build
from quadcbf.scenarios import builtin_names
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
from quadcbf.simulator import SimulationResult
from quadcbf.simulator import Simulator
from quadcbf.world import Obstacle
from quadcbf.world import ObstacleField

FIXTURES = Path(__file__).parent / "fixtures" / "v0_1_0"
FIXTURE_COLUMNS = ("t", "y", "vy", "z", "vz", "phi", "omega", "u1", "u2")
UNIFORM = "controller.position.relaxation=uniform"  # v0.2's relaxation (issue 8's opt-out)
REACTIVE = "planner.kind=none"  # the paper's controller (the trap built-ins fly a planner)
BRAKE = "controller.position.backup=brake"  # v0.1's fallback (issue 8's backup is the default)
FIXTURE_TOL = 1e-9  # m: the engines vs v0.1.0
POSITION_TOL = 1e-6  # m: the compiled solver vs DAQP on flights v0.1.0 never flew


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up()


@cache
def fixture(name: str) -> dict[str, Any]:
    with np.load(FIXTURES / f"{name}.npz", allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


@cache
def flight(name: str, engine: str, *overrides: str) -> RunResult:
    result = run(load_scenario(name, list(overrides)), engine=engine)
    assert result.engine == engine
    return result


def assert_identical(a: SimulationResult, b: SimulationResult) -> None:
    """The same flight bit for bit: outcome, end, every log column but the timings."""
    assert a.outcome == b.outcome and a.collided_with == b.collided_with
    assert a.t_end == b.t_end and len(a.log) == len(b.log)
    assert set(a.log.columns) == set(b.log.columns)
    for name in a.log.columns:
        if name in TIMING_COLUMNS:
            continue
        np.testing.assert_array_equal(a.log[name], b.log[name], err_msg=name)


def position_gap(a: SimulationResult, b: SimulationResult) -> float:
    assert len(a.log) == len(b.log)
    return float(max(np.max(np.abs(a.log["y"] - b.log["y"])),
                     np.max(np.abs(a.log["z"] - b.log["z"]))))


V0_1_0 = sorted(p.stem for p in FIXTURES.glob("*.npz"))  # the built-ins of v0.1.0


def test_every_v0_1_0_scenario_is_still_built_in() -> None:
    assert len(V0_1_0) == 9
    assert set(V0_1_0) <= set(builtin_names())


#: the built-ins both engines fly: all but those with a sensor: block (a lidar flight is the
#: python loop's only, tests/test_lidar_flights.py; checked below to be refused, not skipped)
BOTH_ENGINES = [name for name in builtin_names() if load_scenario(name).sensor is None]


def test_only_lidar_built_ins_are_left_to_one_engine() -> None:
    for name in sorted(set(builtin_names()) - set(BOTH_ENGINES)):
        scenario = load_scenario(name, ["duration=0.01"])
        assert scenario.sensor is not None
        with pytest.raises(QuadcbfError, match="sensor: block"):
            run(scenario, engine="compiled")
    assert set(V0_1_0) <= set(BOTH_ENGINES)


@pytest.mark.parametrize("name", BOTH_ENGINES)
def test_both_engines_fly_the_v0_1_0_flight(name: str) -> None:
    python, compiled = flight(name, "python", REACTIVE), flight(name, "compiled", REACTIVE)
    assert_identical(python.simulation, compiled.simulation)
    if name not in V0_1_0:  # a built-in added since (no v0.1.0 log to hold it to)
        return
    # issue 8 changed the default relaxation on purpose (the attitude layer re-weights its
    # relaxed rows in m/s²); `uniform` is the opt-out that flies v0.1.0's flights
    python = flight(name, "python", UNIFORM, BRAKE, REACTIVE)
    compiled = flight(name, "compiled", UNIFORM, BRAKE, REACTIVE)
    assert_identical(python.simulation, compiled.simulation)
    old = fixture(name)
    for result in (python, compiled):
        log = result.log
        assert str(result.simulation.outcome) == str(old["outcome"])
        assert len(log) == len(old["t"])
        np.testing.assert_array_equal(log["t"], old["t"])
        gap = max(np.max(np.abs(log["y"] - old["y"])), np.max(np.abs(log["z"] - old["z"])))
        assert gap <= FIXTURE_TOL, (result.engine, gap)
        for col in ("vy", "vz", "phi", "omega", "u1", "u2"):
            np.testing.assert_allclose(log[col], old[col], rtol=0, atol=1e-7,
                                       err_msg=f"{result.engine} {col}")


@pytest.mark.parametrize("name", V0_1_0)
def test_daqp_on_the_python_engine_is_v0_1_0(name: str) -> None:
    old = fixture(name)
    result = flight(name, "python", "controller.solver=daqp", UNIFORM, BRAKE, REACTIVE)
    assert str(result.simulation.outcome) == str(old["outcome"])
    assert len(result.log) == len(old["t"])
    for col in FIXTURE_COLUMNS:
        # bit for bit until the CLF row was written once for both layers (kernels/clf.py):
        # the attitude layer's V now rounds as the position layer's, and a flight drifts
        # from v0.1.0's by rounding only (measured: at most 2e-12 in any column)
        np.testing.assert_allclose(result.log[col], old[col], rtol=0, atol=1e-10, err_msg=col)


RANDOM_FIELDS = [
    ("dense6", ["random_obstacles={kind: dense, count: 14}", "seed=5", "duration=12"]),
    ("dense6", ["random_obstacles={kind: sparse, count: 12}", "seed=11", "duration=12"]),
    ("dynamic15", ["seed=2", "duration=10"]),  # collides, with relaxed position QPs
    ("dynamic15", ["seed=24", "duration=10", "random_obstacles.radius=[0.25, 0.5]"]),
    ("dynamic15", ["random_obstacles.count=30", "random_obstacles.radius=[0.2, 0.4]",
                   "seed=3", "duration=10"]),
]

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
    ["controller.position.cbf={alpha: 40, beta: 13}", "controller.position.max_tilt=0.3"],
    ["reference={kind: line, speed: 2.0}"],
    ["controller.position.lag_compensation=predictive"],  # issue 8: rows τ ahead
    ["controller.position.backup=escape", "controller.position.backup_gap=0.3"],
]
CASES = [(name, o) for name, o in RANDOM_FIELDS] + [
    # fifteen moving obstacles; with the defaults this flight relaxes position QPs and ends
    # in a collision
    ("dynamic15", [*o, "seed=2", "duration=10"]) for o in SETTINGS
]


@pytest.mark.parametrize(("name", "overrides"), CASES, ids=lambda o: (
    o if isinstance(o, str) else " ".join(o)[:60]
))
def test_fields_and_settings_fly_the_same_on_both_engines(
    name: str, overrides: list[str]
) -> None:
    scenario = load_scenario(name, [REACTIVE, *overrides])
    python, compiled = run(scenario, engine="python"), run(scenario, engine="compiled")
    assert_identical(python.simulation, compiled.simulation)
    # and DAQP, the oracle, flies the same flight to 1e-6 m
    daqp = run(load_scenario(name, [REACTIVE, *overrides, "controller.solver=daqp"]),
               engine="python")
    assert daqp.simulation.outcome == compiled.simulation.outcome
    assert position_gap(daqp.simulation, compiled.simulation) <= POSITION_TOL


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
    scenario = Scenario.model_validate({**data, "planner": {"kind": "none"}})
    compiled = run(scenario, engine="compiled")
    assert_identical(run(scenario, engine="python").simulation, compiled.simulation)
    daqp = scenario.model_copy(
        update={"controller": scenario.controller.model_copy(update={"solver": "daqp"})}
    )
    assert position_gap(run(daqp, engine="python").simulation, compiled.simulation) <= 1e-6


# ----------------------------------------------------------------------------------------
# the engine switch


class PythonMotion:
    """A motion model the kernels do not know (it asks a built-in one in Python)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, v, a = self.inner.state(t)
        return np.array(p), np.array(v), np.array(a)


class PythonReference:
    """A reference the kernels do not know (it asks a built-in one in Python)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.goal = inner.goal

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.inner.state(t)


def custom_simulator(
    name: str, motion: bool, reference: bool, overrides: tuple[str, ...] = ()
) -> tuple[Simulator, np.ndarray]:
    """The built-in flight ``name`` with its motions and/or its reference given as Python
    objects."""
    scenario = resolve(load_scenario(name, [REACTIVE, *overrides]))
    setup = build(scenario)
    field = setup.obstacles
    if motion:
        field = ObstacleField(
            [Obstacle(o.shape, PythonMotion(o.motion), o.name) for o in field.obstacles]
        )
    controller = setup.controller
    if reference:
        controller = HierarchicalController(
            scenario.controller, scenario.vehicle, PythonReference(make_reference(scenario)),
            make_arena(scenario), scenario.rates,
        )
    sim = setup.simulator
    custom = Simulator(sim.plant, sim.arena, field, controller, sim.rates, sim.duration,
                       sim.goal, sim.stop_at_goal)
    return custom, scenario.start_state()


def test_engine_choice_and_refusals() -> None:
    daqp = load_scenario("tuned", ["controller.solver=daqp", "duration=1"])
    with pytest.raises(QuadcbfError, match=r"^engine: .*goldfarb-idnani.*daqp"):
        run(daqp, engine="compiled")
    assert run(daqp, engine="auto").engine == "python"
    reactive = load_scenario("tuned", ["duration=1", REACTIVE])
    assert run(reactive, engine="auto").engine == "compiled"
    assert run(reactive).engine == "compiled"  # the default engine, auto
    # the default scenario flies the planner: an external reference, the python engine
    planned = load_scenario("tuned", ["duration=1"])
    assert run(planned).engine == "python"
    with pytest.raises(QuadcbfError, match=r"^engine: .*built-in reference"):
        run(planned, engine="compiled")
    for bad in ("bogus", "fast", "default", "", "Python"):
        with pytest.raises(QuadcbfError, match=r"^engine: unknown engine"):
            run(load_scenario("tuned", ["duration=1"]), engine=bad)


@pytest.mark.parametrize(("motion", "reference"), [(True, False), (False, True), (True, True)],
                         ids=["motion", "reference", "both"])
def test_custom_motion_or_reference_flies_on_the_python_engine(
    motion: bool, reference: bool
) -> None:
    name = "two_movers"  # moving obstacles, a set-point reference
    sim, x0 = custom_simulator(name, motion, reference)
    with pytest.raises(QuadcbfError, match=r"^engine: .*built-in"):
        run_flight(sim, x0, "compiled")
    chosen = run_flight(sim, x0, "auto")
    assert chosen.engine == "python"
    assert_identical(chosen, run_flight(sim, x0, "python"))
    # and it is the built-in flight, which the fixture holds
    assert_identical(chosen, flight(name, "compiled").simulation)
    np.testing.assert_allclose(chosen.log["y"], fixture(name)["y"], rtol=0, atol=FIXTURE_TOL)


def test_cli_engine_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["run", "tuned", "--engine", "compiled", "--set", REACTIVE,
                 "--out", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())
    assert record["engine"] == "compiled"
    with np.load(out / "log.npz") as data:
        np.testing.assert_array_equal(data["y"], flight("tuned", "compiled", REACTIVE).log["y"])
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "tuned", "--engine", "bogus", "--out", str(tmp_path / "bogus")])
    assert exit_info.value.code == 2
    assert "bogus" in capsys.readouterr().err
    assert not (tmp_path / "bogus").exists()


def test_cli_unknown_engine_is_one_line(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "quadcbf.cli", "run", "tuned", "--engine", "bogus",
         "--out", str(tmp_path / "bogus")],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("quadcbf: error:") and "engine" in lines[0]
    assert "bogus" in lines[0]


def test_log_is_complete_and_random_field_is_resolved() -> None:
    scenario = load_scenario("dynamic10", ["duration=2", REACTIVE])
    compiled = run(scenario, engine="compiled")
    log = compiled.log
    assert len(log) == 2001
    assert set(log.columns) == set(run(scenario, engine="python").log.columns)
    assert log["obs_y"].shape == (2001, len(resolve(scenario).obstacles))
    # timing columns: measured on x86-64 (the cycle counter), NaN elsewhere
    if clock.AVAILABLE:
        st = log["step_time"]
        assert np.all(np.isfinite(st)) and np.all(st > 0) and np.median(st) < 1e-3
        sp = log["solve_time_p"]
        assert np.all(np.isfinite(sp[log["position_updated"]]))
        assert np.all(np.isnan(sp[~log["position_updated"]]))


def untimed_flight(name: str, overrides: list[str]) -> tuple[SimulationResult, RunResult]:
    """The compiled flight with a controller that measures nothing, and the timed one."""
    scenario = load_scenario(name, [REACTIVE, *overrides])
    resolved = resolve(scenario)
    sim = build(resolved).simulator
    ctrl = HierarchicalController(
        resolved.controller, resolved.vehicle, make_reference(resolved), make_arena(resolved),
        resolved.rates, timing=False,
    )
    untimed = Simulator(sim.plant, sim.arena, sim.obstacles, ctrl, sim.rates, sim.duration,
                        sim.goal, sim.stop_at_goal)
    return run_flight(untimed, resolved.start_state(), "compiled"), run(scenario,
                                                                          engine="compiled")


def test_untimed_flight_is_the_same_flight() -> None:
    untimed, timed = untimed_flight("dynamic10", ["duration=2"])
    assert np.all(np.isnan(untimed.log["step_time"]))
    assert_identical(untimed, timed.simulation)


def test_untimed_flight_logs_no_solve_times() -> None:
    untimed, _timed = untimed_flight("dynamic10", ["duration=2"])
    log = untimed.log
    assert np.all(np.isnan(log["solve_time_o"]))
    assert np.all(np.isnan(log["solve_time_p"]))


def test_speed_of_a_campaign_trial(capsys: pytest.CaptureFixture[str]) -> None:
    """A 10 s flight with 15 moving obstacles, 100 Hz position / 1 kHz attitude loop (the
    campaign's trial). Measured and printed, never asserted."""
    scenarios = [
        load_scenario("dynamic15", ["duration=10", f"seed={s}", "random_obstacles.clearance=0.3",
                                    REACTIVE])
        for s in range(5)
    ]
    run(scenarios[0], engine="compiled")
    start = time.perf_counter()
    results = [run(s, engine="compiled") for s in scenarios]
    per_trial = (time.perf_counter() - start) / len(scenarios)
    ticks = sum(len(r.log) for r in results) / len(results)
    step = np.nanmedian(np.concatenate([r.log["step_time"] for r in results]))
    with capsys.disabled():
        print(
            f"\n[compiled engine] 10 s flight, 15 moving obstacles: {per_trial * 1e3:.1f} ms "
            f"per trial (run: resolve, fly, metrics) = {per_trial / ticks * 1e6:.2f} µs per "
            f"1 kHz tick; controller step median {step * 1e6:.2f} µs"
        )
