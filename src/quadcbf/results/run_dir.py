"""A run folder: the step log (``log.npz`` and ``log.parquet``), ``metrics.json``, the
resolved scenario and a run record.

A folder is written under a temporary name (``.NAME.tmp-PID``) and renamed into place when
complete, so an interrupted run never leaves a half-written folder where a finished one is
expected; what a killed writer leaves is removed by the next write of the same folder. An
existing run is never overwritten unless asked (``force``), and a folder that is not a run
folder (no ``run.json``) is never replaced or deleted.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import re
import shutil
import zipfile
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from quadcbf.errors import QuadcbfError
from quadcbf.results.atomic import fsync_dir
from quadcbf.results.atomic import process_alive
from quadcbf.results.log import RunLog

LOG_FILE = "log.npz"
#: the same step log as Parquet, with units and enum labels (:mod:`.log_parquet`)
LOG_PARQUET_FILE = "log.parquet"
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
    """Seed, package version, QP solver and its version, the platform of a run, the git
    commit of the source tree (``None`` outside a git checkout) and the version of every
    installed dependency of the package."""
    solver_dist = solver.split(":", 1)[-1]
    rec: dict[str, Any] = {
        "quadcbf_version": _version("quadcbf"),
        "seed": seed,
        "solver": solver,
        "solver_version": _version(solver_dist),
        "numpy_version": np.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "outcome": outcome,
    }
    rec.update(source_commit(Path(__file__).resolve().parents[1]))
    rec["dependencies"] = dependency_versions()
    if extra:
        rec.update(extra)
    return rec


_REQUIREMENT_NAME = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)")


def dependency_versions(dist: str = "quadcbf") -> dict[str, str]:
    """``{name: version}`` of the requirements of ``dist`` (its metadata's
    ``Requires-Dist``): every unconditional one (``"not installed"`` when missing) and
    each optional one (an extra's) that is installed; ``{}`` when ``dist`` itself is not
    installed."""
    try:
        requires = metadata.requires(dist) or []
    except metadata.PackageNotFoundError:
        return {}
    out: dict[str, str] = {}
    for req in requires:
        match = _REQUIREMENT_NAME.match(req)
        if match is None:
            continue
        name = match.group(1)
        optional = ";" in req and "extra" in req.split(";", 1)[1]
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            if not optional:
                out[name] = "not installed"
    return dict(sorted(out.items()))


def source_commit(source: Path) -> dict[str, Any]:
    """``git_commit`` (the checkout's HEAD) and ``git_dirty`` (uncommitted changes in the
    package's files) of the git checkout that tracks the package folder ``source``; both
    ``None`` when it is not a tracked file of a git checkout (an installed wheel, no
    ``git`` program, a package copied into someone else's repository)."""
    import subprocess

    unknown: dict[str, Any] = {"git_commit": None, "git_dirty": None}

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", "-C", str(source), *args], capture_output=True, text=True, timeout=10,
                check=False,
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout if done.returncode == 0 else None

    if not source.is_dir():
        return unknown
    # tracked: the folder must be in the checkout's index, not merely under its root
    if not (git("ls-files", "--", ".") or "").strip():
        return unknown
    head = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no", "--", ".")
    if head is None:
        return unknown
    return {"git_commit": head.strip(), "git_dirty": None if status is None else bool(status)}


def json_default(x: Any) -> Any:
    """JSON for numpy scalars (``json.dumps(..., default=json_default)``)."""
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


RUN_FILES = (LOG_FILE, LOG_PARQUET_FILE, METRICS_FILE, SCENARIO_FILE, RECORD_FILE)
_TMP = ".tmp-"
_OLD = ".old-"


def safe_folder_name(name: str, limit: int = 80) -> str:
    """``name`` as one safe folder name: letters, digits and ``_.+=,-`` kept, anything
    else (``/``, ``..``, spaces, control characters) replaced by ``_``; no leading dot
    or dash; never empty."""
    out = re.sub(r"[^A-Za-z0-9_.+=,-]", "_", name)
    out = out.lstrip(".-")[:limit]
    return out or "run"


def is_run_folder(path: Path) -> bool:
    """Whether ``path`` is a folder this package wrote: a run folder with its record."""
    return path.is_dir() and (path / RECORD_FILE).is_file()


def _leftovers(out_dir: Path) -> list[tuple[Path, str, int]]:
    """Temporary and replaced copies of ``out_dir`` left by a writer (``.NAME.tmp-PID``,
    ``.NAME.old-PID``): (path, kind, pid)."""
    found = []
    prefix = f".{out_dir.name}"
    with contextlib.suppress(OSError):
        for p in out_dir.parent.iterdir():
            for kind in (_TMP, _OLD):
                head = prefix + kind
                if p.name.startswith(head) and p.name[len(head):].isdigit():
                    found.append((p, kind, int(p.name[len(head):])))
    return found


def clean_leftovers(out_dir: Path) -> None:
    """Remove what a killed writer of ``out_dir`` left (its temporary folder; a replaced
    run it had set aside, or put that run back if the new one never arrived)."""
    for p, kind, pid in _leftovers(out_dir):
        if pid == os.getpid() or process_alive(pid):
            continue
        if kind == _OLD and not out_dir.exists() and is_run_folder(p):
            with contextlib.suppress(OSError):
                p.rename(out_dir)  # killed between the two renames: the old run is back
            continue
        if kind == _TMP or is_run_folder(p):
            shutil.rmtree(p, ignore_errors=True)


def check_out(out_dir: Path, force: bool) -> Path:
    """Refuse an output folder that cannot be written or would lose files; returns the
    folder as an absolute path. ``force`` replaces only a previous run folder."""
    out_dir = Path(os.path.abspath(out_dir))
    if out_dir.exists() and not out_dir.is_dir():
        raise QuadcbfError(f"out: '{out_dir}' exists and is not a folder")
    cwd = Path(os.path.abspath(os.getcwd()))
    if out_dir == cwd or out_dir in cwd.parents or out_dir.parent == out_dir:
        raise QuadcbfError(
            f"out: '{out_dir}' is the current folder or holds it: choose a new folder"
        )
    if out_dir.is_dir():
        try:
            entries = list(out_dir.iterdir())
        except OSError as exc:
            raise QuadcbfError(f"out: cannot read '{out_dir}': {exc.strerror}") from None
        if entries and not force:
            raise QuadcbfError(
                f"out: '{out_dir}' already holds files (choose another folder or --force)"
            )
        if entries and not is_run_folder(out_dir):
            raise QuadcbfError(
                f"out: '{out_dir}' is not a run folder (no {RECORD_FILE}): --force replaces "
                "only a previous run, never other files"
            )
    return out_dir


def write_run(
    out_dir: Path,
    log: RunLog,
    metrics: dict[str, Any],
    scenario: dict[str, Any],
    record: dict[str, Any],
    force: bool = False,
) -> Path:
    """Write a complete run folder at ``out_dir`` (atomically: temp folder, then rename).

    An existing non-empty folder is replaced only with ``force`` and only if it is a run
    folder; it is set aside under a temporary name until the new one is in place, so a
    kill at any moment leaves the old run or the new one (the next write cleans up)."""
    out_dir = check_out(Path(out_dir), force)
    parent = out_dir.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        clean_leftovers(out_dir)
        tmp = parent / f".{out_dir.name}{_TMP}{os.getpid()}"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        try:
            log.save(tmp / LOG_FILE)
            log.save_parquet(tmp / LOG_PARQUET_FILE)
            _write_text(tmp / METRICS_FILE,
                        json.dumps(metrics, indent=2, default=json_default) + "\n")
            _write_text(tmp / SCENARIO_FILE, yaml.safe_dump(scenario, sort_keys=False))
            _write_text(tmp / RECORD_FILE, json.dumps(record, indent=2) + "\n")
            fsync_dir(tmp)
            old = None
            if out_dir.exists():
                check_out(out_dir, force)  # still a run folder, after the flight
                if any(out_dir.iterdir()):
                    old = parent / f".{out_dir.name}{_OLD}{os.getpid()}"
                    out_dir.rename(old)
                else:
                    out_dir.rmdir()
            tmp.rename(out_dir)
            fsync_dir(parent)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        where = exc.filename or out_dir
        raise QuadcbfError(f"out: cannot write '{where}': {exc.strerror or exc}") from None
    return out_dir


def _write_text(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


def read_run(run_dir: Path) -> tuple[RunLog, dict[str, Any], dict[str, Any]]:
    """The log, metrics and resolved scenario dict of a run folder."""
    run_dir = Path(run_dir)
    if not (run_dir / LOG_FILE).exists():
        raise QuadcbfError(f"run: '{run_dir}' is not a run folder (no {LOG_FILE})")
    from quadcbf.scenarios.loader import load_yaml

    try:
        log = RunLog.load(run_dir / LOG_FILE)
        metrics = json.loads((run_dir / METRICS_FILE).read_text())
        scenario = load_yaml((run_dir / SCENARIO_FILE).read_text(), str(run_dir), "run")
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise QuadcbfError(f"run: cannot read the run folder '{run_dir}': {exc}") from None
    if not isinstance(metrics, dict) or not isinstance(scenario, dict):
        raise QuadcbfError(f"run: '{run_dir}' holds a damaged metrics.json or scenario.yaml")
    return log, metrics, scenario
