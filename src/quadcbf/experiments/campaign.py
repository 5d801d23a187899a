"""Running a plan: skip what is already done, run the rest, write each row as it finishes,
and compact the table at the end (also when interrupted).

This is the only module that ties a plan, an executor and a results folder together;
it calls :func:`quadcbf.runner.run` only through :func:`~quadcbf.experiments.trial.run_trial`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadcbf.errors import QuadcbfError
from quadcbf.experiments.executors import Executor
from quadcbf.experiments.plan import Plan
from quadcbf.experiments.plan import trial_identity
from quadcbf.experiments.store import ResultsFolder
from quadcbf.experiments.store import load_table_writer


@dataclass
class Summary:
    """What a campaign run did."""

    out: Path
    planned: int
    already_done: int
    ran: int
    failed: int
    rows: int
    complete: bool
    wall_time_s: float
    meta: dict[str, Any]


def metadata(plan: Plan, executor_name: str) -> dict[str, Any]:
    """The provenance every results file carries: version, spec, skipped sweep points."""
    from quadcbf import __version__

    spec = plan.spec.model_dump(mode="json")
    return {
        "quadcbf_version": __version__,
        "kind": plan.kind,
        "name": plan.spec.name,
        "spec": spec,
        "spec_sha256": trial_identity(spec),
        "trials_planned": len(plan.trials),
        "families": [f.name for f in plan.spec.families],
        "settings": sorted({t.setting for t in plan.trials}),
        "sweep_points": [dict(p) for p in plan.points],
        "skipped_points": [s.as_dict() for s in plan.skipped],
        "executor": executor_name,
        # where the spec's relative scenario paths are read from: `quadcbf replay` re-plans
        "spec_folder": None if plan.folder is None else str(plan.folder),
    }


def _progress(total: int, label: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="trial", desc=label, file=sys.stderr, disable=None,
                smoothing=0.1, dynamic_ncols=True)


def run_plan(
    plan: Plan,
    out: Path,
    executor: Executor,
    retry_errors: bool = False,
    progress: bool = True,
    order: list[int] | None = None,
) -> Summary:
    """Run the trials of ``plan`` that ``out`` does not hold yet, with ``executor``.

    ``retry_errors`` also reruns the trials recorded as errors. ``order`` (indices into the
    plan) changes the submission order (tests use it to show the order does not matter).
    """
    folder = ResultsFolder(out)
    t0 = time.perf_counter()
    ids = plan.ids()
    with folder.locked():
        finished = folder.finished(quarantine=True)
        keep = {
            i for i, row in finished.items()
            if not (retry_errors and row.get("status") == "error")
        }
        trials = plan.trials if order is None else [plan.trials[i] for i in order]
        todo = [t for t in trials if t.trial_id not in keep]
        done_before = len(ids) - len(todo)
        meta = metadata(plan, executor.name)
        ran = failed = 0
        bar = _progress(len(todo), plan.spec.name) if progress and todo else None
        load_table_writer()  # while the pool's fork server boots (experiments.cli starts it)
        failing = True
        try:
            for _trial, row in executor.run(todo):
                try:
                    folder.write_part(row)
                except OSError as exc:
                    raise QuadcbfError(
                        f"out: cannot write in '{out}': {exc.strerror or exc} (the {ran} "
                        "trials finished so far are saved; rerun to fly the rest)"
                    ) from None
                ran += 1
                if row.get("status") == "error":
                    failed += 1
                if bar is not None:
                    bar.update(1)
                    if failed:
                        bar.set_postfix(errors=failed)
            failing = False
        finally:
            if bar is not None:
                bar.close()
            try:
                rows, meta = folder.compact(plan.trials, meta)
            except OSError as exc:
                if not failing:
                    raise QuadcbfError(
                        f"out: cannot write the table in '{out}': {exc.strerror or exc} (the "
                        "trials are saved in parts/; rerun to write the table)"
                    ) from None
                # already failing: keep the first error, the parts are saved
    return Summary(
        out=Path(out), planned=len(ids), already_done=done_before, ran=ran, failed=failed,
        rows=rows, complete=bool(meta["complete"]), wall_time_s=time.perf_counter() - t0,
        meta=meta,
    )

