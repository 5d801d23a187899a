"""``quadcbf replay``: a campaign trial that collided, re-flown bit for bit (issue 11).

The campaign is small and seeded: a dynamic field flown with the uniform relaxation and
slow gains (α = 0.5, β = 4), which collides; it keeps each trial's run folder
(``--keep-logs``), so the replay's step log is compared with the campaign's own.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from quadcbf.cli import main
from quadcbf.experiments.store import TABLE
from quadcbf.experiments.trial import nondeterministic
from quadcbf.results.log import TIMING_COLUMNS

COLLIDING = """
name: collide
trials: 2
seed: 0
set:
  duration: 4.0
  controller.position.relaxation: uniform
  controller.position.backup: brake
  controller.position.cbf.alpha: 0.5
  controller.position.cbf.beta: 4
families:
  - name: dynamic
    set: {random_obstacles: {kind: dynamic, count: 6, radius: [0.3, 0.5], speed: [0.5, 1.0]}}
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("replay")
    (base / "collide.yaml").write_text(COLLIDING)
    out = base / "results"
    assert main(["campaign", str(base / "collide.yaml"), "--out", str(out),
                 "--executor", "serial", "--keep-logs"]) == 0
    return out


def _rows(results: Path) -> list[dict[str, object]]:
    return pq.read_table(results / TABLE).to_pylist()


def _collided(results: Path) -> dict[str, object]:
    hit = [r for r in _rows(results) if r["collision"] and r["status"] == "ok"]
    assert hit, "the seeded campaign was built to collide"
    return hit[0]


def _log(run: Path) -> dict[str, np.ndarray]:
    with np.load(run / "log.npz") as data:
        return {k: data[k] for k in data.files}


def _same_bits(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    """Every column bit for bit, but the measured solve and step times (wall clock)."""
    assert a.keys() == b.keys()
    assert set(TIMING_COLUMNS) <= a.keys()
    for k in sorted(a.keys() - set(TIMING_COLUMNS)):
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), k


def test_replay_of_a_collision_is_bit_for_bit(campaign: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    row = _collided(campaign)
    tid = str(row["trial_id"])
    first, second = tmp_path / "a", tmp_path / "b"
    assert main(["replay", str(campaign), tid[:16], "--out", str(first)]) == 0
    assert "identical to the table" in capsys.readouterr().out
    assert main(["replay", str(campaign), tid, "--out", str(second)]) == 0
    # every metric the table holds for the trial, exactly (the replay's own metrics.json,
    # not its comparison): floats bit for bit, the wall-clock ones left out
    metrics = json.loads((first / "metrics.json").read_text())
    assert metrics["collision"] is True and metrics["outcome"] == "collision"
    compared = 0
    for key, value in row.items():
        if key not in metrics or nondeterministic(key):
            continue
        got = metrics[key]
        if isinstance(value, float) and math.isnan(value):
            assert isinstance(got, float) and math.isnan(got), key
        else:
            assert got == value and type(got) is type(value), (key, value, got)
        compared += 1
    assert compared > 60
    # the step log: two replays and the campaign's own log of the trial, bit for bit
    assert len(_log(first)["t"]) > 100
    kept = _log(campaign / "runs" / tid[:16])
    _same_bits(_log(first), _log(second))
    _same_bits(_log(first), kept)
    record = json.loads((first / "run.json").read_text())
    assert record["replay_of"]["trial_id"] == tid
    assert record["engine"] == row["engine"]


def test_a_table_that_differs_is_reported(campaign: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """The check can fail: one float of the table moved by one ulp, the replay says so."""
    row = _collided(campaign)
    tampered = tmp_path / "tampered"
    tampered.mkdir()
    table = pq.read_table(campaign / TABLE)
    values = table.column("min_clearance_all_m").to_pylist()
    index = [r["trial_id"] for r in table.to_pylist()].index(row["trial_id"])
    values[index] = float(np.nextafter(values[index], np.inf))
    table = table.set_column(table.schema.get_field_index("min_clearance_all_m"),
                             "min_clearance_all_m", pa.array(values))
    pq.write_table(table, tampered / TABLE)
    code = main(["replay", str(tampered), str(row["trial_id"])[:12],
                 "--out", str(tmp_path / "r")])
    out = capsys.readouterr().out
    assert code == 1
    assert "NOT identical" in out and "min_clearance_all_m" in out


@pytest.mark.parametrize("case", ["bad_id", "unknown_id", "no_folder", "short_id"])
def test_bad_trial_or_folder_one_line_exit_2(case: str, campaign: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    args = {
        "bad_id": [str(campaign), "not-hex!"],
        "unknown_id": [str(campaign), "f" * 64 if not any(
            str(r["trial_id"]).startswith("ffff") for r in _rows(campaign)) else "0" * 64],
        "no_folder": [str(tmp_path / "nowhere"), "abcd"],
        "short_id": [str(campaign), "ab"],
    }[case]
    assert main(["replay", *args, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quadcbf: error: ") and err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_report_worst_trials_print_the_replay_command(campaign: Path, tmp_path: Path) -> None:
    from quadcbf.experiments.report import write_report

    rep = write_report(campaign, tmp_path / "report")
    text = rep.path.read_text()
    for r in _rows(campaign):
        assert f"`quadcbf replay {campaign} {str(r['trial_id'])[:16]}`" in text
