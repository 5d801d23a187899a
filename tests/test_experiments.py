"""Campaigns, sweeps, executors, durability and reports (issue 3).

Every campaign here is tiny (a few trials of a few seconds of flight) so the file runs in
about a minute on two cores; the properties they show do not depend on the size.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from quadcbf.cli import main
from quadcbf.errors import QuadcbfError
from quadcbf.experiments.campaign import run_plan
from quadcbf.experiments.executors import DaskExecutor
from quadcbf.experiments.executors import PoolExecutor
from quadcbf.experiments.executors import SerialExecutor
from quadcbf.experiments.plan import plan as make_plan
from quadcbf.experiments.report import paper_rows
from quadcbf.experiments.report import write_report
from quadcbf.experiments.spec import builtin_specs
from quadcbf.experiments.spec import load_spec
from quadcbf.experiments.stats import wilson
from quadcbf.experiments.store import PARTS
from quadcbf.experiments.store import ResultsFolder
from quadcbf.experiments.store import deterministic_view
from quadcbf.experiments.store import read_results
from quadcbf.experiments.store import rows_to_table
from quadcbf.experiments.store import write_table
from quadcbf.experiments.trial import nondeterministic
from quadcbf.scenarios import resolve
from quadcbf.scenarios import validate

TINY = """
name: tiny
trials: 3
seed: 5
set: {duration: 3.0}
families:
  - name: sparse
    set: {random_obstacles: {kind: sparse, count: 3}}
  - name: dynamic
    set:
      start: [1.0, 5.0]
      goal: [9.0, 5.0]
      random_obstacles: {kind: dynamic, count: 3, radius: [0.3, 0.5], speed: [0.5, 1.0]}
settings:
  - name: tuned
  - name: ti
    set: {controller.position.obstacle_barrier: time_invariant}
"""
TINY_TRIALS = 12


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _table(out: Path) -> pd.DataFrame:
    df, _meta, _folder = read_results(out)
    return df


@pytest.fixture(scope="module")
def tiny_spec(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write(tmp_path_factory.mktemp("spec") / "tiny.yaml", TINY)


@pytest.fixture(scope="module")
def serial_results(tiny_spec: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny campaign flown serially, in plan order: the reference table."""
    spec, folder = load_spec(str(tiny_spec), "campaign")
    plan = make_plan(spec, folder)
    out = tmp_path_factory.mktemp("serial") / "results"
    summary = run_plan(plan, out, SerialExecutor(), progress=False)
    assert summary.ran == TINY_TRIALS and summary.complete
    return out


# ---------------------------------------------------------------------------- executors


def test_serial_table_shape(serial_results: Path) -> None:
    df, meta, _ = read_results(serial_results)
    assert len(df) == TINY_TRIALS
    assert df["trial_id"].is_unique
    assert list(df["trial_id"]) == sorted(df["trial_id"])
    assert (df["status"] == "ok").all()
    for col in ("family", "setting", "seed", "cfg.alpha", "cfg.obstacle_barrier", "outcome",
                "final_error_pct", "min_clearance_m", "position_qp_failures", "field_id"):
        assert col in df.columns, col
    assert sorted(set(df["seed"])) == [5, 6, 7]
    # provenance: the version and the spec, in the parquet metadata and the sidecar
    from quadcbf import __version__

    side = json.loads((serial_results / "results.json").read_text())
    for m in (meta, side):
        assert m["quadcbf_version"] == __version__
        assert m["spec"]["name"] == "tiny" and m["spec"]["trials"] == 3
        assert m["complete"] is True
    assert set(side["nondeterministic_columns"]) == {c for c in df.columns if nondeterministic(c)}
    csv = pd.read_csv(serial_results / "results.csv")
    assert len(csv) == TINY_TRIALS and list(csv["trial_id"]) == list(df["trial_id"])


def test_pool_in_reverse_order_matches_serial(
    tiny_spec: Path, serial_results: Path, tmp_path: Path
) -> None:
    spec, folder = load_spec(str(tiny_spec), "campaign")
    plan = make_plan(spec, folder)
    out = tmp_path / "pool"
    order = list(range(len(plan.trials)))[::-1]
    summary = run_plan(plan, out, PoolExecutor(2), progress=False, order=order)
    assert summary.ran == TINY_TRIALS
    a, b = deterministic_view(_table(serial_results)), deterministic_view(_table(out))
    pd.testing.assert_frame_equal(a, b)
    # the wall-clock columns are there (and excluded from the comparison only)
    assert any(nondeterministic(c) for c in _table(out).columns)


