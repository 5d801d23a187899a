"""The start-up of ``quadcbf campaign`` and ``quadcbf sweep``: a campaign on the local
process pool starts the pool's fork server before its executor runs (the server imports the
flight chain and loads the kernels while this process prepares the campaign), and a dry run
or another executor starts none; the package's first imports do not load numba.

No test here times anything (the machine is shared): each checks what is started, and when.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest

from quadcbf.cli import main
from quadcbf.experiments import executors
from quadcbf.experiments import pool_server
from quadcbf.experiments import spec as spec_module
from quadcbf.experiments.executors import SerialExecutor
from quadcbf.experiments.plan import Trial

#: one short trial: what the command does before and around its executor is the subject
ONE = "name: one\ntrials: 1\nset: {duration: 0.2}\nfamilies:\n  - name: f\n"


@pytest.fixture
def events(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """What the command did, in order: ``server`` and ``stop`` when it started and stopped
    the fork server (neither done here), ``load`` when it loaded the spec and ``run`` when
    the pool executor ran (in this process, so no process is started)."""
    seen: list[str] = []
    load = spec_module.load_spec

    def load_spec(*args: Any) -> Any:
        seen.append("load")
        return load(*args)

    def run(
        self: executors.PoolExecutor, trials: Sequence[Trial]
    ) -> Iterator[tuple[Trial, dict[str, Any]]]:
        seen.append("run")
        yield from SerialExecutor().run(trials)

    monkeypatch.setattr(pool_server, "start_pool_server", lambda: seen.append("server"))
    monkeypatch.setattr(pool_server, "stop_pool_server", lambda: seen.append("stop"))
    monkeypatch.setattr(spec_module, "load_spec", load_spec)
    monkeypatch.setattr(executors.PoolExecutor, "run", run)
    return seen


@pytest.mark.parametrize("kind", ["campaign", "sweep"])
def test_a_pool_campaign_starts_the_fork_server_before_it_loads_the_spec(
    kind: str, tmp_path: Path, events: list[str]
) -> None:
    text = ONE if kind == "campaign" else ONE + "grid: {duration: [0.2]}\n"
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    assert main([kind, str(spec), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    assert events == ["server", "load", "run"]


@pytest.mark.parametrize("option", [["--dry-run"], ["--executor", "serial"]])
def test_a_dry_run_or_a_serial_campaign_starts_no_fork_server(
    option: list[str], tmp_path: Path, events: list[str]
) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(ONE)
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out"), *option]) == 0
    assert events == ["load"]


@pytest.mark.parametrize("case", ["bad spec", "a file as the folder", "zero workers"])
def test_a_pool_campaign_that_fails_before_its_pool_runs_stops_the_fork_server(
    case: str, tmp_path: Path, events: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(ONE + "trails: 3\n" if case == "bad spec" else ONE)
    out = tmp_path / "out"
    if case == "a file as the folder":
        out.write_text("")
    workers = "0" if case == "zero workers" else "1"
    assert main(["campaign", str(spec), "--out", str(out), "--workers", workers]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadcbf: error: "), lines
    assert events == ["server", "load", "stop"]


def test_stopping_a_booting_fork_server_ends_its_process() -> None:
    from multiprocessing import forkserver

    pool_server.start_pool_server()
    pid = forkserver._forkserver._forkserver_pid  # type: ignore[attr-defined]
    assert pid is not None
    pool_server.stop_pool_server()  # while it is still importing the flight chain
    assert forkserver._forkserver._forkserver_pid is None  # type: ignore[attr-defined]
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # gone and reaped
    pool_server.stop_pool_server()  # nothing runs: nothing to do


def test_a_bad_spec_on_the_pool_exits_2_with_one_line_from_a_real_process(
    tmp_path: Path,
) -> None:
    """The command started the fork server before it read the spec: it stops it, so the
    caller (which reads stderr to its end) gets one line and the exit code."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(ONE + "trails: 3\n")
    done = subprocess.run(
        [sys.executable, "-m", "quadcbf.cli", "campaign", str(spec), "--out",
         str(tmp_path / "out"), "--workers", "2"],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert lines == ["quadcbf: error: spec.trails: unknown key"], done.stderr
    assert not (tmp_path / "out").exists()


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


def test_reading_a_scenario_does_not_import_the_flight_construction() -> None:
    loaded = _imports("import quadcbf.scenarios.loader")
    assert "quadcbf.scenarios.schema" in loaded
    assert not {"scipy.linalg", "quadcbf.controllers", "quadcbf.planning", "quadcbf.qp",
                "quadcbf.scenarios.builder"} & loaded


def test_planning_a_campaign_of_random_fields_does_not_import_numba() -> None:
    """The campaign process validates every trial's scenario; without obstacles of its own
    (the random field is drawn in the trial) nothing of that needs numba or the kernels."""
    loaded = _imports(
        "from quadcbf.experiments.spec import load_spec\n"
        "from quadcbf.experiments.plan import plan\n"
        "import quadcbf.experiments.campaign\n"
        "import quadcbf.experiments.executors\n"
        "spec, folder = load_spec('smoke', 'campaign')\n"
        "assert plan(spec, folder).trials\n"
    )
    assert "quadcbf.experiments.campaign" in loaded
    assert not {"numba", "quadcbf.kernels.motion", "quadcbf.world.geometry"} & loaded


def test_a_scenario_with_obstacles_is_still_checked_against_them() -> None:
    from quadcbf.errors import QuadcbfError
    from quadcbf.scenarios import validate

    with pytest.raises(QuadcbfError, match=r"start: .* is inside obstacle 0"):
        validate({"start": [2.0, 5.0], "obstacles": [{"radius": 0.5, "position": [2.0, 5.0]}]})


@pytest.mark.parametrize("first", ["import quadcbf.scenarios.builder",
                                   "from quadcbf.scenarios.builder import make_arena",
                                   "from quadcbf.scenarios import Setup", "pass"])
def test_the_scenarios_build_is_the_function_whatever_was_imported_first(first: str) -> None:
    loaded = _imports(
        f"{first}\n"
        "import quadcbf.scenarios as s\n"
        "from quadcbf.scenarios import build\n"
        "from quadcbf.scenarios.builder import build as b\n"
        "assert build is b and s.build is b and callable(b), build\n"
        "from quadcbf.scenarios import *\n"
        "assert {n for n in s.__all__ if n not in globals()} == set()\n"
    )
    assert "quadcbf.scenarios.builder" in loaded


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


def test_the_fork_server_is_started_before_numpy_is_imported() -> None:
    """``quadcbf campaign`` reaches the fork server's start having imported little: not
    numpy, pydantic, numba, scipy, the scenarios, the engine or the experiments' heavy
    modules."""
    code = (
        "import sys\n"
        "from quadcbf.experiments import pool_server\n"
        "def start():\n"
        "    print(' '.join(sorted(sys.modules)))\n"
        "    raise SystemExit(0)\n"
        "pool_server.start_pool_server = start\n"
        "from quadcbf.cli import main\n"
        "main(['campaign', 'smoke', '--out', 'unused'])\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    loaded = set(done.stdout.split())
    assert "quadcbf.experiments.cli" in loaded
    assert not {"numpy", "pydantic", "numba", "scipy", "quadcbf.engine", "quadcbf.scenarios",
                "quadcbf.experiments.spec", "quadcbf.experiments.executors"} & loaded


def test_a_validation_error_is_one_line_and_another_value_error_is_not_caught(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The command line imports pydantic's ValidationError only when a ValueError reaches
    it: a ValidationError still ends as one line and exit code 2, any other ValueError (a
    bug) still propagates."""
    import quadcbf.cli as cli
    from quadcbf.settings import ControllerSettings

    def invalid(args: Any) -> int:
        ControllerSettings.model_validate({"no_such_key": 1})
        return 0

    def broken(args: Any) -> int:
        raise ValueError("a bug")

    monkeypatch.setattr(cli, "cmd_scenarios", invalid)
    assert cli.main(["scenarios"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadcbf: error: no_such_key"), lines
    monkeypatch.setattr(cli, "cmd_scenarios", broken)
    with pytest.raises(ValueError, match="a bug"):
        cli.main(["scenarios"])


def test_a_trial_imports_nothing_the_fork_server_has_not(tmp_path: Path) -> None:
    """The fork server's preload imports all that a trial of the throughput campaign
    needs, so a worker forked from it imports nothing in its first trial."""
    import dataclasses
    import pickle

    from quadcbf.experiments.plan import plan
    from quadcbf.experiments.spec import load_spec

    spec = tmp_path / "spec.yaml"
    spec.write_text("name: one\ntrials: 1\nset: {planner.kind: none, duration: 0.2}\n"
                    "families:\n  - name: dynamic15\n    scenario: dynamic15\n")
    trial = dataclasses.replace(plan(*load_spec(str(spec), "campaign")).trials[0],
                                engine="compiled")
    code = (
        "import pickle, sys\n"
        "import quadcbf.experiments.preload\n"
        "before = set(sys.modules)\n"
        "from quadcbf.experiments.trial import run_trial\n"
        "row = run_trial(pickle.loads(sys.stdin.buffer.read()))\n"
        "assert row['status'] == 'ok', row\n"
        "print(' '.join(sorted(set(sys.modules) - before)))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(trial),
                          capture_output=True, timeout=600, check=True)
    assert done.stdout.split() == []
