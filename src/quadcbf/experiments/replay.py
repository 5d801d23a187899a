"""Re-flying one trial of a results folder, exactly: ``quadcbf replay RESULTS TRIAL_ID``.

The trial is looked up in the folder's table by its identity (the 64 hex digits, or a
prefix of them that names one trial, such as the 16 the report prints), re-planned from the
spec the results carry (the plan rebuilds the same validated scenario, and the identity,
the SHA-256 of that scenario, is checked), and flown on the engine that flew it. The
replay's columns are then compared one by one with the table's row: every column except
the wall-clock ones (:func:`~quadcbf.experiments.trial.nondeterministic`) must be equal,
floats bit for bit (same config + seed = same flight).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadcbf.errors import QuadcbfError
from quadcbf.experiments.plan import Trial
from quadcbf.experiments.trial import base_row
from quadcbf.experiments.trial import fly_trial
from quadcbf.experiments.trial import nondeterministic
from quadcbf.results.run_dir import json_default

#: the shortest trial-id prefix accepted
MIN_PREFIX = 4


@dataclass(frozen=True)
class Mismatch:
    """A column whose replayed value differs from the table's."""

    column: str
    stored: Any
    replayed: Any


@dataclass
class Replay:
    """A re-flown trial: the trial, the table's row, the replay's row and flight, and the
    columns that differ (none for an exact replay)."""

    trial: Trial
    results: Path
    stored: dict[str, Any]
    row: dict[str, Any]
    result: Any  # quadcbf.runner.RunResult
    compared: list[str]
    mismatches: list[Mismatch]

    @property
    def identical(self) -> bool:
        """Whether every compared column is equal."""
        return not self.mismatches


def table_row(results: Path | str, trial_id: str) -> tuple[dict[str, Any], dict[str, Any], Path]:
    """The table's row of the trial ``trial_id`` (its identity or a unique prefix), the
    results' metadata and the results folder; raises :class:`QuadcbfError` naming the
    problem (no such folder, no such trial, a prefix that names several)."""
    import pyarrow.parquet as pq

    from quadcbf.experiments.store import TABLE
    from quadcbf.experiments.store import read_results

    wanted = trial_id.strip().lower()
    if not re.fullmatch(rf"[0-9a-f]{{{MIN_PREFIX},64}}", wanted):
        raise QuadcbfError(
            f"trial_id: '{trial_id}' is not a trial identity (at least {MIN_PREFIX} of its "
            "64 hex digits, as the report's worst-trials table prints them)"
        )
    _, meta, folder = read_results(results)
    rows = pq.read_table(folder / TABLE).to_pylist()
    found = [r for r in rows if str(r.get("trial_id", "")).startswith(wanted)]
    if not found:
        raise QuadcbfError(f"trial_id: no trial '{trial_id}' in {folder} ({len(rows)} trials)")
    if len(found) > 1:
        raise QuadcbfError(
            f"trial_id: '{trial_id}' names {len(found)} trials in {folder}: give more digits"
        )
    return found[0], meta, folder


def planned_trial(meta: dict[str, Any], trial_id: str) -> Trial:
    """The trial ``trial_id`` as the spec in the results' metadata plans it."""
    from pydantic import ValidationError

    from quadcbf.experiments.plan import plan
    from quadcbf.experiments.spec import CampaignSpec
    from quadcbf.experiments.spec import SweepSpec
    from quadcbf.scenarios.loader import format_validation_error

    spec = meta.get("spec")
    if not spec:
        raise QuadcbfError("results: the table carries no spec to re-plan the trial from")
    model = SweepSpec if meta.get("kind") == "sweep" else CampaignSpec
    folder = meta.get("spec_folder")
    try:
        trials = plan(model.model_validate(spec), Path(folder) if folder else None).trials
    except ValidationError as exc:
        raise QuadcbfError(format_validation_error(exc, prefix="results: spec")) from None
    except QuadcbfError as exc:
        raise QuadcbfError(f"results: the spec cannot be re-planned: {exc}") from None
    for t in trials:
        if t.trial_id == trial_id:
            return t
    raise QuadcbfError(
        f"trial_id: today's plan of the results' spec has no trial {trial_id[:16]} (its "
        "scenario resolves differently now: a changed default or base scenario file)"
    )


def _as_stored(row: dict[str, Any]) -> dict[str, Any]:
    # the form a part keeps (JSON: numpy scalars as numbers), which the table is built from
    out: dict[str, Any] = json.loads(json.dumps(row, default=json_default))
    return out


def same_value(stored: Any, replayed: Any) -> bool:
    """Whether a table value equals a replayed one: numbers exactly (NaN equals NaN, a bool
    only a bool), lists element by element, and a value the table had to keep as JSON
    text equal to the replayed value's JSON."""
    if isinstance(stored, str) and not isinstance(replayed, str) and replayed is not None:
        return stored == json.dumps(replayed, default=json_default)
    if isinstance(stored, bool) or isinstance(replayed, bool):
        return type(stored) is type(replayed) and stored == replayed
    if isinstance(stored, int | float) and isinstance(replayed, int | float):
        if isinstance(stored, float) and isinstance(replayed, float) and math.isnan(stored):
            return math.isnan(replayed)
        return stored == replayed
    if isinstance(stored, list) and isinstance(replayed, list):
        return len(stored) == len(replayed) and all(
            same_value(a, b) for a, b in zip(stored, replayed, strict=True)
        )
    if isinstance(stored, dict) and isinstance(replayed, dict):
        return stored.keys() == replayed.keys() and all(
            same_value(stored[k], replayed[k]) for k in stored
        )
    return bool(stored == replayed) and type(stored) is type(replayed)


def compare_rows(stored: dict[str, Any], replayed: dict[str, Any]) -> tuple[list[str],
                                                                           list[Mismatch]]:
    """The columns compared (both rows' columns, less the wall-clock ones and the private
    ``_`` ones; a column one row lacks is ``None`` in it) and those that differ."""
    columns = sorted(
        c for c in set(stored) | set(replayed) if not c.startswith("_") and not nondeterministic(c)
    )
    bad = [
        Mismatch(c, stored.get(c), replayed.get(c)) for c in columns
        if not same_value(stored.get(c), replayed.get(c))
    ]
    return columns, bad


def replay_trial(results: Path | str, trial_id: str) -> Replay:
    """Re-fly trial ``trial_id`` of the results folder ``results`` (see the module
    docstring) and compare it with the table. Raises :class:`QuadcbfError` when the trial
    cannot be found or re-planned, or when its flight raises."""
    from quadcbf.experiments.trial import _one_line
    from quadcbf.experiments.trial import _version

    stored, meta, folder = table_row(results, trial_id)
    full_id = str(stored["trial_id"])
    trial = planned_trial(meta, full_id)
    engine = stored.get("engine") or trial.engine  # the engine that flew it (python, compiled)
    trial = dataclasses.replace(trial, engine=str(engine), log_dir="")
    row = base_row(trial)
    row["quadcbf_version"] = _version()
    try:
        result = fly_trial(trial, row)
    except Exception as exc:
        recorded = f" (recorded as: {stored.get('message')})" if stored.get("message") else ""
        raise QuadcbfError(
            f"replay: trial {full_id[:16]} raised: {_one_line(exc)}{recorded}"
        ) from None
    columns, bad = compare_rows(stored, _as_stored(row))
    return Replay(trial, folder, stored, row, result, columns, bad)
