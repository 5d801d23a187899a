"""Feasibility maps (quadcbf.feasibility, drawn by quadcbf.figures.feasibility):
the LP's verdict against a brute-force search of the acceleration plane on the same
kernel-assembled rows, the speed scale against the time-invariant rows, and the CLI's
output and refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadcbf.cli import main
from quadcbf.controllers import HierarchicalController
from quadcbf.controllers.reference import SetPoint
from quadcbf.feasibility import HardRows
from quadcbf.feasibility import feasibility_map
from quadcbf.feasibility import feasible
from quadcbf.feasibility import position_rows
from quadcbf.feasibility import scenario_for
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import Obstacle as Col
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import State
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_obstacles


def brute_force(rows: HardRows, reach: float, n: int = 301) -> tuple[bool, bool]:
    """``(strict, loose)``: whether a point of an ``n × n`` grid of the acceleration box
    (``|a_y| <= reach``, the bounds of ``a_z``) meets every row, and whether one comes
    within half a grid diagonal of every row (rows divided by their norm, so that is a
    distance). A feasible set inside the box has a grid point within half a diagonal of
    each of its points: ``LP feasible ⇒ loose`` and ``strict ⇒ LP feasible``."""
    (ay_lo, ay_hi), (az_lo, az_hi) = rows.bounds
    assert math.isfinite(az_lo) and math.isfinite(az_hi)
    ay_lo, ay_hi = max(ay_lo, -reach), min(ay_hi, reach)
    ay, az = np.meshgrid(np.linspace(ay_lo, ay_hi, n), np.linspace(az_lo, az_hi, n))
    points = np.stack([ay.ravel(), az.ravel()])
    norms = np.hypot(rows.A[:, 0], rows.A[:, 1])
    values = (rows.A / norms[:, None]) @ points
    lower, upper = (rows.lower / norms)[:, None], (rows.upper / norms)[:, None]
    short = np.maximum(lower - values, values - upper)
    worst = np.max(short, axis=0)
    half_diagonal = 0.5 * math.hypot((ay_hi - ay_lo) / (n - 1), (az_hi - az_lo) / (n - 1))
    return bool(np.any(worst <= 0.0)), bool(np.any(worst <= half_diagonal * (1 + 1e-9)))


def test_lp_agrees_with_brute_force_on_the_kernel_rows() -> None:
    scenario = scenario_for("two_movers", 3.0, 4.0)
    controller = HierarchicalController(
        scenario.controller, scenario.vehicle, SetPoint(np.array(scenario.goal)),
        make_arena(scenario), scenario.rates, timing=False,
    )
    table = make_obstacles(scenario).at(5.5).table.copy()
    table[:, Col.VELOCITY_Y : Col.VELOCITY_Z + 1] *= 3.0  # faster movers: infeasible cells
    rng = np.random.default_rng(5)
    verdicts = []
    for _ in range(120):
        x = np.zeros(STATE_SIZE)
        x[State.Y], x[State.Z] = rng.uniform(0.3, 9.7, 2)
        x[State.VY], x[State.VZ] = rng.normal(0.0, 2.5, 2)
        rows = position_rows(controller, 5.5, x, table)
        # every obstacle row, the four walls and the two tilt rows; no CLF row
        assert rows.A.shape == (table.shape[0] + 4 + 2, 2)
        lp = feasible(rows)
        # ACCEL_BOUND: the largest |a| of the tilt cone and thrust bounds
        strict, loose = brute_force(rows, float(controller.params[Param.ACCEL_BOUND]))
        assert (not strict or lp) and (not lp or loose), (x, lp, strict, loose)
        verdicts.append(lp)
    assert 10 <= sum(verdicts) <= 110  # both verdicts were tested


def test_a_frozen_field_is_the_time_invariant_map() -> None:
    """Speed scale 0 under the time-varying rows = the time-invariant rows of the moving
    field; a fast field differs (so the scale reaches the rows)."""
    tv = scenario_for("two_movers", 3.0, 4.0)
    ti = scenario_for(
        "two_movers", 3.0, 4.0, ["controller.position.obstacle_barrier=time_invariant"]
    )
    frozen = feasibility_map(tv, (3.0, 0.0), 0.0, 12, t=5.5)
    baseline = feasibility_map(ti, (3.0, 0.0), 1.0, 12, t=5.5)
    np.testing.assert_array_equal(frozen.feasible, baseline.feasible)
    fast = feasibility_map(tv, (3.0, 0.0), 4.0, 12, t=5.5)
    assert not np.array_equal(np.nan_to_num(fast.feasible, nan=-1),
                              np.nan_to_num(frozen.feasible, nan=-1))


def test_cli_writes_the_figure(tmp_path: Path) -> None:
    out = tmp_path / "map.png"
    code = main(["feasibility", "two_movers", "--time", "5.5", "--velocity", "3", "0",
                 "--alpha-beta", "3,4", "1,4", "--speed-scales", "0", "2", "--resolution", "6",
                 "--out", str(out)])
    assert code == 0 and out.stat().st_size > 1000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--alpha-beta", "3"], "--alpha-beta"),
        (["--alpha-beta", "3,-4"], "--alpha-beta"),
        (["--alpha-beta", "4,1"], "controller.position.cbf"),
        (["--velocity", "nan", "0"], "--velocity"),
        (["--speed-scales", "-1"], "--speed-scales"),
        (["--resolution", "1"], "--resolution"),
        (["--time", "inf"], "--time"),
        (["--set", "controller.position.obstacle_barrier=cone"], "obstacle_barrier"),
    ],
)
def test_cli_refuses_bad_input(args: list[str], field: str, tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "map.png"
    assert main(["feasibility", "two_movers", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err
    assert not out.exists()


def test_out_must_be_a_figure_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["feasibility", "two_movers", "--out", str(tmp_path / "map.txt")]) == 2
    assert "--out" in capsys.readouterr().err
