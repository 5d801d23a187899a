"""The fast campaign path computes what the plain per-trial path computes (issue 13).

A campaign on the process pool (workers forked from the warmed fork server, parts written
with batched flushes, the table compacted from them) must give, column by column, the rows
that :func:`~quadcbf.experiments.trial.run_trial` gives when called trial by trial in this
process, and the metrics that :func:`quadcbf.runner.run` gives for the same validated
scenarios; only the wall-clock columns may differ.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any

import pytest

from quadcbf.experiments.campaign import run_plan
from quadcbf.experiments.executors import PoolExecutor
from quadcbf.experiments.plan import plan as make_plan
from quadcbf.experiments.spec import load_spec
from quadcbf.experiments.store import PARTS
from quadcbf.experiments.store import SYNC_INTERVAL
from quadcbf.experiments.store import ResultsFolder
from quadcbf.experiments.store import read_results
from quadcbf.experiments.trial import nondeterministic
from quadcbf.experiments.trial import run_trial
from quadcbf.results.run_dir import json_default
from quadcbf.runner import run
from quadcbf.scenarios import validate

# the throughput campaign's family (15 movers), shortened; a second setting for two cells
SPEC = """
name: throughput_small
trials: 3
seed: 40
set: {duration: 1.5, planner.kind: none}  # the compiled loop flies the reactive controller
families:
  - name: dynamic15
    scenario: dynamic15
settings:
  - name: default
  - name: ti
    set: {controller.position.obstacle_barrier: time_invariant}
"""


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def _plain(value: Any) -> Any:
    """A value as the table stores it (JSON round trip of the part)."""
    return json.loads(json.dumps(value, default=json_default))


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    tmp = tmp_path_factory.mktemp("throughput")
    (tmp / "spec.yaml").write_text(SPEC)
    spec, folder = load_spec(str(tmp / "spec.yaml"), "campaign")
    plan = make_plan(spec, folder)
    plan.trials[:] = [dataclasses.replace(t, engine="compiled") for t in plan.trials]
    out = tmp / "out"
    summary = run_plan(plan, out, PoolExecutor(2), progress=False)
    assert summary.complete and summary.failed == 0 and summary.ran == 6
    return plan, out


def test_pool_campaign_table_equals_the_plain_per_trial_path(
    campaign: tuple[Any, Path],
) -> None:
    plan, out = campaign
    df, _meta, _ = read_results(out)
    table = {r["trial_id"]: r for r in df.to_dict("records")}
    assert set(table) == {t.trial_id for t in plan.trials}
    compared = 0
    for trial in plan.trials:
        plain = {k: _plain(v) for k, v in run_trial(trial).items() if not k.startswith("_")}
        row = table[trial.trial_id]
        assert set(plain) <= set(row), set(plain) - set(row)
        for col, value in plain.items():
            if nondeterministic(col):
                continue
            got = row[col]
            got = None if isinstance(got, float) and math.isnan(got) and value is None else got
            assert _same(got, value), (col, got, value)
            compared += 1
        # and the metrics against the runner itself, on the same validated scenario
        result = run(validate(trial.scenario), engine="compiled")
        for key, value in result.metrics.items():
            if key in plain and not nondeterministic(key):
                assert _same(_plain(value), plain[key]), key
    assert compared > 6 * 100  # every deterministic column of every row was compared


def test_parts_are_visible_at_once_and_flushed_in_batches(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    flushed: list[str] = []
    import quadcbf.experiments.store as store

    monkeypatch.setattr(store, "fsync_file", lambda p: flushed.append(Path(p).name))
    folder = ResultsFolder(tmp_path / "o")
    os.close(folder.prepare())
    clock = [100.0]
    monkeypatch.setattr(store.time, "monotonic", lambda: clock[0])
    folder.sync_parts()  # start the interval at t = 100
    for i in range(3):
        folder.write_part({"trial_id": f"{i:064x}", "status": "ok"})
    # written and readable at once (a kill -9 now loses nothing), not yet flushed
    assert len(folder.finished()) == 3 and flushed == []
    clock[0] += SYNC_INTERVAL
    folder.write_part({"trial_id": f"{3:064x}", "status": "ok"})
    assert sorted(flushed) == sorted(f"{i:064x}.json" for i in range(4))
    folder.write_part({"trial_id": f"{4:064x}", "status": "ok"})
    assert len(flushed) == 4  # the next batch waits for the interval or the table
    folder.compact([], {})
    assert len(flushed) == 5
    assert not [p for p in (tmp_path / "o" / PARTS).iterdir() if p.name.startswith(".")]
