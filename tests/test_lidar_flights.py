"""Lidar flights (issue 13): the scenario ``sensor:`` block, refused when meaningless; no block
flies today's flight; the controller sees only the scan's discs (a hidden obstacle is not in
its table, and its barrier values are those of the points a replayed scan returns); seeded
flights repeat bit for bit; the built-in ``forest_lidar`` reaches its goal on the true
geometry; the compiled engine refuses a lidar flight."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import flown
from quadcbf.engine import run_flight
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.barriers import shape_gap
from quadcbf.kernels.layout import Param
from quadcbf.results.log import TIMING_COLUMNS
from quadcbf.runner import run
from quadcbf.scanned import ScanningController
from quadcbf.scanned import make_lidar
from quadcbf.scanned import scan_heading
from quadcbf.scenarios import build
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.loader import validate
from quadcbf.scenarios.schema import MAX_BEAMS
from quadcbf.simulator import Simulator

LIDAR = "sensor={kind: lidar}"


@pytest.mark.parametrize(("override", "field"), [
    ("sensor={kind: radar}", "sensor.kind"),
    ("sensor={beams: 10}", "sensor.kind"),
    ("sensor={kind: lidar, fov_rad: 0.0}", "sensor.fov_rad"),
    ("sensor={kind: lidar, fov_rad: 6.3}", "sensor.fov_rad"),
    ("sensor={kind: lidar, beams: 0}", "sensor.beams"),
    (f"sensor={{kind: lidar, beams: {MAX_BEAMS + 1}}}", "sensor.beams"),
    ("sensor={kind: lidar, beams: 2.5}", "sensor.beams"),
    ("sensor={kind: lidar, max_range_m: 0.0}", "sensor.max_range_m"),
    ("sensor={kind: lidar, max_range_m: .inf}", "sensor.max_range_m"),
    ("sensor={kind: lidar, rate_hz: -1.0}", "sensor.rate_hz"),
    ("sensor={kind: lidar, range_noise_m: -0.01}", "sensor.range_noise_m"),
    ("sensor={kind: lidar, point_radius_m: 0.0}", "sensor.point_radius_m"),
    ("sensor={kind: lidar, heading: up}", "sensor.heading"),
    ("sensor={kind: lidar, heading: .nan}", "sensor.heading"),
    ("sensor={kind: lidar, colour: red}", "sensor.colour"),
])
def test_meaningless_sensor_blocks_are_refused_naming_the_field(override: str, field: str) -> None:
    with pytest.raises(QuadcbfError) as refused:
        load_scenario("dense6", [override])
    message = str(refused.value)
    assert "\n" not in message and message.startswith(field), message


@pytest.mark.parametrize("other", ["sensing={}", "plant={}", "planner.kind=grid_astar"])
def test_a_sensor_block_refuses_what_would_show_the_truth(other: str) -> None:
    with pytest.raises(QuadcbfError, match=r"^sensor: "):
        load_scenario("dense6", [LIDAR, other])


def test_cli_refuses_a_bad_sensor_block_in_one_line() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "quadcbf.cli", "run", "dense6", "--set", "sensor.beams=0"],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "sensor" in done.stderr
    assert "Traceback" not in done.stderr


def test_no_sensor_block_is_todays_flight_and_todays_scenario() -> None:
    scenario = load_scenario("dense6", ["duration=3"])
    assert scenario.sensor is None
    # the dump (run folders' scenario.yaml, campaign trial identities) has no new key
    assert "sensor" not in scenario.model_dump(mode="json")
    resolved = resolve(scenario)
    direct = run_flight(build(resolved).simulator, resolved.start_state(), "python")
    routed = run(scenario, engine="python").simulation
    assert routed.outcome == direct.outcome and len(routed.log) == len(direct.log)
    assert set(routed.log.columns) == set(direct.log.columns)
    for name in direct.log.columns:
        if name not in TIMING_COLUMNS:
            np.testing.assert_array_equal(routed.log[name], direct.log[name], err_msg=name)
    # a block, once given, is kept in the dump and reads back as itself
    with_lidar = load_scenario("dense6", [LIDAR, "sensor.heading=0.5"])
    assert validate(with_lidar.model_dump(mode="json")) == with_lidar


def hidden_scene(duration: float, noise: float = 0.0) -> list[str]:
    """A 90° lidar looking along +y at a disc that hides a smaller one right behind it."""
    return [
        "arena={y_min: 0.0, y_max: 10.0, z_min: 0.0, z_max: 10.0}",
        "start=[1.0, 5.0]", "goal=[9.0, 5.0]", "random_obstacles=null", "planner.kind=none",
        "obstacles=[{radius: 0.5, position: [3.5, 5.0]}, {radius: 0.3, position: [6.0, 5.0]}]",
        f"sensor={{kind: lidar, fov_rad: {math.pi / 2}, beams: 91, max_range_m: 20.0, "
        f"rate_hz: 20.0, range_noise_m: {noise}, point_radius_m: 0.05, heading: 0.0}}",
        f"duration={duration}",
    ]


def scanning_flight(overrides: list[str]) -> tuple[ScanningController, Simulator]:
    scenario = resolve(load_scenario("dense6", overrides))
    setup = build(scenario)
    sim = setup.simulator
    a = scenario.arena
    assert scenario.sensor is not None
    scanning = ScanningController(setup.controller, scenario.sensor, scenario.seed,
                                  (a.y_min, a.y_max, a.z_min, a.z_max), len(sim.obstacles), 0.0)
    flight = Simulator(sim.plant, sim.arena, sim.obstacles, scanning, sim.rates, sim.duration,
                       sim.goal, sim.stop_at_goal)
    return scanning, flight


def test_an_obstacle_hidden_behind_another_is_not_in_the_controllers_table() -> None:
    scanning, flight = scanning_flight(hidden_scene(0.02))
    capacity = scanning.inner.capacity
    flight.run(np.array([1.0, 0.0, 5.0, 0.0, 0.0, 0.0]))
    truth = flight.obstacles.at(0.0).table
    seen = scanning.view.position
    assert len(seen) == 91  # every beam hits the front disc or a side of the arena
    front = np.array([abs(shape_gap(p[0], p[1], truth, 0, 0.0)) < 1e-9 for p in seen])
    sides = np.array([min(p[0], 10.0 - p[0], p[1], 10.0 - p[1]) < 1e-9 for p in seen])
    assert front.sum() > 5 and np.all(front | sides)
    # brute force: no point lies on the hidden disc (nor within 2 m of its centre)
    assert np.min(np.hypot(seen[:, 0] - 6.0, seen[:, 1] - 5.0)) > 2.0
    assert scanning.inner.capacity == capacity  # sized for the beams once, never grown


def test_the_controller_saw_exactly_the_replayed_scans() -> None:
    overrides = hidden_scene(1.0, noise=0.02)
    overrides[-2] = overrides[-2].replace("heading: 0.0", "heading: velocity")
    result = run(load_scenario("dense6", overrides))
    log, scenario = result.log, result.scenario
    spec = scenario.sensor
    assert spec is not None
    lidar = make_lidar(spec, scenario.seed)  # an independent lidar, re-seeded the same way
    table = build(scenario).obstacles.at(0.0).table
    inflation = float(build(scenario).controller.params[Param.INFLATION])
    scans = np.flatnonzero(log["lidar_scan"])
    np.testing.assert_array_equal(scans, np.arange(len(scans)) * 50)  # 20 Hz at 1 kHz
    heading = 0.0
    latest = np.zeros((0, 2))
    for k in range(len(log)):
        state = np.array([log[c][k] for c in ("y", "vy", "z", "vz", "phi", "omega")])
        if log["lidar_scan"][k]:
            heading = scan_heading(spec, state, heading)
            latest = lidar.scan((state[0], state[2]), table, heading, (0.0, 10.0, 0.0, 10.0))
        assert log["lidar_points"][k] == len(latest)
        h = (state[0] - latest[:, 0]) ** 2 + (state[2] - latest[:, 1]) ** 2 - (
            spec.point_radius_m + inflation) ** 2
        assert log["h_points_min"][k] == pytest.approx(h.min(), rel=1e-9, abs=1e-12)
    # the controller has no barrier on a true obstacle: its values there are NaN
    assert np.all(np.isnan(log["h_obstacle"]))
    assert np.all(np.isfinite(log["h_wall"]))


def test_a_lidar_flight_repeats_bit_for_bit() -> None:
    runs = [run(load_scenario("forest_lidar", ["duration=1.5"])) for _ in range(2)]
    a, b = (r.simulation for r in runs)
    assert a.outcome == b.outcome and len(a.log) == len(b.log)
    assert {"lidar_scan", "lidar_points", "h_points_min"} <= set(a.log.columns)
    for name in a.log.columns:
        if name not in TIMING_COLUMNS:
            assert a.log[name].tobytes() == b.log[name].tobytes(), name
    # and the range noise matters: without it the same field gives another flight
    quiet = run(load_scenario("forest_lidar", ["duration=1.5", "sensor.range_noise_m=0.0"]))
    assert not np.array_equal(quiet.log["h_points_min"], a.log["h_points_min"])


def test_the_compiled_engine_refuses_a_lidar_flight() -> None:
    scenario = load_scenario("forest_lidar", ["duration=0.1"])
    with pytest.raises(QuadcbfError, match=r"^engine: the compiled engine does not fly .*sensor"):
        run(scenario, engine="compiled")
    with pytest.raises(QuadcbfError, match=r"^engine: unknown engine"):
        run(scenario, engine="fast")
    assert run(scenario, engine="python").engine == "python"


def test_forest_lidar_reaches_the_goal_collision_free_on_the_true_geometry() -> None:
    scenario = resolve(load_scenario("forest_lidar"))
    assert len(scenario.obstacles) == 2000 and scenario.sensor is not None
    result = flown("forest_lidar")
    m = result.metrics
    assert m["outcome"] == "goal_reached" and not m["collision"]
    # the true geometry: every tree's disc against the vehicle's at every logged step
    p = np.column_stack([result.log["y"], result.log["z"]])
    centres = np.array([o.initial_position() for o in scenario.obstacles])
    radii = np.array([o.bounding_radius for o in scenario.obstacles])
    gap = min(float(np.min(np.hypot(*(p - c).T) - r)) for c, r in zip(centres, radii, strict=True))
    gap -= scenario.vehicle.collision_radius
    assert gap > 0.0 and m["min_clearance_all_m"] == pytest.approx(gap, abs=1e-9)
    assert gap < 0.5  # the trees mattered: it passed close to some
    assert 0 < m["lidar_points_max"] <= scenario.sensor.beams
    assert m["lidar_closed_range_m"] >= scenario.sensor.max_range_m
    assert m["position_emergency"] == 0 and m["attitude_emergency"] == 0
