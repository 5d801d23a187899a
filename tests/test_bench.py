"""The benchmark times what it names, counts what each timed call did, and its cvxpy
baseline computes the same answers. (No timing is asserted: these machines are shared.)"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from quadcbf.bench import suite
from quadcbf.bench.harness import silenced
from quadcbf.cli import main

pytest.importorskip("cvxpy")


@pytest.fixture(scope="module")
def recording() -> suite.Recording:
    return suite.record(suite.bench_scenario(5), 6)


def expected(kind: suite.CallKind, units: int) -> dict[str, int]:
    """What ``units`` timed units of ``kind`` must have done, by its name."""
    full = kind.part == "full"
    return {
        "units": units,
        "position_updates": units if kind.part != "attitude" else 0,
        "position_solved": units if kind.part != "attitude" else 0,
        "attitude_solved": units if kind.part != "position" else 0,
        "failed": 0,
    } | ({"attitude_solved": units} if full else {})


def test_recording_holds_whole_position_periods(recording: suite.Recording) -> None:
    periods, ticks = recording.times.shape
    assert periods == 6 and ticks == 10
    assert recording.tables.shape[:3] == (6, 10, 5)
    dt = np.diff(recording.times, axis=1)
    assert np.allclose(dt, 1e-3)
    # every period starts on a position tick
    assert np.allclose(np.round(recording.times[:, 0] * 100.0), recording.times[:, 0] * 100.0)
    assert len(recording.periods[0].snapshots) == 10


def test_every_timed_unit_did_what_its_name_says(recording: suite.Recording) -> None:
    """By counting, on both paths: every full-step call ran the position QP (and the
    attitude QP), every 10 ms period ran exactly one position update, the layers ran
    alone."""
    ctrl = suite.default_controller(recording.scenario)
    units = 2 * len(recording.periods)
    for kind in suite.call_kinds(recording.ticks):
        _, py = suite.time_python(ctrl, kind, recording.periods, repeats=2)
        _, co = suite.time_compiled_kind(ctrl, kind, recording, repeats=2)
        assert py.as_dict() == expected(kind, units), kind.name
        assert co.as_dict() == expected(kind, units), kind.name


def test_full_step_solves_counted_at_the_solver(recording: suite.Recording) -> None:
    """With a Python QP backend every solve passes through Python: count them. The
    position QP has 3 variables, the attitude QP 4."""
    ctrl = suite.default_controller(recording.scenario, solver="daqp")
    solve = ctrl._solve
    assert solve is not None
    calls: list[int] = []

    def counting(*args: Any) -> Any:
        calls.append(int(args[7]))
        return solve(*args)

    ctrl._solve = counting
    kinds = {k.name: k for k in suite.call_kinds(recording.ticks)}
    for name, per_unit in (("full step", 1), ("10 ms period", 1), ("position layer", 1),
                           ("attitude layer", 0)):
        calls.clear()
        _, counts = suite.time_python(ctrl, kinds[name], recording.periods, repeats=1)
        position_solves = calls.count(3)
        # warm-up units are not counted by time_python; the solver saw them too
        assert position_solves >= per_unit * counts.units, name
        assert counts.position_solved == per_unit * counts.units, name
        if name != "position layer":
            assert calls.count(4) >= counts.units


def test_cvxpy_baseline_agrees_with_ours() -> None:
    rec = suite.record(suite.bench_scenario(10), 6)
    base = suite.make_cvxpy_baseline(rec.scenario)
    agree = suite.agreement(suite.default_controller(rec.scenario), base, rec.periods)
    assert agree["samples"] == 6 and agree["failed"] == 0
    # Clarabel's interior-point tolerance (DAQP and ours agree to 1e-11)
    assert agree["max_abs_diff_a"] < 1e-3
    assert agree["max_abs_diff_u1"] < 1e-3
    assert agree["max_abs_diff_u2"] < 1e-4


def test_failed_baseline_solves_are_counted_not_raised(recording: suite.Recording) -> None:
    import cvxpy as cp

    base = suite.make_cvxpy_baseline(recording.scenario)

    def broken(*args: Any, **kwargs: Any) -> None:
        raise cp.error.SolverError("made to fail")

    base.pos.solve = broken
    for kind in suite.call_kinds(recording.ticks):
        _, counts = suite.time_cvxpy(base, kind, recording.periods)
        assert counts.units == len(recording.periods)
        assert counts.failed == (0 if kind.part == "attitude" else counts.units), kind.name
    answer = base.full(*(recording.periods[0].times[0], recording.periods[0].states[0],
                         recording.periods[0].snapshots[0]))
    assert not answer.ok and answer.failed.startswith("position")
    assert np.all(np.isnan(answer.u))
    agree = suite.agreement(suite.default_controller(recording.scenario), base,
                            recording.periods[:2])
    assert agree == {**agree, "samples": 0, "failed": 2}


def test_latency_rows_are_named_for_what_they_timed() -> None:
    result = suite.latency(
        counts=(2,), samples=6, backends=["daqp"], cvxpy_samples=3, repeats=1, peers=False
    )
    paths = {suite.PYTHON, suite.COMPILED_PATH, suite.CVXPY}
    kinds = {k.name: k for k in suite.call_kinds(10)}
    for name, kind in kinds.items():
        for path in paths:
            row = result.find(name, path, 2)
            assert row is not None, (name, path)
            assert row.does == kind.does
            assert row.timing.calls == row.counts.units > 0
            if path != suite.CVXPY:
                assert row.counts.as_dict() == expected(kind, row.counts.units)
            else:
                assert row.counts.failed == 0
            assert row.timing.median_us > 0 and row.timing.p90_us >= row.timing.median_us
    other = result.find("full step", f"{suite.PYTHON} [daqp]", 2)
    assert other is not None and other.counts.position_solved == other.counts.units
    ratios = {(r["call"], r["obstacles"]): r for r in result.ratios()}
    for name in kinds:
        r = ratios[(name, 2)]
        assert {"cvxpy_over_python", "cvxpy_over_compiled", "python_over_compiled"} <= set(r)
    assert result.agreement[0]["failed"] == 0


def test_bench_command_prints_tables_and_writes_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bench.json"
    argv = ["bench", "--counts", "1,5", "--samples", "6", "--cvxpy-samples", "3",
            "--repeats", "1", "--trials", "2", "--backends", "quadprog", "--no-peers",
            "--json", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    for text in ("position layer", "attitude layer", "full step", "10 ms period",
                 "cvxpy/py", "quadprog", "Campaign throughput", "flight loop"):
        assert text in printed, text
    data = json.loads(out.read_text())
    rows = {(r["call"], r["path"], r["obstacles"]) for r in data["latency"]}
    for n in (1, 5):
        for call in suite.KIND_NAMES:
            for path in (suite.PYTHON, suite.COMPILED_PATH, suite.CVXPY):
                assert (call, path, n) in rows
    assert ("full step", f"{suite.PYTHON} [quadprog]", 5) in rows
    assert len(data["ratios"]) == 8 and len(data["agreement"]) == 2
    tp = data["throughput"][0]
    assert tp["engine"] == "compiled" and sum(tp["outcomes"].values()) == 2
    assert data["flight_loop"][0]["step_time_median_us"] > 0


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "--counts", "a,b"],
        ["bench", "--samples", "1"],
        ["bench", "--samples", "many"],
        ["bench", "--trials", "-1"],
        ["bench", "--engine", "warp"],
        ["bench", "--backends", "nope"],
    ],
)
def test_bench_bad_arguments_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"quadcbf: error: {argv[1]}: ")


def test_profile_names_every_piece() -> None:
    from quadcbf.bench.profile import format_profile
    from quadcbf.bench.profile import profile

    text = format_profile(profile(obstacles=3, samples=6))
    for piece in ("position layer", "attitude layer", "full step", "compiled",
                  "barrier rows", "the call from Python", "QP solves"):
        assert piece in text


def test_silenced_drops_what_c_code_prints(capfd: pytest.CaptureFixture[str]) -> None:
    with silenced():
        os.write(1, b"a solver banner\n")
        os.write(2, b"a solver warning\n")
    print("after")
    captured = capfd.readouterr()
    assert "banner" not in captured.out and "warning" not in captured.err
    assert "after" in captured.out


def test_growth_exponent_recovers_a_power_law() -> None:
    from quadcbf.bench.scale import ScalingRow
    from quadcbf.bench.scale import growth_exponent

    rows = [ScalingRow(n, True, 3.0 * n**0.5, 1.0) for n in (15, 100, 1000, 10000, 100000)]
    rows += [ScalingRow(n, False, 0.2 * n**1.1 + 0.0, 1.0) for n in (1000, 100000)]
    k_moving = growth_exponent(rows, True)
    k_static = growth_exponent(rows, False)
    assert k_moving is not None and abs(k_moving - 0.5) < 1e-12  # only N >= 1000 fitted
    assert k_static is not None and abs(k_static - 1.1) < 1e-12
    assert growth_exponent(rows[:3], True) is None  # a single count from 1000 up


def test_bench_scaling_prints_the_curve_its_exponents_and_a_point_cloud(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from quadcbf.bench.scale import ScalingRow
    from quadcbf.bench.scale import growth_exponent

    out = tmp_path / "scaling.json"
    assert main(["bench", "--scaling", "--counts", "15,1000,3000", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    for text in ("moving µs", "static µs", "growth exponent, moving", "growth exponent, static",
                 "point cloud: one forest_lidar scan"):
        assert text in printed, text
    data = json.loads(out.read_text())
    rows = [ScalingRow(**r) for r in data["scaling"]]
    assert sorted((r.obstacles, r.moving) for r in rows) == sorted(
        (n, m) for n in (15, 1000, 3000) for m in (True, False)
    )
    assert all(r.step_us > 0 for r in rows)
    assert data["exponent_moving"] == growth_exponent(rows, True)
    assert data["exponent_static"] == growth_exponent(rows, False)
    assert data["point_cloud"]["points"] > 0 and data["point_cloud"]["step_us"] > 0


def test_cvxpy_baseline_agrees_with_the_controller_it_is_written_as() -> None:
    """The baseline relaxes as the paper does (one shared slack a layer): against our
    controller with ``relaxation: uniform`` its answers agree on every recorded state, also
    where barrier rows give; our default, prioritised relaxation solves another attitude QP
    on those states (1.3 N of thrust apart on this recording)."""
    rec = suite.record(suite.bench_scenario(1), 200)
    base = suite.make_cvxpy_baseline(rec.scenario)
    periods = rec.periods[:20]
    same = suite.agreement(suite.default_controller(suite.paper_relaxation(rec.scenario)),
                           base, periods)
    assert same["samples"] == 20 and same["failed"] == 0
    assert same["max_abs_diff_u1"] < 1e-3 and same["max_abs_diff_a"] < 1e-3
    other = suite.agreement(suite.default_controller(rec.scenario), base, periods)
    assert other["max_abs_diff_u1"] > 0.1
