"""The benchmark: its baseline is the same controller, and the command prints its tables
and JSON. (No timing is asserted: these machines are shared.)"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quadcbf.bench.suite import bench_scenario, full_step_controller, record
from quadcbf.cli import main
from quadcbf.scenarios import resolve

pytest.importorskip("cvxpy")


def test_cvxpy_baseline_computes_the_same_commands() -> None:
    from quadcbf.bench.cvxpy_baseline import CvxpyHierarchicalController
    from quadcbf.scenarios.build import make_arena, make_reference

    scenario = resolve(bench_scenario(10))
    samples = record(scenario, 1.5, 50)
    ours = full_step_controller(scenario)
    base = CvxpyHierarchicalController(
        scenario.controller,
        scenario.vehicle,
        make_reference(scenario),
        make_arena(scenario),
        len(scenario.obstacles),
    )
    for t, x, snap in samples:
        u = ours.step(t, x, snap).u
        v = base.step(t, x, snap)
        # thrust to 0.1 mN; the moment (~1e-3 N·m, scaled by l/Ixx = 1e4 in the
        # roll CLF) only to Clarabel's interior-point tolerance, where DAQP and quadprog
        # agree to 1e-11
        assert v[0] == pytest.approx(u[0], abs=1e-4)
        assert v[1] == pytest.approx(u[1], abs=5e-5)
        np.testing.assert_allclose(base.last_acceleration, ours._a, rtol=1e-4, atol=1e-4)


def test_full_step_controller_runs_the_position_layer_every_step() -> None:
    scenario = resolve(bench_scenario(5))
    ctrl = full_step_controller(scenario)
    samples = record(scenario, 0.2, 10)
    assert all(ctrl.step(t, x, s).position_updated for t, x, s in samples)


def test_bench_command_prints_tables_and_writes_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bench.json"
    argv = [
        "bench",
        "--counts",
        "1,5",
        "--samples",
        "10",
        "--trials",
        "2",
        "--backends",
        "quadprog",
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "cvxpy baseline" in printed and "default (daqp, selection)" in printed
    data = json.loads(out.read_text())
    paths = {(r["path"], r["obstacles"]) for r in data["latency"]}
    assert ("quadprog", 5) in paths and ("cvxpy baseline (Clarabel)", 1) in paths
    for r in data["latency"]:
        assert r["median_us"] > 0 and r["p99_us"] >= r["median_us"]
    tp = data["throughput"][0]
    assert tp["trials"] == 2 and sum(tp["outcomes"].values()) == 2


@pytest.mark.parametrize("argv", [["bench", "--counts", "a,b"], ["bench", "--samples", "1"]])
def test_bench_bad_arguments_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    assert capsys.readouterr().err.startswith("quadcbf: error:")


def test_bench_profile_names_every_piece(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--profile"]) == 0
    out = capsys.readouterr().out
    for piece in ("full step", "barrier rows", "position layer", "attitude layer", "DAQP",
                  "fast path"):
        assert piece in out