@pytest.fixture(scope="module")
def dask_cluster() -> Any:
    from dask.distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    yield cluster
    cluster.close()


def test_dask_cluster_matches_serial(
    tiny_spec: Path, serial_results: Path, tmp_path: Path, dask_cluster: Any,
    capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "dask"
    rc = main(["campaign", str(tiny_spec), "--out", str(out),
               "--scheduler", dask_cluster.scheduler_address])
    assert rc == 0, capsys.readouterr().err
    _, meta, _ = read_results(out)
    assert meta["executor"] == "dask"
    pd.testing.assert_frame_equal(deterministic_view(_table(serial_results)),
                                  deterministic_view(_table(out)))


def test_dask_refuses_workers_of_another_version(dask_cluster: Any, monkeypatch: Any) -> None:
    import re

    import quadcbf

    # this process claims another version than the one the workers import
    installed = re.escape(quadcbf.__version__)
    monkeypatch.setattr(quadcbf, "__version__", "0.0.0-other")
    expected = rf"runs quadcbf {installed}.* this process 0\.0\.0-other"
    with pytest.raises(QuadcbfError, match=expected):
        DaskExecutor(dask_cluster.scheduler_address)


# ---------------------------------------------------------------------------- durability


def _parts(out: Path) -> dict[str, int]:
    folder = out / PARTS
    if not folder.is_dir():
        return {}
    return {p.name: p.stat().st_mtime_ns for p in folder.glob("*.json")}


def test_sigkill_midway_then_rerun_completes_without_duplicates(
    tiny_spec: Path, serial_results: Path, tmp_path: Path
) -> None:
    out = tmp_path / "killed"
    # twice the trials of the reference (seeds 5..10): the first half are the same trials
    cmd = [sys.executable, "-m", "quadcbf.cli", "campaign", str(tiny_spec), "--out", str(out),
           "--workers", "2", "--trials", "6"]
    total = 2 * TINY_TRIALS
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, env=env)
    deadline = time.monotonic() + 120
    while len(_parts(out)) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    # kill -9 the campaign and its workers at once, wherever they are
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    before = _parts(out)
    assert proc.returncode == -signal.SIGKILL
    assert 3 <= len(before) < total, f"the kill came too late ({len(before)} parts)"
    assert not (out / "results.parquet").exists()

    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=180)
    assert done.returncode == 0, done.stderr
    assert f"{len(before)} already done, ran {total - len(before)}" in done.stdout
    after = _parts(out)
    assert len(after) == total
    # the trials that had finished were not flown again
    assert {k: after[k] for k in before} == before
    df = _table(out)
    assert len(df) == total and df["trial_id"].is_unique
    ref = _table(serial_results)
    assert set(ref["trial_id"]) < set(df["trial_id"])
    pd.testing.assert_frame_equal(deterministic_view(ref),
                                  deterministic_view(df[df["trial_id"].isin(ref["trial_id"])]))
    # a third run has nothing left to do
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert f"{total} already done, ran 0" in again.stdout
    assert len(_table(out)) == total


def test_ctrl_c_saves_what_finished_and_writes_a_partial_table(
    tiny_spec: Path, tmp_path: Path
) -> None:
    out = tmp_path / "interrupted"
    cmd = [sys.executable, "-m", "quadcbf.cli", "campaign", str(tiny_spec), "--out", str(out),
           "--workers", "2", "--trials", "6"]
    # Ctrl-C's own handling, as on a terminal: a test run started in the background of a
    # non-interactive shell inherits SIGINT ignored, and so would the campaign
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 240  # a cold numba cache compiles first
    while len(_parts(out)) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
    _stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 130, stderr
    assert "run the same command again" in stderr and "Traceback" not in stderr
    meta = json.loads((out / "results.json").read_text())
    assert meta["complete"] is False
    header = re.search(r"(\d+) trials on", stderr)
    assert header is not None, stderr
    planned = int(header.group(1))
    assert meta["trials_in_table"] == len(_parts(out)) < planned
    assert len(_table(out)) == meta["trials_in_table"]


