"""Reliability (issue 12): nothing already written is lost, nothing is left half-written,
and every bad input ends with one line on stderr and exit code 2.

Each test here failed before its fix. The kill -9 tests are in ``test_kills.py``.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from quadcbf.cli import main
from quadcbf.errors import QuadcbfError

SHORT = ["--set", "duration=0.3"]


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("quadcbf: error: ") and "Traceback" not in err, err
    return lines[0]


def _last_line(capsys: pytest.CaptureFixture[str]) -> str:
    """The error line of a command that failed while running (after its progress
    output): the last line, the only error line, no traceback."""
    err = capsys.readouterr().err.strip()
    lines = err.splitlines()
    assert [x for x in lines if x.startswith("quadcbf: error")] == lines[-1:], err
    assert "Traceback" not in err, err
    return lines[-1]


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _scenario(tmp_path: Path, **extra: Any) -> Path:
    data = {"name": "small", "start": [1.0, 5.0], "goal": [4.0, 5.0], "duration": 0.3}
    data.update(extra)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


# ---------------------------------------------------------------------------- run folders


def test_force_on_the_current_folder_deletes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "thesis.tex").write_text("years of work")
    assert main(["run", "tuned", *SHORT, "--out", ".", "--force"]) == 2
    assert "out:" in _one_line(capsys)
    assert (tmp_path / "thesis.tex").read_text() == "years of work"


def test_force_never_replaces_a_folder_that_is_not_a_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "notes"
    out.mkdir()
    (out / "todo.txt").write_text("keep me")
    assert main(["run", "tuned", *SHORT, "--out", str(out), "--force"]) == 2
    assert "not a run folder" in _one_line(capsys)
    assert (out / "todo.txt").read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes"]


def test_force_replaces_a_previous_run(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", "tuned", *SHORT, "--out", str(out)]) == 0
    assert main(["run", "tuned", "--set", "duration=0.2", "--out", str(out), "--force"]) == 0
    assert json.loads((out / "metrics.json").read_text())["t_end"] <= 0.2 + 1e-9
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no leftovers


@pytest.mark.parametrize("name", ["ABS", "../../escaped", "a/b", ".hidden", "..", ""])
def test_scenario_name_never_picks_a_folder_outside_runs(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    if name == "ABS":
        name = str(tmp_path / "abs")
    path = _scenario(tmp_path, name=name)
    assert main(["run", str(path)]) == 0
    runs = work / "runs"
    made = [p for p in runs.iterdir()]
    assert len(made) == 1 and (made[0] / "run.json").is_file()
    assert not made[0].name.startswith(".")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml", "work"]
    assert sorted(p.name for p in work.iterdir()) == ["runs"]


def test_a_killed_runs_temporary_folder_is_removed_by_the_next_run(tmp_path: Path) -> None:
    out = tmp_path / "r"
    stale = tmp_path / f".r.tmp-{_dead_pid()}"
    stale.mkdir()
    (stale / "log.npz").write_bytes(b"PK\x03\x04trunc")
    assert main(["run", "tuned", *SHORT, "--out", str(out)]) == 0
    assert not stale.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_a_run_set_aside_by_a_killed_replace_is_put_back(tmp_path: Path) -> None:
    from quadcbf.results.run_dir import clean_leftovers

    out = tmp_path / "r"
    assert main(["run", "tuned", *SHORT, "--out", str(out)]) == 0
    # killed between "move the old run aside" and "move the new one in"
    aside = tmp_path / f".r.old-{_dead_pid()}"
    out.rename(aside)
    clean_leftovers(out)
    assert (out / "run.json").is_file() and not aside.exists()


def test_full_disk_during_run_is_one_line_and_keeps_the_previous_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from quadcbf.results.log import RunLog

    out = tmp_path / "r"
    assert main(["run", "tuned", *SHORT, "--out", str(out)]) == 0
    before = (out / "metrics.json").read_text()
    capsys.readouterr()

    def full(self: Any, path: Path) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(RunLog, "save", full)
    assert main(["run", "tuned", *SHORT, "--out", str(out), "--force"]) == 2
    assert "No space left on device" in _one_line(capsys)
    assert (out / "metrics.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_read_only_results_folder_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import quadcbf.experiments.store as store

    real_open = os.open

    def read_only(path: Any, flags: int, *a: Any) -> int:
        if flags & os.O_CREAT:
            raise PermissionError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real_open(path, flags, *a)

    monkeypatch.setattr(store.os, "open", read_only)
    assert main(["campaign", "smoke", "--out", str(tmp_path / "o"), "--executor",
                 "serial", "--trials", "1"]) == 2
    assert "Read-only file system" in _one_line(capsys)


def test_full_disk_during_a_campaign_keeps_the_finished_parts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from quadcbf.experiments.store import ResultsFolder

    real = ResultsFolder.write_part
    calls = {"n": 0}

    def fills_up(self: ResultsFolder, row: dict[str, Any]) -> None:
        calls["n"] += 1
        if calls["n"] > 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(self, row)

    monkeypatch.setattr(ResultsFolder, "write_part", fills_up)
    out = tmp_path / "o"
    spec = tmp_path / "c.yaml"
    spec.write_text(CAMPAIGN)
    assert main(["campaign", str(spec), "--out", str(out), "--executor", "serial"]) == 2
    assert "No space left on device" in _last_line(capsys)
    assert len(list((out / "parts").glob("*.json"))) == 1


# ---------------------------------------------------------------------------- bad input

DEEP = "a: " + "[" * 5000 + "]" * 5000 + "\n"
BOMB = "\n".join(
    ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    + [f"a{i}: &a{i} [*a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, "
       f"*a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}]" for i in range(1, 9)]
) + "\n"

BAD_FILES: dict[str, tuple[bytes, str]] = {
    "binary file": (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not a UTF-8 text file"),
    "NUL bytes": (b"name: x\x00\n", "not a text file"),
    "deep nesting": (DEEP.encode(), "nests deeper than"),
    "alias bomb": (BOMB.encode(), "aliases are expanded"),
    "empty file": (b"", "is empty"),
    "only comments": (b"# nothing here\n", "is empty"),
    "too large": (b"# " + b"x" * 1_100_000 + b"\n", "larger than"),
    "huge duration": (b"duration: 1.0e+300\n", "duration:"),
    "huge attitude rate": (b"rates: {position: 100, attitude: 1.0e+200}\n", "rates.attitude"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_scenario_file_exits_2_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    content, expected = BAD_FILES[case]
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert expected in _one_line(capsys)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("case", ["binary file", "deep nesting", "alias bomb", "empty file"])
def test_bad_spec_file_exits_2_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    content, expected = BAD_FILES[case]
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert expected in _one_line(capsys)
    assert not (tmp_path / "out").exists()


def test_alias_bomb_in_a_sweep_grid_is_refused_small(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = CAMPAIGN + "grid:\n  controller.position.cbf.alpha: &g0 [1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
    text = text.replace("name: c\n", "name: c\nbomb:\n" + "".join(
        f"  b{i}: &b{i} [{', '.join([f'*b{i - 1}'] * 9) if i else '1, 2, 3, 4, 5, 6, 7, 8, 9'}]\n"
        for i in range(8)))
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    assert len(text) < 1500
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "aliases are expanded" in _one_line(capsys)
    assert not (tmp_path / "out").exists()


BAD_ARGS: dict[str, tuple[list[str], str]] = {
    "--set ..=1": (["run", "tuned", "--set", "..=1"], "'..' is not a dotted setting name"),
    "--set a.=1": (["run", "tuned", "--set", "controller.=1"], "not a dotted setting name"),
    "--set negative index": (
        ["run", "two_movers", "--set", "obstacles.-1.radius=0.2"], "no such list element"),
    "--set index too large": (
        ["run", "two_movers", "--set", "obstacles.7.radius=0.2"], "no such list element"),
    "--set deep value": (["run", "tuned", "--set", "seed=" + "[" * 3000], "--set seed"),
    "--set huge duration": (["run", "tuned", "--set", "duration=1e300"], "duration:"),
    "campaign --set ..=1": (["campaign", "smoke", "--set", "..=1"], "not a dotted setting"),
    "bad --scheduler": (["campaign", "smoke", "--scheduler", "bogus"], "--scheduler:"),
    "bad --scheduler scheme": (["campaign", "smoke", "--scheduler", "xyz://a:1"],
                               "not a scheduler address"),
    "negative --scheduler-timeout": (
        ["campaign", "smoke", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "-1"],
        "--scheduler-timeout"),
    # `--backends none` now means "no other backends" (v0.1 crashed on it); a name that is
    # no backend is the bad input
    "bench --backends bogus": (["bench", "--backends", "bogus", "--counts", "1", "--samples",
                                "5", "--trials", "0", "--no-cvxpy"], "bogus"),
}


@pytest.mark.parametrize("case", sorted(BAD_ARGS))
def test_bad_arguments_exit_2_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv, expected = BAD_ARGS[case]
    if argv[0] in ("run", "campaign"):
        argv = [*argv, "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    assert expected in _one_line(capsys)
    assert not (tmp_path / "out").exists()


def test_out_naming_a_file_exits_2_and_keeps_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "file.txt"
    f.write_text("mine")
    for argv in (["run", "tuned", *SHORT, "--out", str(f)],
                 ["run", "tuned", *SHORT, "--out", str(f), "--force"],
                 ["campaign", "smoke", "--out", str(f), "--executor", "serial"]):
        assert main(argv) == 2
        assert "is not a folder" in _one_line(capsys)
        assert f.read_text() == "mine"


def test_yaml_limits_from_the_api() -> None:
    from quadcbf.scenarios.loader import load_yaml

    assert load_yaml("a: [1, 2]", "x", "scenario") == {"a": [1, 2]}
    with pytest.raises(QuadcbfError, match="nests deeper"):
        load_yaml(DEEP, "x", "scenario")
    with pytest.raises(QuadcbfError, match="aliases are expanded"):
        load_yaml(BOMB, "x", "scenario")
    # ordinary anchors and merges still work
    assert load_yaml("a: &x {b: 1}\nc: {<<: *x, d: 2}\n", "x", "s") == {
        "a": {"b": 1}, "c": {"b": 1, "d": 2}}


# ---------------------------------------------------------------------------- specs

CAMPAIGN = """name: c
trials: 2
set: {duration: 0.3}
families:
  - name: f
