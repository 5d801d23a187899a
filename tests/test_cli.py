"""The command line: run / plot / animate write their files, bad input exits 2 with one
line naming the field, and the same seed gives the same log bit for bit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadcbf.cli import main
from quadcbf.errors import QuadcbfError
from quadcbf.qp import COMPILED
from quadcbf.results.log import TIMING_COLUMNS
from quadcbf.scenarios import load_scenario

SHORT = ["duration=3"]


def write_yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


def base() -> dict:
    return {
        "name": "small",
        "start": [1.0, 5.0],
        "goal": [4.0, 5.0],
        "duration": 3.0,
        "obstacles": [{"radius": 0.4, "position": [2.5, 5.3]}],
    }


def test_run_writes_its_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["run", "two_movers", "--set", "duration=4", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "min clearance" in printed and "outcome" in printed
    for name in ("log.npz", "metrics.json", "scenario.yaml", "run.json"):
        assert (out / name).stat().st_size > 0
    record = json.loads((out / "run.json").read_text())
    assert record["solver"] == COMPILED and record["seed"] == 0 and record["quadcbf_version"]
    assert record["engine"] == "compiled"  # auto: the compiled engine where it applies
    metrics = json.loads((out / "metrics.json").read_text())
    with np.load(out / "log.npz") as data:
        assert data["t"][-1] == pytest.approx(metrics["t_end"])
    # the resolved scenario re-runs as it is
    again = load_scenario(out / "scenario.yaml")
    assert again.duration == 4.0 and len(again.obstacles) == 2


def test_plot_animate_write_their_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["run", "two_movers", "--set", "duration=4", "--out", str(out)]) == 0
    assert main(["plot", str(out)]) == 0
    for name in ("trajectory.png", "states.png", "controls.png", "certificates.png", "summary.png"):
        assert (out / name).stat().st_size > 1000
    assert main(["animate", str(out)]) == 0
    gif = out / "animation.gif"
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_scenarios_lists_every_builtin(capsys: pytest.CaptureFixture[str]) -> None:
    from quadcbf.scenarios import builtin_names

    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in builtin_names():
        assert name in out


def test_same_seed_gives_identical_log(tmp_path: Path) -> None:
    dirs = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        assert main(["run", "dynamic10", "--set", "duration=2", "--out", str(out)]) == 0
        dirs.append(out)
    with np.load(dirs[0] / "log.npz") as a, np.load(dirs[1] / "log.npz") as b:
        assert a.files == b.files
        for key in a.files:
            if key in TIMING_COLUMNS:
                continue
            assert a[key].tobytes() == b[key].tobytes(), key
    assert (dirs[0] / "scenario.yaml").read_text() == (dirs[1] / "scenario.yaml").read_text()


def test_another_seed_gives_another_field(tmp_path: Path) -> None:
    a = load_scenario("dynamic10")
    b = load_scenario("dynamic10", ["seed=11"])
    from quadcbf.scenarios import resolve

    assert resolve(a).obstacles != resolve(b).obstacles


BAD = [
    ("unknown key", {"colour": "red"}, "colour: unknown key"),
    ("wrong type", {"duration": "long"}, "duration:"),
    (
        "negative radius",
        {"obstacles": [{"radius": -0.5, "position": [5, 5]}]},
        "obstacles.0.radius",
    ),
    ("negative rate", {"rates": {"position": -100}}, "rates.position"),
    ("non-finite", {"goal": [float("nan"), 5.0]}, "goal.0: must be a finite number"),
    ("infinite", {"vehicle": {"mass": float("inf")}}, "vehicle.mass"),
    ("start inside", {"obstacles": [{"radius": 0.5, "position": [1.2, 5.0]}]}, "start:"),
    ("goal inside", {"obstacles": [{"radius": 0.5, "position": [4.0, 5.1]}]}, "goal:"),
    ("goal outside", {"goal": [12.0, 5.0]}, "goal: (12, 5) is outside the arena"),
    ("start outside", {"start": [1.0, 0.05]}, "start:"),
    ("non-Hurwitz", {"controller": {"position": {"cbf": {"alpha": 9, "beta": 2}}}}, "alpha, beta"),
    ("bad rates", {"rates": {"position": 300, "attitude": 1000}}, "rates:"),
    ("bad solver", {"controller": {"solver": "gurobi"}}, "solver:"),
]


@pytest.mark.parametrize(("label", "patch", "expected"), BAD, ids=[b[0] for b in BAD])
def test_bad_scenario_exits_2_with_one_line(
    label: str, patch: dict, expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = base()
    data.update(patch)
    path = write_yaml(tmp_path / "bad.yaml", data)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert expected in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()
    # the Python API raises the package's one exception type with the same message
    with pytest.raises(QuadcbfError) as info:
        from quadcbf.runner import run

        run(load_scenario(path))
    assert str(info.value) in err


def test_several_errors_are_reported_at_once_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A scenario with five mistakes in four sections: all of them in the one line."""
    data = base()
    data.update({
        "duration": -3,
        "colour": "red",
        "vehicle": {"mass": float("inf")},
        "controller": {"position": {"cbf": {"alpha": -1, "beta": "fast"}}},
    })
    path = write_yaml(tmp_path / "bad.yaml", data)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("quadcbf: error: ")
    for field in ("duration:", "colour: unknown key", "vehicle.mass: must be a finite number",
                  "controller.position.cbf.alpha:", "controller.position.cbf.beta:"):
        assert field in err, err
    assert err.rstrip().endswith("(5 errors)")
    assert not (tmp_path / "out").exists()
    # the Python API raises the same message
    with pytest.raises(QuadcbfError) as info:
        load_scenario(path)
    assert str(info.value) in err


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "/no/such/file.yaml"],
        ["run", "tuned", "--set", "controller.position.cbf.alpha=abc"],
        ["run", "tuned", "--set", "novalue"],
        ["plot", "/no/such/run"],
        ["animate", "/no/such/run"],
    ],
)
def test_bad_arguments_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("quadcbf: error:")


def test_existing_run_is_never_overwritten(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "keep"
    out.mkdir()
    (out / "metrics.json").write_text("precious")
    assert main(["run", "tuned", "--set", "duration=1", "--out", str(out)]) == 2
    assert (out / "metrics.json").read_text() == "precious"
    assert "already holds files" in capsys.readouterr().err


def test_console_script_exit_code_and_no_traceback(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "bad.yaml", {**base(), "colour": 1})
    proc = subprocess.run(
        [sys.executable, "-m", "quadcbf.cli", "run", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "quadcbf: error: colour: unknown key"


def test_plot_of_a_log_without_obstacle_columns_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """2 000 obstacles over 2 101 logged steps exceed the log's per-obstacle cap, so the log
    keeps no obstacle columns: ``plot`` refuses in one line (exit 2), writing nothing."""
    out = tmp_path / "many"
    assert main(["run", "dense6", "--out", str(out), "--engine", "compiled", "--set",
                 "duration=2.1", "--set", "obstacles=[]", "--set",
                 "random_obstacles={kind: sparse, count: 2000, radius: [0.05, 0.1], "
                 "clearance: 0.6, spacing: 0.3}", "--set",
                 "arena={y_min: -40, y_max: 50, z_min: -40, z_max: 50}"]) == 0
    before = sorted(p.name for p in out.iterdir())
    capsys.readouterr()
    assert main(["plot", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no per-obstacle columns" in err[0] and "2000" in err[0]
    assert sorted(p.name for p in out.iterdir()) == before