def _children(pid: int, marker: bytes) -> list[int]:
    """The children of ``pid`` whose command line holds ``marker`` (read from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid and marker in cmdline:
            out.append(int(stat.parent.name))
    return out


def _pool_workers(pid: int) -> list[int]:
    """The pool workers of the campaign ``pid``: spawned by it, or forked by its fork
    server."""
    forked = [w for server in _children(pid, b"forkserver") for w in _children(server, b"")]
    return forked + _children(pid, b"spawn_main")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_worker_killed_midway_costs_no_trial(
    tiny_spec: Path, serial_results: Path, tmp_path: Path
) -> None:
    out = tmp_path / "worker"
    cmd = [sys.executable, "-m", "quadcbf.cli", "campaign", str(tiny_spec), "--out", str(out),
           "--workers", "2", "--trials", "6"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while len(_parts(out)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    workers = _pool_workers(proc.pid)
    assert workers, "no pool worker to kill"
    os.kill(workers[0], signal.SIGKILL)
    _stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 0, stderr
    df = _table(out)
    assert len(df) == 2 * TINY_TRIALS and df["trial_id"].is_unique
    assert (df["status"] == "ok").all()
    ref = _table(serial_results)
    pd.testing.assert_frame_equal(deterministic_view(ref),
                                  deterministic_view(df[df["trial_id"].isin(ref["trial_id"])]))
    assert "worker process died; restarting the pool" in stderr


def test_parts_survive_torn_writes_and_the_lock_excludes_a_second_campaign(tmp_path: Path) -> None:
    folder = ResultsFolder(tmp_path / "r")
    with folder.locked():
        folder.write_part({"trial_id": "a" * 64, "status": "ok", "x": 1.5})
        # what a kill -9 in the middle of a write can leave: a temporary file
        (folder.parts / f".{'b' * 64}.json.123.tmp").write_text('{"trial_id": "bbb", "sta')
        # and what only a machine crash could: a torn part (it is not trusted)
        (folder.parts / f"{'c' * 64}.json").write_text('{"trial_id": "ccc')
        with pytest.raises(QuadcbfError, match="in use by another campaign"), \
                ResultsFolder(tmp_path / "r").locked():
            pass
        assert set(folder.finished()) == {"a" * 64}
        # read without quarantine (as --dry-run does): nothing is touched
        assert (folder.parts / f"{'c' * 64}.json").exists()
    with folder.locked():  # released, and the temporary file is cleaned up
        assert not list(folder.parts.glob(".*.tmp"))
        assert set(folder.finished(quarantine=True)) == {"a" * 64}
        # the torn part is moved aside, never deleted
        assert not (folder.parts / f"{'c' * 64}.json").exists()
        moved = list((folder.path / "rejected").glob(f"{'c' * 64}.*.json"))
        assert len(moved) == 1 and moved[0].read_text() == '{"trial_id": "ccc'


def test_more_trials_later_reuses_the_finished_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _write(tmp_path / "grow.yaml", """
name: grow
trials: 2
set: {duration: 0.5}
families:
  - name: empty
""")
    out = tmp_path / "out"
    assert main(["campaign", str(spec), "--out", str(out), "--executor", "serial"]) == 0
    first = _parts(out)
    assert len(first) == 2
    assert main(["campaign", str(spec), "--out", str(out), "--executor", "serial",
                 "--trials", "3"]) == 0
    assert len(_parts(out)) == 3 and {k: _parts(out)[k] for k in first} == first
    assert len(_table(out)) == 3
    # back to 2: the table holds the spec's trials only; the extra part stays on disk
    assert main(["campaign", str(spec), "--out", str(out), "--executor", "serial"]) == 0
    df, meta, _ = read_results(out)
    assert len(df) == 2 and meta["parts_outside_spec"] == 1
    # renaming a setting renames its rows; the flights are the same, none is flown again
    _write(spec, spec.read_text() + "settings:\n  - name: renamed\n")
    assert main(["campaign", str(spec), "--out", str(out), "--executor", "serial"]) == 0
    assert "2 already done, ran 0" in capsys.readouterr().out
    assert set(_table(out)["setting"]) == {"renamed"}


# ---------------------------------------------------------------------------- error rows


def test_a_failing_trial_becomes_an_error_row_and_the_rest_finish(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _write(tmp_path / "bad_field.yaml", """
name: bad_field
trials: 2
set: {duration: 1.0}
families:
  - name: fine
    set: {random_obstacles: {kind: sparse, count: 2}}
  - name: impossible
    description: far more discs than the arena holds -> generators.resolve raises
    set: {random_obstacles: {kind: dense, count: 400, radius: [0.5, 0.6]}}