"""


def test_seed_at_or_above_2_63_is_refused(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    for seed, trials in ((2**63, 1), (2**64 + 5, 1), (2**63 - 1, 2)):
        path = tmp_path / "s.yaml"
        path.write_text(CAMPAIGN.replace("trials: 2", f"trials: {trials}\nseed: {seed}"))
        assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
        assert "seed" in _one_line(capsys)
        assert not (tmp_path / "out").exists()


def test_the_largest_seed_still_gets_a_table(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(CAMPAIGN.replace("trials: 2", f"trials: 1\nseed: {2**63 - 1}"))
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--executor", "serial"]) == 0
    from quadcbf.experiments.store import read_results

    df, _meta, _ = read_results(out)
    assert len(df) == 1


@pytest.mark.parametrize("key", ["seed", "name"])
@pytest.mark.parametrize("section", ["grid", "random"])
def test_sweep_over_seed_or_name_says_why(
    key: str, section: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.yaml"
    if section == "grid":
        path.write_text(CAMPAIGN + f"grid: {{{key}: [1, 2]}}\n")
    else:
        path.write_text(CAMPAIGN + f"random: {{samples: 3, params: {{{key}: "
                        "{choices: [1, 2]}}}\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    line = _one_line(capsys)
    where = "grid" if section == "grid" else "random.params"
    assert f"{where}.{key}: cannot be swept" in line and "same flight" not in line


def test_random_integer_samples_that_coincide_are_flown_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from quadcbf.experiments.plan import plan as make_plan
    from quadcbf.experiments.spec import load_spec

    path = tmp_path / "s.yaml"
    path.write_text(CAMPAIGN + "random:\n  samples: 12\n  seed: 1\n  params:\n"
                    "    controller.position.cbf.beta: {low: 5, high: 7, integer: true}\n")
    spec, folder = load_spec(str(path), "sweep")
    p = make_plan(spec, folder)
    betas = [pt["controller.position.cbf.beta"] for pt in p.points]
    assert sorted(betas) == sorted(set(betas)) and set(betas) <= {5, 6, 7}
    assert len(p.points) + len(p.skipped) == 12
    assert all("repeated sample" in s.message for s in p.skipped)
    assert len(p.trials) == 2 * len(p.points)
    assert main(["sweep", str(path), "--dry-run", "--out", str(tmp_path / "out")]) == 0


# ---------------------------------------------------------------------------- parts

@pytest.mark.parametrize("content", ["[]", "null", '{"trial_id": "tr', "\xff", "3"])
def test_an_unreadable_part_is_moved_aside_and_its_trial_flown_again(
    content: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from quadcbf.experiments.store import read_results

    spec = tmp_path / "c.yaml"
    spec.write_text(CAMPAIGN)
    out = tmp_path / "o"
    argv = ["campaign", str(spec), "--out", str(out), "--executor", "serial"]
    assert main(argv) == 0
    parts = sorted((out / "parts").glob("*.json"))
    assert len(parts) == 2
    victim = parts[0]
    victim.write_bytes(content.encode("latin-1"))
    capsys.readouterr()
    # --dry-run takes no lock: it changes nothing
    assert main([*argv, "--dry-run"]) == 0
    assert victim.read_bytes() == content.encode("latin-1")
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "could not be read" in err and "Traceback" not in err
    moved = list((out / "rejected").glob(f"{victim.stem}.*.json"))
    assert len(moved) == 1 and moved[0].read_bytes() == content.encode("latin-1")
    df, meta, _ = read_results(out)
    assert len(df) == 2 and meta["complete"] and (df["status"] == "ok").all()
    assert main(argv) == 0  # and every later run is fine


# ---------------------------------------------------------------------------- executors


@pytest.fixture(scope="module")
def threads_cluster() -> Any:
    from dask.distributed import LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                           dashboard_address=None)
    yield cluster
    cluster.close()


def _tiny_plan(tmp_path: Path) -> Any:
    from quadcbf.experiments.plan import plan as make_plan
    from quadcbf.experiments.spec import load_spec

    spec = tmp_path / "c.yaml"
    spec.write_text(CAMPAIGN)
    s, folder = load_spec(str(spec), "campaign")
    return make_plan(s, folder)


# module-level (pickled by reference, so their state is shared with the in-process workers)
_KILLED: set[str] = set()
_DOOMED: list[str] = []


def _killed_worker(trial: Any) -> Exception:
    from types import SimpleNamespace

    from distributed.scheduler import KilledWorker

    return KilledWorker(f"quadcbf-trial-{trial.trial_id}",
                        SimpleNamespace(address="tcp://w:1"), 3)  # type: ignore[arg-type]


def _dies_once(trial: Any) -> dict[str, Any]:
    from quadcbf.experiments.trial import run_trial

    if trial.trial_id not in _KILLED:
        _KILLED.add(trial.trial_id)
        raise _killed_worker(trial)
    return run_trial(trial)


def _always_dies(trial: Any) -> dict[str, Any]:
    from quadcbf.experiments.trial import run_trial

    if trial.trial_id in _DOOMED:
        raise _killed_worker(trial)
    return run_trial(trial)


def test_a_killed_dask_worker_is_retried_not_recorded_as_an_error(
    tmp_path: Path, threads_cluster: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dask.distributed import Client

    import quadcbf.experiments.executors as ex
    from quadcbf.experiments.campaign import run_plan
    from quadcbf.experiments.store import read_results

    _KILLED.clear()
    monkeypatch.setattr(ex, "run_trial", _dies_once)
    client = Client(threads_cluster)
    try:
        summary = run_plan(_tiny_plan(tmp_path), tmp_path / "o",
                           ex.DaskExecutor(client=client), progress=False)
    finally:
        client.close()
    df, _meta, _ = read_results(tmp_path / "o")
    assert summary.complete and len(df) == 2 and (df["status"] == "ok").all()
    assert len(_KILLED) == 2


def test_a_trial_the_cluster_keeps_losing_is_left_missing(
    tmp_path: Path, threads_cluster: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dask.distributed import Client

    import quadcbf.experiments.executors as ex
    from quadcbf.experiments.campaign import run_plan

    plan = _tiny_plan(tmp_path)
    doomed = plan.trials[0].trial_id
    _DOOMED[:] = [doomed]
    monkeypatch.setattr(ex, "run_trial", _always_dies)
    client = Client(threads_cluster)
    try:
        with pytest.raises(ex.ExecutionError, match="lost 1 trials"):
            run_plan(plan, tmp_path / "o", ex.DaskExecutor(client=client), progress=False)
    finally:
        client.close()
    parts = {p.stem for p in (tmp_path / "o" / "parts").glob("*.json")}
    assert parts == {t.trial_id for t in plan.trials} - {doomed}  # no error row for it


def test_a_lost_scheduler_is_an_execution_error_not_a_traceback(
    tmp_path: Path, threads_cluster: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    import dask.distributed
    from dask.distributed import Client
    from distributed.comm.core import CommClosedError

    import quadcbf.experiments.executors as ex
    from quadcbf.experiments.campaign import run_plan

    def gone(futures: Any) -> Any:
        raise CommClosedError("in <TCP (closed)>: Stream is closed")
        yield  # pragma: no cover

    monkeypatch.setattr(dask.distributed, "as_completed", gone)
    client = Client(threads_cluster)
    try:
        with pytest.raises(ex.ExecutionError, match="lost the Dask cluster"):
            run_plan(_tiny_plan(tmp_path), tmp_path / "o", ex.DaskExecutor(client=client),
                     progress=False)
    finally:
        client.close()
    assert json.loads((tmp_path / "o" / "results.json").read_text())["complete"] is False


# ---------------------------------------------------------------------------- reports


def test_an_interrupted_report_leaves_no_empty_figure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib.figure import Figure

    from quadcbf.experiments.report import write_report

    spec = tmp_path / "c.yaml"
    spec.write_text(CAMPAIGN)
    out = tmp_path / "o"
    assert main(["campaign", str(spec), "--out", str(out), "--executor", "serial"]) == 0
    first = write_report(out)
    before = {p.name: p.read_bytes() for p in (out / "report").iterdir()}
    assert first.figures and all(len(b) > 1000 for n, b in before.items() if n.endswith(".png"))
    real = Figure.savefig

    def dies_mid_write(self: Figure, fname: Any, *a: Any, **k: Any) -> None:
        Path(fname).write_bytes(b"")  # what a kill in the middle of a write leaves
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", dies_mid_write)
    with pytest.raises(KeyboardInterrupt):
        write_report(out)
    monkeypatch.setattr(Figure, "savefig", real)
    # the earlier report is whole: no empty figure, no temporary file
    assert {p.name: p.read_bytes() for p in (out / "report").iterdir()} == before
    rep = write_report(out)
    assert rep.path.is_file()
    assert all(f.stat().st_size > 1000 for f in rep.figures)


# ---------------------------------------------------------------------------- metrics


def test_overall_clearance_sees_a_wall_crash() -> None:
    from quadcbf.results.metrics import Geometry
    from quadcbf.results.metrics import compute_metrics
    from quadcbf.runner import run
    from quadcbf.scenarios import load_scenario

    result = run(load_scenario("two_movers", ["duration=0.3"]))
    m = result.metrics
    assert m["min_clearance_all_m"] == min(m["min_clearance_m"], m["min_wall_clearance_m"])
    # the same flight in an arena whose floor is above the vehicle: a wall crash
    g = Geometry(start=tuple(result.scenario.start), goal=tuple(result.scenario.goal),
                 obstacle_radii=tuple(o.radius for o in result.scenario.obstacles),
                 vehicle_radius=result.scenario.vehicle.collision_radius,
                 arena=(0.0, 10.0, 20.0, 30.0), goal_tolerance=0.05)
    crashed = compute_metrics(result.log, g, "collision")
    assert crashed["min_clearance_m"] > 0  # the obstacle clearance alone misses it
    assert crashed["min_clearance_all_m"] < 0
    # with no obstacle at all it is the wall clearance
    empty = run(load_scenario("tuned", ["duration=0.3"])).metrics
    if empty["min_clearance_m"] is None:
        assert empty["min_clearance_all_m"] == empty["min_wall_clearance_m"]


# ---------------------------------------------------------------------------- for the lead
# Physical ranges belong in scenarios/schema.py, which the lead owns: these document the
# expected behaviour and turn into failures (strict xfail) once the ranges are in.

PHYSICAL = {
    "mass 1e-300": "vehicle: {mass: 1.0e-300}",
    "gravity 1e300": "vehicle: {gravity: 1.0e+300}",
    "duration: true": "duration: true",
    "position rate 1e-300 Hz": "rates: {position: 1.0e-300, attitude: 1000}",
    # the start 0.02 m from the obstacle's disc, inside the 0.05 m safety margin
    "start inside the safety margin": "obstacles: [{radius: 0.5, position: [1.62, 5.0]}]",
}


@pytest.mark.parametrize("case", sorted(PHYSICAL))
def test_meaningless_physical_settings_are_refused(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.yaml"
    text = PHYSICAL[case] if "duration" in PHYSICAL[case] else "duration: 0.3\n" + PHYSICAL[case]
    path.write_text("name: x\nstart: [1.0, 5.0]\ngoal: [4.0, 5.0]\n" + text + "\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    _one_line(capsys)


def test_a_trial_the_pool_cannot_run_gets_no_error_row(tmp_path: Path) -> None:
    import dataclasses
    import threading

    from quadcbf.experiments.campaign import run_plan
    from quadcbf.experiments.executors import ExecutionError
    from quadcbf.experiments.executors import PoolExecutor

    plan = _tiny_plan(tmp_path)
    # a trial that cannot be sent to a worker (its data does not pickle): the pool's
    # failure, not the trial's
    bad = plan.trials[0]
    plan.trials[0] = dataclasses.replace(bad, scenario={**bad.scenario, "x": threading.Lock()})
    with pytest.raises(ExecutionError, match="could not run 1 trials"):
        run_plan(plan, tmp_path / "o", PoolExecutor(1), progress=False)
    parts = {p.stem for p in (tmp_path / "o" / "parts").glob("*.json")}
    assert parts == {plan.trials[1].trial_id}
