"""The report's tables and figures against hand-built small results tables: n and intervals
in every summary table, n in every heat-map cell, the low-n rule on every verdict, the
clearance ECDF, collisions × relaxation, and the worst trials with their re-fly command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml

from quadcbf.experiments import report as rep
from quadcbf.experiments.stats import MIN_TRIALS
from quadcbf.experiments.stats import bootstrap_median
from quadcbf.experiments.stats import wilson


def _rows(family: str, setting: str, clearance: list[float], collided: list[int],
          **extra: list[float]) -> list[dict[str, Any]]:
    out = []
    for i, c in enumerate(clearance):
        row: dict[str, Any] = {
            "trial_id": f"{family}-{setting}-{i:04d}", "family": family, "setting": setting,
            "base_setting": setting, "seed": 100 + i, "status": "ok", "index": i,
            "goal_reached": i not in collided, "collision": i in collided,
            "final_error_pct": 1.0 + i, "min_clearance_m": c, "min_clearance_all_m": c,
            "position_solves": 10, "attitude_solves": 100,
        }
        for key, values in extra.items():
            row[key] = values[i]
        out.append(row)
    return out


# ---------------------------------------------------------------------------- statistics


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ecdf_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = np.round(rng.normal(0.1, 0.2, 37), 2)  # rounded: ties
    x[3] = np.nan
    xs, p = rep.ecdf(x)
    finite = x[np.isfinite(x)]
    assert len(xs) == finite.size and np.all(np.diff(xs) >= 0)
    for v, q in zip(xs, p, strict=True):
        assert q == pytest.approx(np.mean(finite <= v))
    assert p[-1] == 1.0


def test_low_n_verdict() -> None:
    assert rep.low_n_verdict(MIN_TRIALS - 1, "consistent").startswith("too few trials")
    assert rep.low_n_verdict(MIN_TRIALS, "consistent") == "consistent"
    assert rep.low_n_verdict(3, "—") == "—"


# ---------------------------------------------------------------------------- summary tables


def test_summary_tables_show_n_and_intervals() -> None:
    small = [0.3, 0.1, -0.05, 0.2, 0.4]
    big = list(np.linspace(0.05, 1.0, 25))
    df = pd.DataFrame(_rows("f", "a", small, [2]) + _rows("f", "b", big, [0, 1, 2]))
    outcomes, solver = rep.summary_rows(df)
    a, b = outcomes
    assert a["n"] == f"5 {rep.LOW_N_MARK}" and b["n"] == "25"
    assert solver[0]["n"] == a["n"] and solver[1]["n"] == b["n"]
    assert a["collision"] == wilson(1, 5).pct() and b["collision"] == wilson(3, 25).pct()
    assert b["success"] == wilson(22, 25).pct()
    med, low, high = bootstrap_median(big)
    assert b["min clearance m median [95% CI]"] == f"{med:.3f} [{low:.3f}, {high:.3f}]"
    med, low, high = bootstrap_median([1.0 + i for i in range(5)])
    assert a["final error % median [95% CI]"] == f"{med:.2f} [{low:.2f}, {high:.2f}]"
    # every rate in the solver table carries its interval
    for key in ("QP failure trials", "emergency trials", "barrier slack trials: position"):
        assert "[" in solver[0][key] and "]" in solver[0][key]


# ---------------------------------------------------------------------------- heat maps


def _sweep_cells() -> pd.DataFrame:
    rows = []
    cells = {(1.0, 3.0): 25, (2.0, 3.0): 3, (1.0, 4.0): 4}  # (alpha, beta): n
    k = 0
    for (a, b), n in cells.items():
        for i in range(n):
            rows.append({"trial_id": f"t{k}", "family": "f", "setting": f"a{a} b{b}",
                         "base_setting": "default", "status": "ok", "seed": i,
                         "cfg.alpha": a, "cfg.beta": b, "goal_reached": i % 2 == 0,
                         "collision": i == 0, "roll_rate_rms": 0.1 * (i + 1),
                         "min_clearance_m": 0.1})
            k += 1
    return pd.DataFrame(rows)


def test_heatmap_cells_count_and_mark_low_n() -> None:
    df = _sweep_cells()
    alphas, betas, grid, counts = rep.heatmap_cells(df, "safe")
    assert alphas == [1.0, 2.0] and betas == [3.0, 4.0]
    np.testing.assert_array_equal(counts, [[25, 3], [4, 0]])
    assert grid[0, 0] == pytest.approx(100 * 24 / 25)
    assert grid[0, 1] == pytest.approx(100 * 2 / 3)
    assert np.isnan(grid[1, 1])
    _, _, roll, _ = rep.heatmap_cells(df, "roll_rate_rms")
    assert roll[1, 0] == pytest.approx(np.mean([0.1, 0.2, 0.3, 0.4]))
    fig = rep._heatmap_fig(df, "f")
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert sum(t.endswith(f"n = 3 {rep.LOW_N_MARK}") for t in texts) == len(rep.HEAT_PANELS)
    assert sum(t.endswith("n = 25") for t in texts) == len(rep.HEAT_PANELS)
    assert "fewer than" in fig.get_suptitle()


# ---------------------------------------------------------------------------- ECDF figures


def test_ecdf_figure_per_setting(tmp_path: Path) -> None:
    df = pd.DataFrame(_rows("f", "a", [0.3, 0.1, -0.05], [2])
                      + _rows("g", "a", [0.5, 0.6], [])
                      + _rows("f", "b", [0.2, 0.4], []))
    fig = rep._ecdf_fig(df, "a")
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]
    assert labels == [f"f (n = 3 {rep.LOW_N_MARK})", f"g (n = 2 {rep.LOW_N_MARK})"]
    y = ax.get_lines()[0].get_ydata()
    np.testing.assert_allclose(y, [0.0, 1 / 3, 2 / 3, 1.0])
    assert rep._ecdf_fig(df, "nope") is None
    path = rep.ecdf_figure(df, "b", tmp_path / "e.png")
    assert path is not None and path.read_bytes()[:4] == b"\x89PNG"


# ------------------------------------------------------------ collisions × relaxation


def test_collisions_by_relaxation_brute_force() -> None:
    n = 8
    collided = [0, 1, 5]
    relaxed = [0, 0, 3, 0, 0, 1, 0, 0]   # position_relaxed: trials 2, 5
    walls = [2, 0, 0, 0, 0, 0, 0, 0]     # wall_gave: trial 0
    full = [0, 0, 0, 0, 1, 0, 0, 0]      # full QP: trial 4
    df = pd.DataFrame(_rows("f", "a", [0.1] * n, collided, position_relaxed=relaxed,
                            position_wall_gave_steps=walls, attitude_full_qp_steps=full))
    (row,) = rep.relaxation_rows(df)
    is_relaxed = np.array([r > 0 or w > 0 or f > 0 for r, w, f in zip(relaxed, walls, full,
                                                                      strict=True)])
    hit = np.isin(np.arange(n), collided)
    assert row["collisions"] == 3
    assert row["after relaxed/fallback steps"] == int((hit & is_relaxed).sum()) == 2
    assert row["with feasible QPs"] == int((hit & ~is_relaxed).sum()) == 1
    assert row["collision rate, relaxed trials"] == f"{wilson(2, 4).pct()} of 4"
    assert row["collision rate, feasible trials"] == f"{wilson(1, 4).pct()} of 4"
    assert "relaxed fallback 1" in row["collisions by step kind"]
    assert "walls gave 1" in row["collisions by step kind"]
    assert "full QP 0" in row["collisions by step kind"]
    assert row["n"] == f"8 {rep.LOW_N_MARK}"
    two = pd.concat([df, pd.DataFrame(_rows("f", "b", [0.2, 0.3], [0]))])
    rows = rep.relaxation_rows(two)
    assert [r["setting"] for r in rows] == ["a", "b", "all"] and rows[-1]["collisions"] == 4


# ---------------------------------------------------------------------------- worst trials


SPEC = """
name: worst
trials: 3
seed: 7
set: {duration: 2.0}
families:
  - name: sparse
    set: {random_obstacles: {kind: sparse, count: 2}}
