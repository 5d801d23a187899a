"""The start-up of ``quadcbf campaign`` and ``quadcbf sweep``: a campaign on the local
process pool starts the pool's fork server before its executor runs (the server imports the
flight chain and loads the kernels while this process prepares the campaign), and a dry run
or another executor starts none.

No test here times anything (the machine is shared): each checks what is started, and when.
"""

from __future__ import annotations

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
