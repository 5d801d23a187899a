"""One run end to end: resolve the scenario, fly it, measure it, and write it down.

This is the top of the chain scenario → simulator → controller → log → metrics; campaigns
and the CLI call it, nothing below calls back up.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadcbf.engine import run_flight
from quadcbf.engine_names import ENGINES
from quadcbf.errors import QuadcbfError
from quadcbf.results.log import RunLog
from quadcbf.results.metrics import Geometry
from quadcbf.results.metrics import compute_metrics
from quadcbf.results.metrics import shortest_path_metrics
from quadcbf.results.run_dir import run_record
from quadcbf.results.run_dir import write_run
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import build
from quadcbf.simulator import SimulationResult


@dataclass
class RunResult:
    """A flown scenario: the resolved scenario, the simulation and its metrics."""

    scenario: Scenario
    simulation: SimulationResult
    metrics: dict[str, Any]

    @property
    def engine(self) -> str:
        """The engine that flew it (``python`` or ``compiled``)."""
        return self.simulation.engine

    @property
    def log(self) -> RunLog:
        """The step log."""
        return self.simulation.log

    def write(
        self, out_dir: Path, force: bool = False, record: dict[str, Any] | None = None
    ) -> Path:
        """Write the run folder (log, metrics, resolved scenario, run record); ``record``
        adds keys to ``run.json`` (the CLI's ``argv`` and ``overrides``, a replay's
        source)."""
        rec = run_record(
            self.scenario.seed,
            self.scenario.controller.solver,
            str(self.simulation.outcome),
            {
                "collided_with": self.simulation.collided_with or None,
                "scenario": self.scenario.name,
                "engine": self.engine,
                **(record or {}),
            },
        )
        return write_run(
            out_dir, self.log, self.metrics, self.scenario.model_dump(mode="json"), rec, force
        )


def geometry_of(scenario: Scenario) -> Geometry:
    """The true geometry the metrics are measured against."""
    a = scenario.arena
    shapes = tuple(o.geometry() for o in scenario.obstacles)
    return Geometry(
        start=scenario.start,
        goal=scenario.goal,
        obstacle_radii=tuple(shape.bound for shape in shapes),
        obstacle_shapes=shapes,
        vehicle_radius=scenario.vehicle.collision_radius,
        arena=(a.y_min, a.y_max, a.z_min, a.z_max),
        goal_tolerance=scenario.goal_tolerance,
    )


def run(
    scenario: Scenario,
    progress: Callable[[float], None] | None = None,
    engine: str = "auto",
    obstacle_columns: bool = True,
) -> RunResult:
    """Fly ``scenario`` (its random field expanded with its seed) on ``engine`` (``auto``,
    ``python`` or ``compiled``: :mod:`quadcbf.engine`) and measure the flight.

    ``obstacle_columns=False``: the log keeps no per-obstacle columns (``obs_y``, ``obs_z``,
    ``h_obstacle``), for a flight whose log is not kept (a campaign trial's); the flight and
    its metrics are the same bit for bit, since the metrics are measured on the per-step
    true-geometry clearance the flight logs either way (``tests/test_scale_log.py``)."""
    if scenario.sensing is not None or scenario.plant is not None:
        # sensing, estimation and a mismatched plant: the sensed loop (python kernels)
        if engine == "compiled":
            raise QuadcbfError(
                "engine: the compiled engine does not fly scenarios with a sensing: or "
                "plant: block (use auto or python)"
            )
        from quadcbf.sensed import run_sensed

        return run_sensed(scenario, progress, obstacle_columns)
    resolved = resolve(scenario)
    setup = build(resolved)
    setup.simulator.obstacle_columns = obstacle_columns
    if resolved.sensor is not None:
        # a lidar between the truth and the controller: the python loop, a scanning stage
        if engine not in ("auto", "python"):
            raise QuadcbfError(
                "engine: the compiled engine does not fly scenarios with a sensor: block "
                "(use auto or python)" if engine == "compiled" else
                f"engine: unknown engine '{engine}' (use one of {', '.join(ENGINES)})"
            )
        from quadcbf.scanned import fly_scanned

        sim = fly_scanned(resolved, setup.simulator, progress)
    else:
        sim = run_flight(setup.simulator, resolved.start_state(), engine, progress)
    # the flight's collision check measured the per-step clearance on this same truth
    metrics = compute_metrics(
        sim.log, geometry_of(resolved), str(sim.outcome), logged_clearance=True
    )
    metrics["collided_with"] = sim.collided_with or None
    if metrics.get("collision"):
        # issue 8's avoidability oracle: searched for collisions only (safe flights pay nothing)
        from quadcbf.results.avoidability import collision_metrics

        metrics.update(collision_metrics(sim.log, resolved))
    metrics.update(planner_metrics(resolved, setup.controller.reference, metrics))
    if resolved.sensor is not None:
        from quadcbf.scanned import scan_metrics

        metrics.update(scan_metrics(sim.log, resolved.sensor))
    return RunResult(resolved, sim, metrics)


def planner_metrics(
    scenario: Scenario, reference: object, metrics: dict[str, Any]
) -> dict[str, Any]:
    """The planner's counters (``planner_*``; ``None`` without a planner) and, with a
    planner on an all-static field, the path length against the field's shortest (a grid
    search of ~0.1 s: not paid by the reactive runs of a campaign)."""
    from quadcbf.planning.planner import PLANNER_METRIC_KEYS
    from quadcbf.planning.planner import PlannedReference

    out: dict[str, Any] = {"planner_kind": scenario.planner_kind,
                           **dict.fromkeys(PLANNER_METRIC_KEYS)}
    if isinstance(reference, PlannedReference):
        out.update(reference.metrics())
    statics = [o for o in scenario.obstacles if o.motion is None or o.motion.kind == "static"]
    if isinstance(reference, PlannedReference) and len(statics) == len(scenario.obstacles):
        a = scenario.arena
        out.update(
            shortest_path_metrics(
                float(metrics["path_length_m"]),
                tuple(o.geometry() for o in statics),
                np.array([o.initial_position() for o in statics], dtype=float).reshape(-1, 2),
                (a.y_min, a.y_max, a.z_min, a.z_max),
                scenario.start,
                scenario.goal,
                scenario.vehicle.collision_radius,
            )
        )
    else:
        out.update({"shortest_path_m": None, "path_length_ratio": None})
    return out
