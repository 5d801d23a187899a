"""kill -9 at several moments of ``run``, ``campaign``, ``sweep`` and ``report``: the folder
is afterwards complete or resumable, nothing half-written is left where a reader looks,
and the rerun's table equals an uninterrupted run's (issue 12).

The kill points are chosen by watching the folder (the first part, half the parts, the
report folder appearing) plus a few fixed delays; whichever instant the kill lands on,
the assertions are the same, so the tests do not depend on timing.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from quadcbf.experiments.store import deterministic_view
from quadcbf.experiments.store import read_results

ENV = dict(os.environ, MPLBACKEND="Agg")
CLI = [sys.executable, "-m", "quadcbf.cli"]

CAMPAIGN = """name: k
trials: 3
seed: 3
set: {duration: 0.6}
families:
  - name: sparse
    set: {random_obstacles: {kind: sparse, count: 2}}
settings:
  - name: a
  - name: b
    set: {controller.position.cbf.alpha: 2}
"""
SWEEP = CAMPAIGN.replace("settings:\n  - name: a\n  - name: b\n    set: "
                         "{controller.position.cbf.alpha: 2}\n", "") + \
    "grid: {controller.position.cbf.alpha: [2, 3]}\n"
N_TRIALS = 6


def _parts(out: Path) -> int:
    return len(list((out / "parts").glob("*.json"))) if (out / "parts").is_dir() else 0


def _kill_when(cmd: list[str], ready: Callable[[], bool], delay: float) -> int:
    """Start ``cmd``, wait for ``ready()`` (or its end), then ``delay`` s, then kill -9 its
    whole process group. Returns the exit status (negative: killed)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env=ENV)
    deadline = time.monotonic() + 120
    while not ready() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(delay)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    return proc.wait(timeout=60)


def _no_temporaries_after_rerun(folder: Path) -> None:
    left = [p for p in folder.rglob(".*") if p.name != ".lock"]
    assert not left, left


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pd.DataFrame]:
    """The campaign and the sweep, flown without interruption."""
    base = tmp_path_factory.mktemp("ref")
    out = {}
    for kind, text in (("campaign", CAMPAIGN), ("sweep", SWEEP)):
        spec = base / f"{kind}.yaml"
        spec.write_text(text)
        folder = base / kind
        done = subprocess.run([*CLI, kind, str(spec), "--out", str(folder), "--workers", "2"],
                              capture_output=True, text=True, env=ENV, timeout=300)
        assert done.returncode == 0, done.stderr
        df, meta, _ = read_results(folder)
        assert meta["complete"] and len(df) == N_TRIALS
        out[kind] = deterministic_view(df)
    return out


@pytest.mark.parametrize("kind", ["campaign", "sweep"])
@pytest.mark.parametrize("point", ["start", "first part", "half", "end"])
def test_kill_9_campaign_and_sweep_then_rerun_equals_uninterrupted(
    kind: str, point: str, tmp_path: Path, reference: dict[str, pd.DataFrame]
) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(CAMPAIGN if kind == "campaign" else SWEEP)
    out = tmp_path / "out"
    cmd = [*CLI, kind, str(spec), "--out", str(out), "--workers", "2", "--report"]
    ready, delay = {
        "start": (lambda: True, 0.8),
        "first part": (lambda: _parts(out) >= 1, 0.0),
        "half": (lambda: _parts(out) >= N_TRIALS // 2, 0.0),
        "end": (lambda: (out / "report").exists(), 0.2),  # compaction / report
    }[point]
    _kill_when(cmd, ready, delay)
    # whatever is there is whole: every part parses, a table (if any) reads
    if (out / "results.parquet").exists():
        read_results(out)
    done = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stderr
    df, meta, _ = read_results(out)
    assert meta["complete"] and df["trial_id"].is_unique
    pd.testing.assert_frame_equal(deterministic_view(df), reference[kind])
    assert (out / "report" / "report.md").stat().st_size > 0
    assert all(p.stat().st_size > 0 for p in (out / "report").iterdir())
    assert not (out / "rejected").exists()
    _no_temporaries_after_rerun(out)


@pytest.mark.parametrize("delay", [0.0, 0.5, 1.0])
def test_kill_9_report_then_rerun_writes_it_whole(
    delay: float, tmp_path: Path, reference: dict[str, pd.DataFrame]
) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(CAMPAIGN)
    out = tmp_path / "out"
    done = subprocess.run([*CLI, "campaign", str(spec), "--out", str(out), "--workers", "2"],
                          capture_output=True, text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stderr
    report = out / "report"
    _kill_when([*CLI, "report", str(out), "--quiet"], report.exists, delay)
    # no empty or half-written figure under its final name (the writer's own temporary,
    # a dot file, may be left by the kill: the rerun removes it)
    finals = [p for p in report.glob("*.png") if not p.name.startswith(".")]
    for p in finals if report.exists() else []:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", p
    done = subprocess.run([*CLI, "report", str(out), "--quiet"], capture_output=True,
                          text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (report / "report.md").stat().st_size > 0
    assert not [p for p in report.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("point", ["start", "writing", "late"])
def test_kill_9_run_leaves_no_half_folder_and_reruns(point: str, tmp_path: Path) -> None:
    out = tmp_path / "r"
    cmd = [*CLI, "run", "two_movers", "--set", "duration=1.5", "--out", str(out)]
    ready, delay = {
        "start": (lambda: True, 1.0),
        "writing": (lambda: any(p.name.startswith(".r.tmp-") for p in tmp_path.iterdir()), 0.0),
        "late": (lambda: out.exists(), 0.0),
    }[point]
    _kill_when(cmd, ready, delay)
    # the folder is either absent or a complete run
    if out.exists():
        assert {"log.npz", "metrics.json", "scenario.yaml", "run.json"} <= {
            p.name for p in out.iterdir()}
        cmd = [*cmd, "--force"]
    done = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (out / "run.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # no leftover folder