""")
    out = tmp_path / "out"
    assert main(["campaign", str(spec), "--out", str(out), "--workers", "2"]) == 0
    assert "2 error rows" in capsys.readouterr().out
    df = _table(out)
    assert len(df) == 4
    bad = df[df["family"] == "impossible"]
    good = df[df["family"] == "fine"]
    assert (bad["status"] == "error").all() and (good["status"] == "ok").all()
    assert bad["message"].str.contains("could not place 400 dense obstacles").all()
    assert bad["outcome"].isna().all() and good["outcome"].notna().all()
    assert good["message"].isna().all()
    _, meta, _ = read_results(out)
    assert meta["trials_failed"] == 2 and meta["complete"] is True
    # the report lists the error; a rerun does not fly error rows again unless asked
    rep = write_report(out)
    assert "could not place 400" in rep.path.read_text()
    main(["campaign", str(spec), "--out", str(out), "--executor", "serial"])
    assert "4 already done, ran 0" in capsys.readouterr().out
    main(["campaign", str(spec), "--out", str(out), "--executor", "serial", "--retry-errors"])
    assert "2 already done, ran 2 (2 errors)" in capsys.readouterr().out


# ---------------------------------------------------------------------------- sweeps

SWEEP = """
name: ab
trials: 2
seed: 3
set: {duration: 2.0}
families:
  - name: sparse
    set: {random_obstacles: {kind: sparse, count: 4}}
  - name: dynamic
    set: {random_obstacles: {kind: dynamic, count: 3, radius: [0.3, 0.5], speed: [0.3, 0.8]}}
grid:
  controller.position.cbf.alpha: [1.0, 4.0]
  controller.position.cbf.beta: [3.0, 4.5]
"""


def _fields_by_family_seed(plan: Any) -> dict[tuple[str, int], dict[Any, str]]:
    out: dict[tuple[str, int], dict[Any, str]] = {}
    for t in plan.trials:
        obstacles = [o.model_dump(mode="json") for o in resolve(validate(t.scenario)).obstacles]
        out.setdefault((t.family, t.seed), {})[t.point] = json.dumps(obstacles, sort_keys=True)
    return out


def test_sweep_points_fly_identical_scenarios(tmp_path: Path) -> None:
    spec, folder = load_spec(str(_write(tmp_path / "ab.yaml", SWEEP)), "sweep")
    plan = make_plan(spec, folder)
    # (alpha, beta) = (4, 3) has beta^2 < 4 alpha: skipped with a note, not flown
    assert [(s.params["controller.position.cbf.alpha"], s.params["controller.position.cbf.beta"])
            for s in plan.skipped] == [(4.0, 3.0)]
    assert "beta^2 >= 4 alpha" in plan.skipped[0].message
    points = sorted({t.point for t in plan.trials})
    assert len(points) == 3
    seeds = {p: sorted(t.seed for t in plan.trials if t.point == p and t.family == "sparse")
             for p in points}
    assert all(s == [3, 4] for s in seeds.values())
    fields = _fields_by_family_seed(plan)
    assert len(fields) == 4  # 2 families x 2 seeds
    for (fam, seed), by_point in fields.items():
        assert set(by_point) == set(points)
        assert len(set(by_point.values())) == 1, f"{fam} seed {seed}: fields differ"
        assert json.loads(next(iter(by_point.values()))), "no obstacles were generated"
    # the check is able to fail: a sweep over the obstacle count changes the fields
    other = SWEEP.replace("controller.position.cbf.alpha: [1.0, 4.0]\n  "
                          "controller.position.cbf.beta: [3.0, 4.5]",
                          "random_obstacles.count: [2, 4]")
    spec2, folder2 = load_spec(str(_write(tmp_path / "count.yaml", other)), "sweep")
    fields2 = _fields_by_family_seed(make_plan(spec2, folder2))
    assert any(len(set(v.values())) > 1 for v in fields2.values())


def test_random_sweep_points_are_seeded_and_in_bounds(tmp_path: Path) -> None:
    text = SWEEP.split("grid:")[0] + """random:
  samples: 6
  seed: 11
  params:
    controller.position.cbf.alpha: {low: 0.5, high: 2.0, log: true}
    random_obstacles.count: {low: 2, high: 5, integer: true}
    controller.position.obstacle_barrier: {choices: [time_varying, time_invariant]}
