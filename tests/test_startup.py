"""The start-up of ``quadcbf campaign`` and ``quadcbf sweep``: a campaign on the local
process pool starts the pool's fork server before its executor runs (the server imports the
flight chain and loads the kernels while this process prepares the campaign), and a dry run
or another executor starts none; the package's first imports do not load numba.

No test here times anything (the machine is shared): each checks what is started, and when.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest

from quadcbf.cli import main
from quadcbf.experiments import executors
from quadcbf.experiments.executors import SerialExecutor
from quadcbf.experiments.plan import Trial

#: one short trial: what the command does before and around its executor is the subject
ONE = "name: one\ntrials: 1\nset: {duration: 0.2}\nfamilies:\n  - name: f\n"


@pytest.fixture
def events(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """What the command did, in order: ``server`` each time it started the fork server and
    ``run`` when the pool executor ran (in this process, so no process is started)."""
    seen: list[str] = []

    def run(
        self: executors.PoolExecutor, trials: Sequence[Trial]
    ) -> Iterator[tuple[Trial, dict[str, Any]]]:
        seen.append("run")
        yield from SerialExecutor().run(trials)

    monkeypatch.setattr(executors, "start_pool_server", lambda: seen.append("server"))
    monkeypatch.setattr(executors.PoolExecutor, "run", run)
    return seen


@pytest.mark.parametrize("kind", ["campaign", "sweep"])
def test_a_pool_campaign_starts_the_fork_server_before_its_executor_runs(
    kind: str, tmp_path: Path, events: list[str]
) -> None:
    text = ONE if kind == "campaign" else ONE + "grid: {duration: [0.2]}\n"
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    assert main([kind, str(spec), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    assert events == ["server", "run"]


@pytest.mark.parametrize("option", [["--dry-run"], ["--executor", "serial"]])
def test_a_dry_run_or_a_serial_campaign_starts_no_fork_server(
    option: list[str], tmp_path: Path, events: list[str]
) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(ONE)
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out"), *option]) == 0
    assert events == []


def _imports(code: str) -> set[str]:
    """The modules a fresh interpreter has imported after running ``code``."""
    done = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sorted(sys.modules)))"],
        capture_output=True, text=True, timeout=120, check=True,
    )
    return set(done.stdout.split())


def test_importing_the_errors_does_not_import_the_flight_chain() -> None:
    loaded = _imports("import quadcbf.errors")
    assert "quadcbf.errors" in loaded
    assert not {"numba", "scipy", "quadcbf.runner", "quadcbf.scenarios"} & loaded


def test_the_package_exports_its_names_on_first_use() -> None:
    import quadcbf
    from quadcbf import FilterResult
    from quadcbf import QuadcbfError
    from quadcbf import RunResult
    from quadcbf import SafetyFilter
    from quadcbf import Scenario
    from quadcbf import builtin_names
    from quadcbf import load_scenario
    from quadcbf import run
    from quadcbf.errors import QuadcbfError as Error
    from quadcbf.filter import SafetyFilter as Filter
    from quadcbf.runner import run as run_

    assert QuadcbfError is Error and SafetyFilter is Filter and run is run_
    assert quadcbf.run is run and quadcbf.load_scenario is load_scenario
    assert {FilterResult, RunResult, Scenario, builtin_names} and "tuned" in builtin_names()
    assert set(quadcbf.__all__) <= set(dir(quadcbf))
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        _ = quadcbf.no_such_name  # type: ignore[attr-defined]
