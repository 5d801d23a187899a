"""The compiled fast engine and the default path give the same campaign table: the same
outcomes, success and collision counts, and metrics to the flights' 1e-6 m agreement."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from quadcbf.experiments.campaign import run_plan
from quadcbf.experiments.executors import SerialExecutor
from quadcbf.experiments.plan import plan as make_plan
from quadcbf.experiments.spec import load_spec
from quadcbf.experiments.store import read_results
from quadcbf.experiments.trial import nondeterministic

SPEC = """
name: engines
trials: 4
seed: 11
set: {duration: 12.0}
families:
  - name: dense
    set: {random_obstacles: {kind: dense, count: 8, radius: [0.3, 0.5]}}
  - name: dynamic
    set:
      start: [1.0, 5.0]
      goal: [9.0, 5.0]
      random_obstacles: {kind: dynamic, count: 12, radius: [0.3, 0.5], speed: [0.8, 1.4]}
settings:
  - name: tuned
  - name: ti
    set: {controller.position.obstacle_barrier: time_invariant}
"""


def _table(tmp: Path, engine: str) -> pd.DataFrame:
    path = tmp / "spec.yaml"
    path.write_text(SPEC)
    spec, folder = load_spec(str(path), "campaign")
    plan = make_plan(spec, folder)
    plan.trials[:] = [dataclasses.replace(t, engine=engine) for t in plan.trials]
    out = tmp / engine
    summary = run_plan(plan, out, SerialExecutor(), progress=False)
    assert summary.complete and summary.failed == 0
    df, _meta, _ = read_results(out)
    return df.sort_values("trial_id").reset_index(drop=True)


def test_fast_and_default_engines_give_the_same_table(tmp_path: Path) -> None:
    fast = _table(tmp_path, "fast")
    default = _table(tmp_path, "default")
    assert set(fast["engine"]) == {"fast"} and set(default["engine"]) == {"default"}
    assert list(fast["trial_id"]) == list(default["trial_id"])
    # the counts a campaign is read for
    for col in ("outcome", "goal_reached", "collision", "collided_with",
                "position_qp_failures", "attitude_qp_failures", "position_relaxed"):
        assert list(fast[col]) == list(default[col]), col
    # and every other metric, to what 1e-6 m of trajectory allows
    skip = {"engine", "wall_time_s"}
    for col in default.columns:
        if col in skip or nondeterministic(col):
            continue
        a, b = fast[col], default[col]
        if pd.api.types.is_float_dtype(b):
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5, err_msg=col)
        else:
            assert list(a.astype(str)) == list(b.astype(str)), col
    # the campaign exercised both outcomes the engines must agree on
    assert default["goal_reached"].any()
    assert default["collision"].any(), "the time-invariant baseline hits nothing here"


def test_fast_engine_refuses_what_it_cannot_fly(tmp_path: Path) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text(SPEC.replace("set: {duration: 12.0}",
                                 "set: {duration: 2.0, controller.solver: quadprog}"))
    spec, folder = load_spec(str(path), "campaign")
    plan = make_plan(spec, folder)
    one = [dataclasses.replace(plan.trials[0], engine="fast")]
    plan.trials[:] = one
    run_plan(plan, tmp_path / "out", SerialExecutor(), progress=False)
    df, _meta, _ = read_results(tmp_path / "out")
    assert df.loc[0, "status"] == "error" and "daqp" in str(df.loc[0, "message"])
    # auto falls back to the default path for it
    plan.trials[:] = [dataclasses.replace(one[0], engine="auto")]
    run_plan(plan, tmp_path / "auto", SerialExecutor(), progress=False)
    df, _meta, _ = read_results(tmp_path / "auto")
    assert df.loc[0, "status"] == "ok" and df.loc[0, "engine"] == "default"
