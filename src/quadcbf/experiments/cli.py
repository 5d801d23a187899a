"""CLI subcommands of the experiments package: ``campaign``, ``sweep``, ``report`` and
``replay``.

Exit codes: 0 when every planned trial has a row (error rows included: a trial that raised
is a result), 1 when the executor itself failed (a worker died, the cluster went away; the
finished trials are saved and the same command resumes), 2 for bad input (one line on
stderr), 130 when interrupted. ``replay``: 0 when the re-flown trial equals its row in the
table, 1 when it does not, 2 for bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from quadcbf.engine_names import add_engine_argument
from quadcbf.errors import QuadcbfError

#: An executor that failed (a lost scheduler, a pool that cannot run a trial): one line, exit 2
#: as for bad input; the finished trials are kept, and a rerun resumes.
EXIT_EXECUTION_FAILED = 2
DEFAULT_ROOT = Path("results")
#: the folder of a results folder that ``--keep-logs`` writes each trial's run folder into
RUNS = "runs"
#: ``quadcbf replay``: the replay differs from the table (a flight that is not reproduced)
EXIT_NOT_IDENTICAL = 1


def _duration(seconds: float) -> str:
    s = round(seconds)
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else (f"{m}m{s:02d}s" if m else f"{seconds:.1f}s")


def _executor_kind(args: argparse.Namespace) -> str:
    """``pool``, ``serial`` or ``dask``: the executor the options ask for."""
    kind = args.executor
    if args.scheduler:
        if kind not in (None, "dask"):
            raise QuadcbfError(f"--scheduler: cannot be combined with --executor {kind}")
        kind = "dask"
    return str(kind or "pool")


def _executor(args: argparse.Namespace) -> Any:
    from quadcbf.experiments.executors import DaskExecutor
    from quadcbf.experiments.executors import PoolExecutor
    from quadcbf.experiments.executors import SerialExecutor

    kind = _executor_kind(args)
    if not 0 < args.scheduler_timeout <= 86400:
        raise QuadcbfError("--scheduler-timeout: must be between 0 and 86400 seconds")
    if kind == "dask":
        if not args.scheduler:
            raise QuadcbfError("--executor dask: give the cluster with --scheduler ADDRESS")
        if args.workers is not None:
            raise QuadcbfError("--workers: the Dask cluster decides its workers")
        return DaskExecutor(args.scheduler, timeout=args.scheduler_timeout)
    if kind == "serial":
        if args.workers is not None:
            raise QuadcbfError("--workers: not used with --executor serial")
        return SerialExecutor()
    return PoolExecutor(args.workers)


def _list_specs() -> int:
    import yaml

    from quadcbf.experiments.spec import _builtin_text
    from quadcbf.experiments.spec import builtin_specs

    for name in builtin_specs():
        data = yaml.safe_load(_builtin_text(name)) or {}
        kind = "sweep" if ("grid" in data or "random" in data) else "campaign"
        print(f"{name:<14} {kind:<9} {data.get('description', '')}")
    return 0


def _print_plan(plan: Any, out: Path) -> None:
    from quadcbf.experiments.store import ResultsFolder

    done = ResultsFolder(out).finished()
    cells: Counter[tuple[str, str]] = Counter()
    cells_done: Counter[tuple[str, str]] = Counter()
    for t in plan.trials:
        cells[(t.family, t.setting)] += 1
        if t.trial_id in done:
            cells_done[(t.family, t.setting)] += 1
    wf = max([6] + [len(f) for f, _ in cells])
    ws = max([7] + [len(s) for _, s in cells])
    print(f"  {'family':<{wf}}  {'setting':<{ws}}  trials  done")
    for (f, s), n in cells.items():
        print(f"  {f:<{wf}}  {s:<{ws}}  {n:>6}  {cells_done[(f, s)]:>4}")
    for sk in plan.skipped:
        print(f"  skipped sweep point {sk.point} ({sk.label}): {sk.message}")
    print(f"  {len(plan.trials)} trials, {sum(cells_done.values())} already in {out}")


def _run(args: argparse.Namespace, kind: str) -> int:
    if args.spec is None:
        if getattr(args, "list", False):
            return _list_specs()
        raise QuadcbfError(f"{kind}: give a spec (a YAML file or a built-in; see --list)")
    if args.dry_run or _executor_kind(args) != "pool":
        return _campaign(args, kind)
    from quadcbf.experiments import pool_server

    # the server boots (~1.5 s: the flight chain's imports, the kernels, a warm-up flight)
    # while this process imports, loads and plans the spec and prepares the folder; if any
    # of that fails, the server is stopped at once (it would hold stderr until it booted)
    pool_server.start_pool_server()
    try:
        return _campaign(args, kind)
    except BaseException:
        pool_server.stop_pool_server()
        raise


def _campaign(args: argparse.Namespace, kind: str) -> int:
    """Load, plan and run ``args.spec`` (a ``kind`` spec); the pool's fork server, if any,
    is already booting (:func:`_run`)."""
    from quadcbf.experiments.campaign import run_plan
    from quadcbf.experiments.executors import ExecutionError
    from quadcbf.experiments.plan import plan as make_plan
    from quadcbf.experiments.spec import load_spec

    spec, folder = load_spec(args.spec, kind, args.trials, args.set)  # type: ignore[arg-type]
    plan = make_plan(spec, folder)
    out = Path(args.out) if args.out else DEFAULT_ROOT / spec.name
    for sk in plan.skipped:
        print(f"quadcbf: note: sweep point {sk.point} ({sk.label}) skipped: {sk.message}",
              file=sys.stderr)
    if args.dry_run:
        print(f"{kind} {spec.name}: {len(plan.trials)} trials -> {out}")
        _print_plan(plan, out)
        return 0
    if args.engine != "auto":
        plan.trials[:] = [dataclasses.replace(t, engine=args.engine) for t in plan.trials]
    if args.keep_logs:  # each worker writes its trial's run folder to OUT/runs/<id>
        runs = str((out / RUNS).resolve())
        plan.trials[:] = [dataclasses.replace(t, log_dir=runs) for t in plan.trials]
    from quadcbf.experiments.store import ResultsFolder

    executor = _executor(args)
    if not getattr(executor, "preloads_kernels", False):
        from quadcbf.engine import warm_up

        warm_up()  # compile or load the kernels once here, before the workers start
    try:
        os.close(ResultsFolder(out).prepare())  # a file, a read-only place: one line, now
    except QuadcbfError:
        close = getattr(executor, "close", None)
        if close is not None:
            close()
        raise
    print(f"{kind} {spec.name}: {len(plan.trials)} trials on {executor.describe()} "
          f"({args.engine} engine) -> {out}", file=sys.stderr)
    try:
        summary = run_plan(plan, out, executor, retry_errors=args.retry_errors)
    except ExecutionError as exc:
        print(f"quadcbf: error: {exc}; the finished trials are saved in {out}: run the same "
              "command again to run the rest", file=sys.stderr)
        return EXIT_EXECUTION_FAILED
    except KeyboardInterrupt:
        print(f"quadcbf: the finished trials are saved in {out}: run the same command again "
              "to run the rest", file=sys.stderr)
        raise
    finally:
        close = getattr(executor, "close", None)
        if close is not None:
            close()
    print(f"{kind} {spec.name}: {summary.planned} trials, {summary.already_done} already done, "
          f"ran {summary.ran} ({summary.failed} errors) in {_duration(summary.wall_time_s)}")
    errors = summary.meta["trials_failed"]
    if errors:
        print(f"  {errors} error rows in the table (status=error; see the message column"
              + ("; --retry-errors reruns them)" if not args.retry_errors else ")"))
    print(f"  table {out / 'results.parquet'} (csv: {out / 'results.csv'})")
    if args.report:
        return _report(out, None, quiet=True)
    return 0


def cmd_campaign(args: argparse.Namespace) -> int:
    """``quadcbf campaign SPEC``."""
    return _run(args, "campaign")


def cmd_sweep(args: argparse.Namespace) -> int:
    """``quadcbf sweep SPEC``."""
    return _run(args, "sweep")


def _report(results: Path, out: Path | None, quiet: bool) -> int:
    from quadcbf.experiments.report import write_report

    rep = write_report(results, out)
    if not quiet:
        print(rep.text)
    print(f"  report {rep.path}")
    for fig in rep.figures:
        print(f"  figure {fig}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """``quadcbf report RESULTS``."""
    return _report(Path(args.results), Path(args.out) if args.out else None, args.quiet)


def cmd_replay(args: argparse.Namespace) -> int:
    """``quadcbf replay RESULTS TRIAL_ID``: re-fly one trial and compare it with the table."""
    from quadcbf.cli import _plot
    from quadcbf.cli import _scene
    from quadcbf.cli import _summary
    from quadcbf.cli import command_record
    from quadcbf.experiments.replay import replay_trial
    from quadcbf.experiments.replay import table_row
    from quadcbf.experiments.trial import trial_folder_name
    from quadcbf.results.run_dir import check_out

    tid = str(table_row(Path(args.results), args.trial_id)[0]["trial_id"])
    out = Path(args.out) if args.out else Path("runs") / f"replay-{trial_folder_name(tid)}"
    check_out(out, args.force)  # before the flight: refuse a folder it must not replace
    rep = replay_trial(Path(args.results), tid)
    record = command_record(args)
    record["replay_of"] = {"results": str(rep.results.resolve()), "trial_id": tid,
                           "family": rep.trial.family, "setting": rep.trial.setting,
                           "trial_overrides": rep.trial.overrides}
    rep.result.write(out, force=args.force, record=record)
    print(_summary(rep.result.scenario.name, rep.result.metrics))
    print(f"  trial {tid[:16]} ({rep.trial.family} / {rep.trial.setting}, seed "
          f"{rep.trial.seed}, {rep.result.engine} engine) written to {out}")
    if args.plot:
        _plot(out)
    if args.animate:
        from quadcbf.figures import animate
        from quadcbf.results.run_dir import read_run

        log, metrics, scenario = read_run(out)
        print(f"  animation {animate(log, _scene(scenario, metrics), out / 'animation.gif')}")
    if rep.identical:
        print(f"  identical to the table: {len(rep.compared)} columns compared (wall-clock "
              "times left out), all equal")
        return 0
    print(f"  NOT identical to the table: {len(rep.mismatches)} of {len(rep.compared)} "
          "columns differ:")
    for m in rep.mismatches:
        print(f"    {m.column}: table {m.stored!r}, replay {m.replayed!r}")
    return EXIT_NOT_IDENTICAL


def _add_run_command(
    sub: Any, kind: str, about: str, func: Callable[[argparse.Namespace], int]
) -> None:
    """Register ``kind`` (``campaign`` or ``sweep``): a spec flown as resumable trials."""
    p = sub.add_parser(kind, help=about)
    p.add_argument("spec", nargs="?", help=f"{kind} spec: a built-in name or a YAML file")
    p.add_argument("--out", help="results folder (default: results/NAME); rerunning the same "
                   "command there runs only the missing trials")
    p.add_argument("--trials", type=int, help="seeds per family (overrides the spec's trials)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting in every trial, applied last, e.g. duration=5 "
                   "(repeatable)")
    p.add_argument("--executor", choices=["pool", "serial", "dask"],
                   help="where trials run (default: pool; dask with --scheduler)")
    p.add_argument("--workers", type=int, help="pool size (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on the Dask cluster of this scheduler (e.g. tcp://10.0.0.5:8786)")
    p.add_argument("--scheduler-timeout", type=float, default=20.0, metavar="S",
                   help="seconds to wait for the scheduler and a first worker (default 20)")
    add_engine_argument(p)
    p.add_argument("--retry-errors", action="store_true",
                   help="also rerun the trials recorded as errors")
    p.add_argument("--dry-run", action="store_true",
                   help="print the plan (cells, trials, how many are done) and stop")
    p.add_argument("--report", action="store_true", help="write the report when done")
    p.add_argument("--keep-logs", action="store_true",
                   help=f"also write each trial's run folder (step log, metrics, scenario) to "
                   f"OUT/{RUNS}/<first 16 digits of the trial id>")
    p.add_argument("--list", action="store_true", help="list the built-in specs")
    p.set_defaults(func=func)


def add_commands(sub: Any) -> None:
    """Register the experiment subcommands on the CLI's subparsers."""
    _add_run_command(sub, "campaign", "run seeded trials of scenario families under "
                     "controller settings (resumable)", cmd_campaign)
    _add_run_command(sub, "sweep", "run a grid or random sweep of settings over the same "
                     "seeded scenarios (resumable)", cmd_sweep)

    p = sub.add_parser("report", help="summary tables and figures of a results folder")
    p.add_argument("results", help="a results folder or its results.parquet")
    p.add_argument("--out", help="report folder (default: RESULTS/report)")
    p.add_argument("--quiet", action="store_true", help="do not print the tables")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("replay", help="re-fly one trial of a results folder exactly (its "
                       "spec, seed and engine) and check it against the table")
    p.add_argument("results", help="a results folder or its results.parquet")
    p.add_argument("trial_id", metavar="TRIAL_ID",
                   help="the trial's identity, or a prefix naming one trial (e.g. the 16 "
                   "digits the report prints)")
    p.add_argument("--out", help="run folder to write (default: runs/replay-ID)")
    p.add_argument("--force", action="store_true", help="overwrite an existing run folder")
    p.add_argument("--plot", action="store_true", help="also write the figures")
    p.add_argument("--animate", action="store_true", help="also write animation.gif")
    p.set_defaults(func=cmd_replay)
