"""One trial, as a worker flies it: validate → run → one flat row.

:func:`run_trial` is a top-level function of plain data in and plain data out, so a local
process pool and a Dask cluster can both ship it. It never raises for a failing flight: any
``Exception`` becomes an error row (``status = "error"`` and the message), so a campaign
goes on. ``KeyboardInterrupt`` and ``SystemExit`` are not caught: an interrupted trial is
not a finished one.
"""

from __future__ import annotations

import hashlib
import time
import traceback
from typing import Any

from quadcbf.experiments.plan import Trial
from quadcbf.experiments.plan import canonical_json
from quadcbf.experiments.plan import config_columns

#: Columns whose values are measured wall-clock times: they differ from run to run by
#: nature, so they are kept in the table but left out of every identity and equality check.
WALL_CLOCK_EXACT = ("wall_time_s", "planner_time_p50_ms", "planner_time_max_ms")
WALL_CLOCK_SUFFIX = "_us"

#: The columns that describe the trial (before the metrics), in table order.
ID_COLUMNS = (
    "trial_id", "campaign", "family", "setting", "base_setting", "point", "index", "seed",
    "status", "message",
)
MESSAGE_LIMIT = 500
TRACEBACK_KEY = "_traceback"


def nondeterministic(column: str) -> bool:
    """Whether ``column`` holds a wall-clock measurement (solve, step, planner and trial
    times)."""
    return column in WALL_CLOCK_EXACT or column.endswith(WALL_CLOCK_SUFFIX)


def _version() -> str:
    from quadcbf import __version__

    return __version__


def field_identity(obstacles: list[dict[str, Any]]) -> str:
    """SHA-256 (hex, 16 digits) of the resolved obstacle list: equal fields, equal hashes."""
    return hashlib.sha256(canonical_json(obstacles).encode()).hexdigest()[:16]


def _one_line(exc: BaseException) -> str:
    from quadcbf.errors import QuadcbfError

    text = str(exc) if isinstance(exc, QuadcbfError) else f"{type(exc).__name__}: {exc}"
    text = " ".join(text.split())
    return text if len(text) <= MESSAGE_LIMIT else text[: MESSAGE_LIMIT - 3] + "..."


def label_columns(trial: Trial) -> dict[str, Any]:
    """The columns that name a trial in its spec (not part of its identity): the campaign,
    family, setting and sweep point names, the overrides that made it, its index."""
    row: dict[str, Any] = {
        "trial_id": trial.trial_id,
        "campaign": trial.campaign,
        "family": trial.family,
        "setting": trial.setting,
        "base_setting": trial.base_setting,
        "point": trial.point,
        "index": trial.index,
        "seed": trial.seed,
        "overrides": canonical_json(trial.overrides),
    }
    for key, value in trial.params.items():
        row[f"param.{key}"] = canonical_json(value) if isinstance(value, dict | list) else value
    return row


def relabel(row: dict[str, Any], trial: Trial) -> dict[str, Any]:
    """A stored row with the labels of ``trial`` (the same flight, named by the current
    spec: a renamed setting or a spec reached by other overrides keeps its finished
    trials under the new names)."""
    out = {k: v for k, v in row.items() if not k.startswith("param.")}
    out.update(label_columns(trial))
    return out


def base_row(trial: Trial) -> dict[str, Any]:
    """The columns a trial has before it flies: labels, seed, status."""
    row = label_columns(trial)
    row["status"] = "ok"
    row["message"] = None
    return row


def fly_trial(trial: Trial, row: dict[str, Any], obstacle_columns: bool = True) -> Any:
    """Fly ``trial`` and add its configuration, engine, field identity and metrics to
    ``row``; returns the :class:`quadcbf.runner.RunResult` (raises what the flight raises).
    The one way a trial's columns are made: a campaign and ``quadcbf replay`` share it.
    ``obstacle_columns=False``: the result's log has no per-obstacle columns (for a trial
    whose log is not written; the row is the same, :func:`quadcbf.runner.run`)."""
    from quadcbf.runner import run
    from quadcbf.scenarios.loader import validate

    scenario = validate(trial.scenario)
    row.update(config_columns(scenario))
    result = run(scenario, engine=trial.engine, obstacle_columns=obstacle_columns)
    row["engine"] = result.engine
    obstacles = [o.model_dump(mode="json") for o in result.scenario.obstacles]
    row["field_id"] = field_identity(obstacles)
    row["cfg.n_obstacles"] = len(obstacles)
    metrics = dict(result.metrics)
    metrics.pop("planner_path", None)  # the plan stays in the run folder, not the table
    metrics.pop("planner_plans", None)  # so do the replans
    if metrics.get("collided_with") == "":
        metrics["collided_with"] = None
    row.update(metrics)
    return result


def run_trial(trial: Trial) -> dict[str, Any]:
    """Fly one trial and return its row (an error row if anything in it raises). With
    ``trial.log_dir`` set, the trial's run folder (log, metrics, scenario) is also written
    there, as ``LOG_DIR/<first 16 digits of the trial id>``."""
    row = base_row(trial)
    row["quadcbf_version"] = _version()
    t0 = time.perf_counter()
    try:
        result = fly_trial(trial, row, obstacle_columns=bool(trial.log_dir))
        if trial.log_dir:
            from pathlib import Path

            result.write(Path(trial.log_dir) / trial_folder_name(trial.trial_id), force=True)
    except Exception as exc:
        row["status"] = "error"
        row["message"] = _one_line(exc)
        row[TRACEBACK_KEY] = traceback.format_exc(limit=20)
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def trial_folder_name(trial_id: str) -> str:
    """The run folder name of a trial: the first 16 hex digits of its identity."""
    return trial_id[:16]


def worker_version() -> str:
    """The package version a worker runs (asked of every Dask worker before a campaign)."""
    return _version()
