"""The step log at scale (issue 13): the kernel's per-step clearance equals brute force on
the true geometry, and a log too large for per-obstacle columns keeps none while the metrics
stay exact from the kernel's clearance."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.results import log as log_module
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)


def test_the_logged_clearance_is_the_brute_force_minimum_gap() -> None:
    result = run(load_scenario("ellipses", [REACTIVE]), engine="compiled")
    log = result.log
    from quadcbf.results.metrics import clearances
    from quadcbf.runner import geometry_of

    gaps = clearances(log, geometry_of(result.scenario))
    assert gaps.shape[1] > 0
    np.testing.assert_allclose(log["clearance"], gaps.min(axis=1), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log["clearance_obstacle"], gaps.argmin(axis=1))


def test_a_huge_log_drops_the_obstacle_columns_and_keeps_exact_metrics(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    scenario = load_scenario("dynamic15", [REACTIVE, "duration=2"])
    full = run(scenario, engine="compiled")
    monkeypatch.setattr(log_module, "MAX_OBSTACLE_VALUES", 10)
    small = run(scenario, engine="compiled")
    assert full.log["obs_y"].shape[1] == 15 and small.log["obs_y"].shape[1] == 0
    np.testing.assert_array_equal(small.log["y"], full.log["y"])
    for key in ("min_clearance_m", "min_clearance_obstacle", "min_clearance_time", "collision"):
        assert small.metrics[key] == full.metrics[key], key


def _hit() -> dict:
    # the nominal controller (no obstacle barrier) flies straight into a static disc
    return {
        "start": [1.0, 5.0], "goal": [9.0, 5.0], "duration": 5.0,
        "obstacles": [{"radius": 0.5, "motion": {"kind": "static", "position": [5.0, 5.0]}}],
        "controller": {"position": {"obstacle_barrier": "none"}}, "planner": {"kind": "none"},
    }


@pytest.mark.parametrize("source", ["ellipses", "dynamic15", "hit"])
def test_metrics_from_the_logged_clearance_equal_the_recomputed_gaps(source: str) -> None:
    # runner.run reads the flight's own per-step clearance instead of recomputing the T x N
    # gaps: the metrics are the same, bit for bit (the wall-clock ones aside)
    from quadcbf.results.metrics import compute_metrics
    from quadcbf.runner import geometry_of
    from quadcbf.scenarios.loader import validate

    scenario = (validate(_hit()) if source == "hit"
                else load_scenario(source, [REACTIVE, "duration=4"]))
    result = run(scenario, engine="compiled")
    geometry = geometry_of(result.scenario)
    outcome = str(result.simulation.outcome)
    logged = compute_metrics(result.log, geometry, outcome, logged_clearance=True)
    recomputed = compute_metrics(result.log, geometry, outcome)
    assert logged.keys() == recomputed.keys()
    for key, value in recomputed.items():
        if not key.endswith("_us"):
            assert logged[key] == value, key
    assert recomputed["collision"] == (source == "hit")
    assert result.metrics["min_clearance_m"] == recomputed["min_clearance_m"]


def _same_but_the_clock(a: dict, b: dict) -> None:
    """``a`` and ``b`` have the same keys and values, bit for bit, but the wall-clock ones."""
    from quadcbf.experiments.trial import nondeterministic

    assert a.keys() == b.keys()
    for key, value in a.items():
        if not nondeterministic(key):
            assert b[key] == value or (value != value and b[key] != b[key]), key


@pytest.mark.parametrize(("source", "engine"), [
    ("ellipses", "compiled"), ("dynamic15", "compiled"), ("dynamic15", "python"),
    ("hit", "compiled"), ("hit", "python"),
])
def test_a_log_without_obstacle_columns_flies_and_measures_the_same(source: str,
                                                                    engine: str) -> None:
    # a flight whose log is not kept (a campaign trial's) records no per-obstacle columns:
    # the same flight and the same metrics, bit for bit (a collision's included)
    from quadcbf.results.log import TIMING_COLUMNS
    from quadcbf.scenarios.loader import validate

    scenario = (validate(_hit()) if source == "hit"
                else load_scenario(source, [REACTIVE, "duration=3"]))
    full = run(scenario, engine=engine)
    lean = run(scenario, engine=engine, obstacle_columns=False)
    n_obstacles = len(full.scenario.obstacles)
    assert full.log["obs_y"].shape[1] == n_obstacles > 0
    for name in ("obs_y", "obs_z", "h_obstacle"):
        assert lean.log[name].shape == (len(full.log), 0), name
    assert len(lean.log) == len(full.log)
    for name in full.log.columns:
        if name in TIMING_COLUMNS or full.log[name].ndim != 1:
            continue
        np.testing.assert_array_equal(lean.log[name], full.log[name], err_msg=name)
    np.testing.assert_array_equal(lean.log["h_wall"], full.log["h_wall"])
    _same_but_the_clock(full.metrics, lean.metrics)
    assert full.metrics["collision"] == (source == "hit")


def test_a_campaign_trial_keeps_its_row_without_the_obstacle_columns(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # run_trial flies without per-obstacle columns unless it writes the trial's run folder;
    # the row is the same either way, and the written log has them
    import dataclasses

    from quadcbf.experiments.plan import plan
    from quadcbf.experiments.spec import load_spec
    from quadcbf.experiments.trial import run_trial
    from quadcbf.experiments.trial import trial_folder_name
    from quadcbf.results.log import RunLog

    spec, folder = load_spec("smoke", "campaign", trials=2)
    for trial in plan(spec, folder).trials[:2]:
        lean = run_trial(trial)
        kept = run_trial(dataclasses.replace(trial, log_dir=str(tmp_path)))
        assert lean["status"] == kept["status"] == "ok"
        _same_but_the_clock(kept, lean)
        written = RunLog.load(tmp_path / trial_folder_name(trial.trial_id) / "log.npz")
        assert written["obs_y"].shape[1] == kept["cfg.n_obstacles"] > 0
