"""The paper table's verdicts: no verdict at small n, and paired tests on the trials that
flew the same fields."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from quadcbf.experiments.report import paired
from quadcbf.experiments.report import paper_rows
from quadcbf.experiments.stats import mcnemar
from quadcbf.experiments.stats import wilcoxon_signed_rank
from quadcbf.experiments.store import read_results
from quadcbf.experiments.store import rows_to_table
from quadcbf.experiments.store import write_table


def _rows(setting: str, n: int, collided: list[int], clearance: np.ndarray) -> list[dict[str, Any]]:
    return [{
        "trial_id": f"dynamic-{setting}-{i:04d}", "campaign": "paper", "family": "dynamic",
        "setting": setting, "base_setting": setting, "point": None, "index": i, "seed": i,
        "field_id": f"field-{i}", "status": "ok", "message": None, "cfg.field_kind": "dynamic",
        "cfg.n_obstacles": 10, "goal_reached": i not in collided, "collision": i in collided,
        "final_error_pct": 1.0, "min_clearance_m": float(clearance[i]), "roll_rate_rms": 0.5,
        "position_qp_failures": 0, "attitude_qp_failures": 0, "position_solves": 100,
        "attitude_solves": 1000, "control_period_time_p50_us": 1000.0,
    } for i in range(n)]


def _table(tmp_path: Path, rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    write_table(rows_to_table(rows), {"spec": {"paper_comparison": True}}, tmp_path)
    df, _, _ = read_results(tmp_path)
    return {r["claim"]: r for r in paper_rows(df)}


CLAIM = "time-varying vs time-invariant CBF, 10 moving obstacles: collision rate"


def test_no_verdict_at_small_n(tmp_path: Path) -> None:
    clear = np.full(5, 0.2)
    rows = _rows("tuned", 5, [], clear) + _rows("time_invariant", 5, [0, 1, 2], clear)
    table = _table(tmp_path, rows)
    assert table[CLAIM]["verdict"].startswith("too few trials")
    safe = table["safe separation (no contact), tuned, sparse + dense + dynamic"]
    assert safe["verdict"].startswith("too few trials")


def test_paired_mcnemar_on_shared_fields(tmp_path: Path) -> None:
    n = 60
    rng = np.random.default_rng(0)
    tv_hits = [i for i in range(n) if rng.random() < 0.05]
    ti_hits = [i for i in range(n) if rng.random() < 0.3]
    clear = rng.uniform(0.0, 0.5, n)
    # the TI rows in another order: the pairing must go by field, not by row
    ti = _rows("time_invariant", n, ti_hits, clear)[::-1]
    table = _table(tmp_path, _rows("tuned", n, tv_hits, clear) + ti)
    a = np.isin(np.arange(n), tv_hits)
    b = np.isin(np.arange(n), ti_hits)
    expected = mcnemar(a, b)
    assert f"p = {expected.p_value:.3g}" in table[CLAIM]["verdict"]
    assert f"{n} pairs" in table[CLAIM]["verdict"]


def test_pairing_matches_fields() -> None:
    import pandas as pd

    a = pd.DataFrame({"family": ["f"] * 3, "field_id": ["x", "y", "z"], "v": [1.0, 2.0, 3.0]})
    b = pd.DataFrame({"family": ["f"] * 3, "field_id": ["z", "x", "q"], "v": [30.0, 10.0, 0.0]})
    left, right = paired(a, b, "v")
    np.testing.assert_array_equal(left, [1.0, 3.0])
    np.testing.assert_array_equal(right, [10.0, 30.0])
    assert wilcoxon_signed_rank(left, right).n == 2
