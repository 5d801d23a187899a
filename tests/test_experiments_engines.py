"""The compiled engine and the python engine give the same campaign table (both fly the
same flight, bit for bit: the same outcomes, counts and metrics), each row says which
engine flew it, and a trial the compiled engine cannot fly is an error row on ``compiled``
and flies on the python engine with ``auto``."""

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
set: {duration: 12.0, planner.kind: none}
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


def test_compiled_and_python_engines_give_the_same_table(tmp_path: Path) -> None:
    compiled = _table(tmp_path, "compiled")
    python = _table(tmp_path, "python")
    auto = _table(tmp_path, "auto")
    assert set(compiled["engine"]) == {"compiled"} and set(python["engine"]) == {"python"}
    assert set(auto["engine"]) == {"compiled"}  # auto: compiled wherever it applies
    assert list(compiled["trial_id"]) == list(python["trial_id"])
    # the counts a campaign is read for
    for col in ("outcome", "goal_reached", "collision", "collided_with",
                "position_qp_failures", "attitude_qp_failures", "position_relaxed"):
        assert list(compiled[col]) == list(python[col]), col
    # and every other metric: the same flights, so the same numbers
    skip = {"engine", "wall_time_s"}
    for col in python.columns:
        if col in skip or nondeterministic(col):
            continue
        a, b = compiled[col], python[col]
        if pd.api.types.is_float_dtype(b):
            np.testing.assert_array_equal(a.to_numpy(), b.to_numpy(), err_msg=col)
        else:
            assert list(a.astype(str)) == list(b.astype(str)), col
    # the campaign exercised both outcomes the engines must agree on
    assert python["goal_reached"].any()
    assert python["collision"].any(), "the time-invariant baseline hits nothing here"


def test_compiled_engine_refuses_what_it_cannot_fly(tmp_path: Path) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text(SPEC.replace("set: {duration: 12.0, planner.kind: none}",
                                 "set: {duration: 2.0, planner.kind: none, "
                                 "controller.solver: quadprog}"))
    spec, folder = load_spec(str(path), "campaign")
    plan = make_plan(spec, folder)
    one = [dataclasses.replace(plan.trials[0], engine="compiled")]
    plan.trials[:] = one
    run_plan(plan, tmp_path / "out", SerialExecutor(), progress=False)
    df, _meta, _ = read_results(tmp_path / "out")
    message = str(df.loc[0, "message"])
    assert df.loc[0, "status"] == "error"
    assert "engine" in message and "goldfarb-idnani" in message and "quadprog" in message
    # auto falls back to the python engine for it
    plan.trials[:] = [dataclasses.replace(one[0], engine="auto")]
    run_plan(plan, tmp_path / "auto", SerialExecutor(), progress=False)
    df, _meta, _ = read_results(tmp_path / "auto")
    assert df.loc[0, "status"] == "ok" and df.loc[0, "engine"] == "python"
    # the old engine names are no engines
    plan.trials[:] = [dataclasses.replace(one[0], engine="fast")]
    run_plan(plan, tmp_path / "fast", SerialExecutor(), progress=False)
    df, _meta, _ = read_results(tmp_path / "fast")
    assert df.loc[0, "status"] == "error" and "unknown engine" in str(df.loc[0, "message"])
