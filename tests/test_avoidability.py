"""The avoidability oracle (issue 8, item 5): validated on collisions built to be avoidable
and unavoidable, and its search checked against an independent brute force."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.results.avoidability import Family
from quadcbf.results.avoidability import Oracle
from quadcbf.results.avoidability import assess
from quadcbf.results.avoidability import assess_run
from quadcbf.runner import run
from quadcbf.scenarios.builder import make_obstacles
from quadcbf.scenarios.loader import validate
from quadcbf.world.geometry import gaps


def _static_hit() -> dict:
    # the nominal controller (no obstacle barrier) flies straight into a static disc from
    # 3.5 m away: swerving or stopping any time before is easy
    return {
        "name": "avoidable",
        "start": [1.0, 5.0],
        "goal": [9.0, 5.0],
        "duration": 20.0,
        "obstacles": [{"radius": 0.5, "motion": {"kind": "static", "position": [5.0, 5.0]}}],
        "controller": {"position": {"obstacle_barrier": "none"}},
        "planner": {"kind": "none"},  # the straight line: a planner would go round
    }


def _rammed() -> dict:
    # a disc of radius 3.5 m launched at 15 m/s at a hovering vehicle: contact after 0.36 s;
    # getting 3.55 m out of its way needs more than the 1.5 g of net thrust can give
    # (0.5 * 14.7 * 0.36**2 = 0.95 m), and it is twice as fast as the vehicle can run
    return {
        "name": "unavoidable",
        "start": [5.0, 5.0],
        "goal": [5.0, 5.0],
        "duration": 5.0,
        "stop_at_goal": False,
        "obstacles": [{
            "radius": 3.5,
            "motion": {"kind": "constant_velocity", "position": [-4.0, 5.0],
                       "velocity": [15.0, 0.0]},
        }],
        "controller": {"position": {"obstacle_barrier": "none"}},
    }


def test_trivially_avoidable_collision_is_avoidable() -> None:
    r = run(validate(_static_hit()))
    assert r.metrics["collision"]
    assert r.metrics["collision_avoidable"] is True
    assert r.metrics["collision_escape_margin_m"] > 0.3
    # head-on at 3.1 m/s: from 0.1 s before the hit the family has no escape (a 0.28 m stop
    # at 50° tilt is borderline against ~0.3 m to go), from 0.25 s it has
    assert r.metrics["collision_escape_lead_s"] == pytest.approx(0.25, abs=2e-3)
    t_hit = r.metrics["collision_time_s"]
    assert r.metrics["collision_unavoidable_from_s"] == pytest.approx(t_hit - 0.1, abs=2e-3)
    # the metrics' hit time is the log's first negative clearance
    assert r.metrics["collision_time_s"] == pytest.approx(r.metrics["min_clearance_time"])
    v = assess(r.log, r.scenario)
    assert v is not None
    oracle = Oracle(r.scenario)
    for lead in v.leads:
        # the reported best plan, replayed without early stop, has the reported margin
        k0 = int(np.argmin(np.abs(r.log["t"] - lead.t0)))
        x0 = np.array([r.log[c][k0] for c in ("y", "vy", "z", "vz", "phi", "omega")])
        replay = oracle.evaluate(x0, lead.t0, v.t_hit + oracle.family.after_s, lead.plan)
        assert replay == pytest.approx(lead.margin_m, abs=1e-12)


def test_rammed_by_a_fast_big_disc_is_unavoidable() -> None:
    r = run(validate(_rammed()))
    assert r.metrics["collision"]
    assert r.metrics["collision_avoidable"] is False
    assert r.metrics["collision_unavoidable_from_s"] == 0.0  # from the flight's first instant
    assert r.metrics["collision_escape_margin_m"] < -1.0
    assert r.metrics["collision_escape_lead_s"] is None


def test_safe_flight_pays_nothing() -> None:
    data = _static_hit()
    data["controller"] = {}
    r = run(validate(data))
    assert not r.metrics["collision"]
    assert not any(k.startswith("collision_") for k in r.metrics)


def _independent_margin(
    scenario, x0: np.ndarray, t0: float, t_end: float, plan: tuple[int, ...], family: Family
) -> float:
    """The same manoeuvre flown with the Python plant wrapper and the NumPy geometry."""
    quad = PlanarQuadrotor(scenario.vehicle)
    v = scenario.vehicle
    u1_max = 2.0 * v.max_rotor_force
    kp, kd = family.roll_wn**2, 2.0 * family.roll_zeta * family.roll_wn
    field = make_obstacles(scenario)
    shapes = [o.geometry() for o in scenario.obstacles]
    a = scenario.arena
    r_v = v.collision_radius
    seg_end = np.cumsum([round(s / family.dt) for s in family.segments])
    h = family.check_every * family.dt
    n_checks = max(1, math.ceil((t_end - t0) / h - 1e-9))
    x = x0.copy()

    def clearance(x: np.ndarray, t: float) -> float:
        c = field.at(t).table
        g = gaps(shapes, c[None, :, 0], c[None, :, 1], x[None, 0], x[None, 2], r_v)
        walls = min(x[0] - a.y_min, a.y_max - x[0], x[2] - a.z_min, a.z_max - x[2]) - r_v
        return min(float(np.min(g)), walls)

    low = clearance(x, t0)
    for k in range(n_checks * family.check_every):
        seg = int(np.searchsorted(seg_end, k, side="right"))
        c = plan[seg] if seg < len(plan) else -1
        if c >= 0:
            i_f, i_r = divmod(c, len(family.roll_deg))
            u1 = family.thrust_fractions[i_f] * u1_max
            phi_d = math.radians(family.roll_deg[i_r])
        else:
            ty = -v.mass * family.brake_gain * x[1]
            tz = v.mass * (v.gravity - family.brake_gain * x[3])
            tilt = math.radians(family.brake_tilt_deg)
            phi_d = float(np.clip(math.atan2(-ty, tz), -tilt, tilt))
            u1 = min(math.hypot(ty, tz), u1_max)
        u2 = v.inertia * (kp * (phi_d - x[4]) - kd * x[5])
        u, _ = quad.saturate(np.array([u1, u2]))
        x = quad.step(x, u, family.dt)
        if (k + 1) % family.check_every == 0:
            low = min(low, clearance(x, t0 + (k + 1) // family.check_every * h))
    return low


def test_search_equals_brute_force_on_a_tiny_family() -> None:
    # two thrust levels x three roll targets (+ brake), one 0.3 s segment: 7 plans, each
    # flown independently; the search's best margin and plan must be the brute force's
    family = Family(
        leads=(0.3,), segments=(0.3,), thrust_fractions=(0.3, 0.8),
        roll_deg=(-40.0, 0.0, 40.0), after_s=0.3,
    )
    scenario = validate({
        **_static_hit(),
        "obstacles": [
            {"radius": 0.5, "motion": {"kind": "static", "position": [5.0, 5.0]}},
            {"radius": 0.4, "motion": {"kind": "constant_velocity", "position": [5.0, 7.0],
                                       "velocity": [0.0, -1.5]}},
        ],
    })
    oracle = Oracle(scenario, family)
    x0 = np.array([3.8, 2.0, 5.1, 0.3, 0.1, -0.5])
    t0, t_end = 0.4, 1.1
    every = {
        plan: _independent_margin(scenario, x0, t0, t_end, plan, family)
        for plan in itertools.product(range(-1, 6), repeat=1)
    }
    assert len(set(np.round(list(every.values()), 6))) > 3  # the plans do differ
    for plan, margin in every.items():
        assert oracle.evaluate(x0, t0, t_end, list(plan)) == pytest.approx(margin, abs=1e-9)
    best, best_plan = oracle.best(x0, t0, t_end)
    truth = max(every.values())
    assert best == pytest.approx(truth, abs=1e-9)
    assert every[tuple(int(c) for c in best_plan)] == pytest.approx(truth, abs=1e-9)


def test_command_on_a_run_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from quadcbf.cli import main

    r = run(validate(_static_hit()))
    out = r.write(tmp_path / "run")
    v = assess_run(out)
    assert v is not None and v.avoidable
    assert v.metrics() == {k: r.metrics[k] for k in v.metrics()}
    assert main(["avoidability", str(out)]) == 0
    assert "avoidable (the controller's fault)" in capsys.readouterr().out


def test_report_counts_the_verdicts() -> None:
    import pandas as pd

    from quadcbf.experiments.report import summary_rows

    # 6 trials: 3 collisions avoidable, 1 not found, 1 without a verdict, 1 safe
    verdicts = [True, True, True, False, None, None]
    collided = [True, True, True, True, True, False]
    df = pd.DataFrame({
        "family": "f", "setting": "s", "status": "ok",
        "collision": collided, "collision_avoidable": pd.Series(verdicts, dtype=object),
        "goal_reached": [False] * 5 + [True],
    })
    outcomes, _ = summary_rows(df)
    assert outcomes[0]["collisions avoidable / no escape found"] == "3 / 1 (1 unclassified)"
    # a table from before the oracle: every collision unclassified
    outcomes, _ = summary_rows(df.drop(columns="collision_avoidable"))
    assert outcomes[0]["collisions avoidable / no escape found"] == "0 / 0 (5 unclassified)"