settings:
  - name: tuned
  - name: ti
    set: {controller.position.obstacle_barrier: time_invariant}
"""


def test_worst_trials_sorted_with_re_fly_scenarios(tmp_path: Path) -> None:
    from quadcbf.experiments.plan import plan
    from quadcbf.experiments.plan import trial_identity
    from quadcbf.experiments.spec import load_spec
    from quadcbf.scenarios.loader import validate

    (tmp_path / "s.yaml").write_text(SPEC)
    spec, folder = load_spec(str(tmp_path / "s.yaml"), "campaign")
    trials = plan(spec, folder).trials
    rng = np.random.default_rng(3)
    clear = rng.uniform(-0.1, 1.0, len(trials))
    rows = []
    for t, c in zip(trials, clear, strict=True):
        rows.append({"trial_id": t.trial_id, "family": t.family, "setting": t.setting,
                     "base_setting": t.setting, "seed": t.seed, "status": "ok",
                     "min_clearance_m": c + 0.01, "min_clearance_all_m": c,
                     "collision": c < 0, "position_relaxed": int(c < 0.2)})
    rows.append({**rows[0], "trial_id": "e" * 64, "status": "error", "min_clearance_all_m": -9})
    df = pd.DataFrame(rows)
    meta = {"kind": "campaign", "spec": spec.model_dump(mode="json")}
    out, why = rep.worst_trials_rows(df, meta, tmp_path / "rep", k=4)
    assert why == ""
    order = np.argsort(clear)[:4]  # brute force: the 4 lowest, error rows left out
    assert [r["trial"] for r in out] == [trials[i].trial_id[:16] for i in order]
    by_id = {t.trial_id[:16]: t for t in trials}
    for r in out:
        t = by_id[r["trial"]]
        assert r["seed"] == t.seed
        assert r["min clearance m"] == f"{clear[trials.index(t)]:.4f}"
        assert r["relaxed/fallback steps"] == ("yes" if clear[trials.index(t)] < 0.2 else "no")
        path = tmp_path / "rep" / f"trial_{r['trial']}.yaml"
        assert r["re-fly"] == f"`quadcbf run {path} --out runs/trial_{r['trial']}`"
        # the written scenario is the trial's own flight: the same identity once validated
        data = yaml.safe_load(path.read_text())
        assert trial_identity(validate(data).model_dump(mode="json")) == t.trial_id
    # a spec that cannot be re-planned: the list stays, without commands, and says why
    bad, why = rep.worst_trials_rows(df, {"kind": "campaign", "spec": {"name": 1}},
                                     tmp_path / "rep2", k=2)
    assert len(bad) == 2 and all(r["re-fly"] == "-" for r in bad) and "re-planned" in why


@pytest.mark.parametrize("shift, direction", [(0.2, "consistent"), (-0.2, "opposite")])
def test_strict_vs_lenient_median_rows_against_scipy(shift: float, direction: str) -> None:
    from scipy.stats import wilcoxon

    rng = np.random.default_rng(3)
    n = 40
    values = {
        setting: (rng.normal(0.3 + s, 0.1, n), rng.normal(1.0 + s, 0.3, n))
        for setting, s in (("strict", shift), ("lenient", 0.0))
    }
    df = pd.DataFrame([
        row for setting, (clear, roll) in values.items()
        for row in _rows("dense", setting, list(clear), [], roll_rate_rms=list(roll))
    ])
    rows = {r["claim"]: r for r in rep.paper_rows(df)}
    for claim, k in (("strict (8, 7) vs lenient (1, 2.5): min clearance, median [m]", 0),
                     ("strict vs lenient: roll-rate RMS [rad/s] (oscillation)", 1)):
        row = rows[claim]
        st, le = values["strict"][k], values["lenient"][k]
        assert row["ours"].startswith(f"strict {np.median(st):.3f} [")
        assert f" vs lenient {np.median(le):.3f} [" in row["ours"]
        assert row["trials"] == 2 * n
        p = float(row["verdict"].rsplit("p = ", 1)[1].rstrip(")"))
        assert p == pytest.approx(wilcoxon(st, le).pvalue, rel=1e-2)
        assert row["verdict"].startswith(direction)
