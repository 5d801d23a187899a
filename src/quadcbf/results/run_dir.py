"""A run folder: the step log, ``metrics.json``, the resolved scenario and a run record.

A folder is written under a temporary name and renamed into place when complete, so an
interrupted run never leaves a half-written folder where a finished one is expected, and
an existing run is never overwritten unless asked.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from quadcbf.errors import QuadcbfError
from quadcbf.results.log import RunLog

LOG_FILE = "log.npz"
METRICS_FILE = "metrics.json"
SCENARIO_FILE = "scenario.yaml"
RECORD_FILE = "run.json"


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


def run_record(
    seed: int, solver: str, outcome: str, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Seed, package version, QP solver and its version, and the platform of a run."""
    solver_dist = solver.split(":", 1)[-1]
    rec = {
        "quadcbf_version": _version("quadcbf"),
        "seed": seed,
        "solver": solver,
        "solver_version": _version(solver_dist),
        "numpy_version": np.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "outcome": outcome,
    }
    if extra:
        rec.update(extra)
    return rec


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def write_run(
    out_dir: Path,
    log: RunLog,
    metrics: dict[str, Any],
    scenario: dict[str, Any],
    record: dict[str, Any],
    force: bool = False,
) -> Path:
    """Write a complete run folder at ``out_dir`` (atomically: temp folder, then rename)."""
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()) and not force:
        raise QuadcbfError(
            f"out: '{out_dir}' already holds files (choose another folder or --force)"
        )
    if out_dir.exists() and not out_dir.is_dir():
        raise QuadcbfError(f"out: '{out_dir}' exists and is not a folder")
    parent = out_dir.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise QuadcbfError(f"out: cannot create '{parent}': {exc.strerror}") from exc
    tmp = parent / f".{out_dir.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    log.save(tmp / LOG_FILE)
    (tmp / METRICS_FILE).write_text(json.dumps(metrics, indent=2, default=_json_default) + "\n")
    (tmp / SCENARIO_FILE).write_text(yaml.safe_dump(scenario, sort_keys=False))
    (tmp / RECORD_FILE).write_text(json.dumps(record, indent=2) + "\n")
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.rename(out_dir)
    return out_dir


def read_run(run_dir: Path) -> tuple[RunLog, dict[str, Any], dict[str, Any]]:
    """The log, metrics and resolved scenario dict of a run folder."""
    run_dir = Path(run_dir)
    if not (run_dir / LOG_FILE).exists():
        raise QuadcbfError(f"run: '{run_dir}' is not a run folder (no {LOG_FILE})")
    log = RunLog.load(run_dir / LOG_FILE)
    metrics = json.loads((run_dir / METRICS_FILE).read_text())
    scenario = yaml.safe_load((run_dir / SCENARIO_FILE).read_text())
    return log, metrics, scenario
