"""MuJoCo as an independent plant (skipped without the ``mujoco`` extra)."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.runner import run
from quadcbf.scenarios.loader import load_scenario
from quadcbf.scenarios.schema import PlantSpec
from quadcbf.sensed import run_sensed

pytest.importorskip("mujoco")

from quadcbf.mujoco_plant import MujocoPlant

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)


def test_mujoco_matches_the_rk4_plant_open_loop() -> None:
    quad = PlanarQuadrotor()
    dt = 0.001
    sim = MujocoPlant(quad.packed, dt)
    x = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    sim.reset(x)
    ours = x.copy()
    theirs = x.copy()
    hover = quad.hover_thrust
    for k in range(2000):  # 2 s of a thrust and moment sweep (roll to ~±0.4 rad)
        u = np.array([hover * (1.0 + 0.2 * np.sin(3.0 * k * dt)), 2e-5 * np.sin(5.0 * k * dt)])
        ours = quad.step(ours, u, dt)
        sim.step(theirs, float(u[0]), float(u[1]), 1)
    assert np.max(np.abs(ours - theirs)) < 1e-6, ours - theirs
    assert abs(ours[4]) > 0.05  # the sweep did roll the vehicle


def test_closed_loop_on_mujoco_reaches_the_goal_and_flies_our_flight() -> None:
    s = load_scenario("tuned", [REACTIVE])
    r = run_sensed(s.model_copy(update={"plant": PlantSpec(kind="mujoco")}))
    assert r.simulation.outcome == "goal_reached"
    assert r.metrics["min_clearance_m"] > 0
    ours = run(s, engine="python").log
    assert len(ours) == len(r.log)
    assert np.max(np.hypot(ours["y"] - r.log["y"], ours["z"] - r.log["z"])) < 1e-6