"""
    path = _write(tmp_path / "rnd.yaml", text)
    plans = [make_plan(*load_spec(str(path), "sweep")) for _ in range(2)]
    assert plans[0].ids() == plans[1].ids()  # the same points every time
    points = plans[0].points
    assert len(points) == 6 and not plans[0].skipped
    for p in points:
        assert 0.5 <= p["controller.position.cbf.alpha"] <= 2.0
        assert p["random_obstacles.count"] in {2, 3, 4, 5}
        assert p["controller.position.obstacle_barrier"] in {"time_varying", "time_invariant"}
    assert len({p["controller.position.cbf.alpha"] for p in points}) == 6
    # every point flies the same seeds
    assert {t.seed for t in plans[0].trials} == {3, 4}


@pytest.fixture(scope="module")
def sweep_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("sweep")
    out = base / "results"
    assert main(["sweep", str(_write(base / "ab.yaml", SWEEP)), "--out", str(out),
                 "--workers", "2"]) == 0
    return out


def test_sweep_results_one_field_per_family_and_seed(sweep_results: Path) -> None:
    df, meta, _ = read_results(sweep_results)
    assert len(df) == 12 and (df["status"] == "ok").all()
    assert meta["kind"] == "sweep" and len(meta["skipped_points"]) == 1
    assert df.groupby(["family", "seed"])["field_id"].nunique().eq(1).all()
    assert df.groupby(["family", "seed"])["point"].nunique().eq(3).all()
    assert sorted(set(zip(df["cfg.alpha"], df["cfg.beta"], strict=True))) == [
        (1.0, 3.0), (1.0, 4.5), (4.0, 4.5)]


# ---------------------------------------------------------------------------- reports


def test_report_of_a_sweep(sweep_results: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    rc = main(["report", str(sweep_results / "results.parquet"), "--out", str(out), "--quiet"])
    assert rc == 0
    text = (out / "report.md").read_text()
    names = {p.name for p in out.glob("*.png")}
    assert {"heatmap_sparse_default.png", "heatmap_dynamic_default.png",
            "clearance_hist.png", "error_hist.png"} <= names
    for name in names:  # every figure is linked, relatively, and is a real PNG
        assert f"]({name})" in text
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / name).stat().st_size > 5000
    assert "Sweep points not flown" in text and "alpha=4,beta=3" in text
    assert "All 4 (family, seed) pairs flew the same obstacle field" in text
    assert "| sparse | alpha=1,beta=3 |" in text
    # no speed or count variation in this sweep: no such curves
    assert "success_vs_speed.png" not in names and "success_vs_obstacles.png" not in names


def _fake_rows(family: str, setting: str, kind: str, n_obst: int, n: int, collisions: int,
               successes: int, error_pct: float, clearance: float, roll: float,
               period_us: float = 1500.0) -> list[dict[str, Any]]:
    rows = []
    for i in range(n):
        rows.append({
            "trial_id": f"{family}-{setting}-{i:04d}", "campaign": "paper", "family": family,
            "setting": setting, "base_setting": setting, "point": None, "index": i, "seed": i,
            "status": "ok", "message": None, "cfg.field_kind": kind, "cfg.n_obstacles": n_obst,
            "cfg.alpha": 3.0, "cfg.beta": 4.0, "cfg.speed_max": 0.8 if kind == "dynamic" else None,
            "goal_reached": i < successes, "collision": i < collisions,
            "final_error_pct": error_pct, "min_clearance_m": clearance + 0.001 * i,
            "roll_rate_rms": roll, "position_qp_failures": 0, "attitude_qp_failures": 0,
            "position_solves": 100, "attitude_solves": 1000, "position_barrier_relaxed_steps": 0,
            "control_period_time_p50_us": period_us, "step_time_p99_us": 300.0,
        })
    return rows


def test_paper_table_from_a_crafted_results_file(tmp_path: Path) -> None:
    rows: list[dict[str, Any]] = []
    rows += _fake_rows("sparse", "tuned", "sparse", 6, 100, 1, 99, 1.0, 0.3, 0.5)
    rows += _fake_rows("dense", "tuned", "dense", 12, 100, 2, 97, 3.0, 0.1, 0.6)
    rows += _fake_rows("dynamic", "tuned", "dynamic", 10, 100, 0, 95, 12.0, 0.2, 0.7)
    rows += _fake_rows("dynamic", "time_invariant", "dynamic", 10, 100, 20, 70, 30.0, 0.0, 0.8)
    for fam in ("sparse", "dense", "dynamic"):
        rows += _fake_rows(fam, "strict", fam, 6, 20, 0, 20, 1.0, 0.4, 1.5)
        rows += _fake_rows(fam, "lenient", fam, 6, 20, 3, 17, 1.0, 0.05, 0.4)
    for n, succ in ((3, 100), (6, 98), (12, 96), (15, 60)):
        rows += _fake_rows(f"dynamic_{n}", "tuned", "dynamic", n, 100, 100 - succ, succ, 5.0,
                           0.2, 0.7)
    folder = tmp_path / "paper"
    folder.mkdir()
    meta = {"kind": "campaign", "name": "paper", "quadcbf_version": "x",
            "spec": {"name": "paper", "paper_comparison": True}}
    write_table(rows_to_table(rows), meta, folder)
    df, _, _ = read_results(folder)
    table = {r["claim"]: r for r in paper_rows(df)}
    safe = table["safe separation (no contact), tuned, sparse + dense + dynamic"]
    assert safe["ours"] == wilson(297, 300).pct() and safe["trials"] == 300
    assert safe["verdict"].startswith("consistent (the paper's rate is inside")
    static = table["tracking error, static fields (final distance to goal, % of start-goal)"]
    assert static["ours"].startswith("mean 2.00%, median 2.00 [")
    assert static["verdict"] == "consistent"
    dyn = table["tracking error, dynamic fields (final distance to goal, % of start-goal)"]
    assert dyn["ours"].startswith("mean 12.00%") and dyn["verdict"] == "above the paper's bound"
    tvti = table["time-varying vs time-invariant CBF, 10 moving obstacles: collision rate"]
    assert tvti["verdict"].startswith("consistent (McNemar exact, 100 pairs, p = ")
    roll = table["strict vs lenient: roll-rate RMS [rad/s] (oscillation)"]["verdict"]
    assert roll.startswith("consistent (Wilcoxon signed-rank, 60 pairs")
    scaling = table["success rate by number of moving obstacles (tuned)"]
    assert "15: 60.0%" in scaling["ours"] and scaling["verdict"].startswith("consistent")
    step = next(r for c, r in table.items() if c.startswith("compute time per control step"))
    assert step["ours"].startswith("median 1.50 ms") and step["verdict"] == "consistent"

    rep = write_report(folder)
    text = rep.path.read_text()
    assert "The paper's claims beside ours" in text and "98.5% of trials" in text
    assert (rep.path.parent / "success_vs_obstacles.png").exists()
    assert "success_vs_obstacles.png" in text
    assert "The paper's claims beside ours" in rep.text


def test_report_of_error_rows_only(tmp_path: Path) -> None:
    rows = [{"trial_id": f"{i:064d}", "campaign": "paper", "family": "dynamic",
             "setting": "tuned", "status": "error", "message": "boom"} for i in range(3)]
    write_table(rows_to_table(rows), {"spec": {"paper_comparison": True}}, tmp_path)
    rep = write_report(tmp_path)
    text = rep.path.read_text()
    assert "| 3 | dynamic |" in text and "boom" in text
    assert "not measured" in text and rep.figures == []


def test_wilson_interval_known_values() -> None:
    r = wilson(5, 10)
    assert r.low == pytest.approx(0.2366, abs=1e-4) and r.high == pytest.approx(0.7634, abs=1e-4)
    z = wilson(0, 10)
    assert z.low == 0.0 and z.high == pytest.approx(0.2775, abs=1e-4)
    assert wilson(10, 10).low == pytest.approx(0.7225, abs=1e-4)


# ---------------------------------------------------------------------------- built-ins


def test_builtin_specs_plan(capsys: pytest.CaptureFixture[str]) -> None:
    assert {"paper", "alpha_beta", "crowding", "smoke"} <= set(builtin_specs())
    assert main(["campaign", "--list"]) == 0
    assert "paper" in capsys.readouterr().out
    spec, folder = load_spec("paper", "campaign")
    plan = make_plan(spec, folder)
    cells: dict[tuple[str, str], int] = {}
    for t in plan.trials:
        cells[(t.family, t.setting)] = cells.get((t.family, t.setting), 0) + 1
    assert set(cells.values()) == {200}
    assert {("dynamic", s) for s in ("tuned", "strict", "lenient", "time_invariant")} <= set(cells)
    counts = {validate(t.scenario).random_obstacles.count  # type: ignore[union-attr]
              for t in plan.trials if t.setting == "tuned"}
    assert max(counts) == 15 and {3, 6, 9, 10, 12, 15} <= counts
    for name, kind in (("alpha_beta", "sweep"), ("crowding", "sweep"), ("smoke", "campaign")):
        assert main([kind, name, "--dry-run", "--out", "/nonexistent/x"]) == 0


def test_small_paper_campaign_end_to_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "paper"
    rc = main(["campaign", "paper", "--trials", "1", "--set", "duration=1.5", "--out", str(out),
               "--report"])
    assert rc == 0, capsys.readouterr().err
    df, meta, _ = read_results(out)
    assert len(df) == 15 and (df["status"] == "ok").all() and meta["complete"]
    assert (df["cfg.duration"] == 1.5).all()
    text = (out / "report" / "report.md").read_text()
    assert "The paper's claims beside ours" in text
    assert "success_vs_obstacles.png" in text


# ---------------------------------------------------------------------------- bad input

BASE = "name: x\ntrials: 1\nfamilies:\n  - name: f\n"
BAD_SPECS = {
    "not a mapping": ("campaign", "- a\n- b\n", "must hold a mapping"),
    "not yaml": ("campaign", "name: [x\n", "not valid YAML"),
    "no families": ("campaign", "name: x\ntrials: 2\n", "spec.families: Field required"),
    "unknown key": ("campaign", BASE + "trails: 3\n", "spec.trails: unknown key"),
    "zero trials": ("campaign", BASE.replace("trials: 1", "trials: 0"), "spec.trials"),
    "bad name": ("campaign", BASE.replace("name: x", "name: 'a b'"), "spec.name"),
    "typo in a setting key": (
        "campaign", BASE + "    set: {controller.position.cbf.alfa: 3}\n",
        "controller.position.cbf.alfa: unknown key"),
    "complex roots in a campaign": (
        "campaign", BASE + "settings:\n  - name: s\n    set: {controller.position.cbf.alpha: 8, "
        "controller.position.cbf.beta: 2}\n", "beta^2 >= 4 alpha"),
    "unknown family in a setting": (
        "campaign", BASE + "settings:\n  - name: s\n    families: [g]\n", "family 'g'"),
    "duplicate family": ("campaign", BASE + "  - name: f\n", "'f' is used twice"),
    "same flight twice": (
        "campaign", BASE + "settings:\n  - name: a\n  - name: b\n", "is the same flight as"),
    "missing base scenario": (
        "campaign", BASE + "    scenario: no_such_scenario\n", "family 'f': scenario:"),
    "sweep spec to campaign": (
        "campaign", BASE + "grid: {controller.position.cbf.alpha: [1]}\n", "quadcbf sweep"),
    "campaign spec to sweep": ("sweep", BASE, "quadcbf campaign"),
    "sweep, every point invalid": (
        "sweep", BASE + "grid: {controller.position.cbf.alpha: [8, 9], "
        "controller.position.cbf.beta: [1]}\n", "every point was refused"),
    "sweep, empty grid list": (
        "sweep", BASE + "grid: {controller.position.cbf.alpha: []}\n", "non-empty list"),
    "sweep, grid and random": (
        "sweep", BASE + "grid: {a: [1]}\nrandom: {samples: 2, params: {a: {low: 0, high: 1}}}\n",
        "exactly one of 'grid' or 'random'"),
    "sweep, random without bounds": (
        "sweep", BASE + "random: {samples: 2, params: {a: {low: 0}}}\n", "give 'low' and 'high'"),
}


@pytest.mark.parametrize("case", sorted(BAD_SPECS))
def test_bad_spec_exit_2_one_line(case: str, tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    kind, text, expected = BAD_SPECS[case]
    path = _write(tmp_path / "spec.yaml", text)
    rc = main([kind, str(path), "--out", str(tmp_path / "out"), "--executor", "serial"])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadcbf: error: "), err
    assert expected in lines[0]
    assert not (tmp_path / "out").exists()


BAD_ARGS = {
    "no such spec": (["campaign", "no_such_spec"], "neither a file nor a built-in"),
    "no spec": (["campaign"], "give a spec"),
    "zero --trials": (["campaign", "smoke", "--trials", "0"], "--trials"),
    "--set without =": (["campaign", "smoke", "--set", "duration"], "expected key=value"),
    "--set a bad value": (["campaign", "smoke", "--set", "duration=-1"], "duration"),
    "dask without scheduler": (["campaign", "smoke", "--executor", "dask"], "--scheduler"),
    "scheduler and serial": (["campaign", "smoke", "--executor", "serial", "--scheduler",
                              "tcp://127.0.0.1:1"], "cannot be combined"),
    "zero workers": (["campaign", "smoke", "--workers", "0"], "--workers"),
    "report of nothing": (["report", "/nonexistent/results"], "not a results folder"),
}


@pytest.mark.parametrize("case", sorted(BAD_ARGS))
def test_bad_arguments_exit_2_one_line(case: str, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    argv, expected = BAD_ARGS[case]
    if argv[0] != "report":
        argv = [*argv, "--out", str(tmp_path / "out")]
    rc = main(argv)
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("quadcbf: error: ")
    assert expected in lines[0]


def test_unreachable_scheduler_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["campaign", "smoke", "--out", str(tmp_path / "o"), "--scheduler",
               "tcp://127.0.0.1:9", "--scheduler-timeout", "1"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and lines[-1].startswith("quadcbf: error: --scheduler: cannot reach")


def test_bad_spec_exit_code_from_a_real_process(tmp_path: Path) -> None:
    path = _write(tmp_path / "s.yaml", BASE + "trails: 3\n")
    done = subprocess.run([sys.executable, "-m", "quadcbf.cli", "sweep", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "quadcbf: error: spec" in done.stderr


def test_sensing_sweep_flies_each_setting_sensed(tmp_path: Path) -> None:
    """The built-in ``sensing`` campaign: every setting but ``perfect`` carries a sensing or
    plant block, and one short trial per setting flies the sensed loop (an estimate that
    differs from the truth where there is noise)."""
    spec, folder = load_spec("sensing", "campaign")
    plan = make_plan(spec, folder)
    for t in plan.trials:
        scenario = validate(t.scenario)
        mismatched = scenario.sensing is not None or scenario.plant is not None
        assert mismatched == (t.setting != "perfect"), t.setting
    out = tmp_path / "sensing"
    assert main(["campaign", "sensing", "--trials", "1", "--set", "duration=0.3",
                 "--out", str(out), "--workers", "1"]) == 0
    rows = pd.read_csv(out / "results.csv").to_dict("records")
    by_setting = {(r["family"], r["setting"]): r for r in rows}
    assert len(by_setting) == len(plan.trials) // spec.trials
    for (family, setting), r in by_setting.items():
        assert r["status"] == "ok", (family, setting)
        # an estimator runs where there is noise or a bias state to estimate
        noisy = setting.startswith(("noise", "latency", "combined")) or "bias" in setting
        estimated = float(r["estimation_rms_m"]) > 0.0 if r["estimation_rms_m"] == r[
            "estimation_rms_m"] else False
        assert estimated == noisy, (family, setting)
