"""The step log as Parquet beside a compressed ``.npz`` (issue 11): the same columns bit
for bit, with units and the enum labels in the schema metadata."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from quadcbf.cli import main
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import LogColumn
from quadcbf.kernels.layout import QPStatus
from quadcbf.results.log import RunLog
from quadcbf.results.log_parquet import read_log_metadata
from quadcbf.results.log_parquet import read_log_parquet
from quadcbf.results.log_parquet import write_log_parquet

#: a flight with relaxed steps and a collision (v0.1's uniform relaxation and brake, slow
#: gains), so the coded columns hold more than their first code
FLIGHT = ["duration=4", "controller.position.relaxation=uniform",
          "controller.position.backup=brake",
          "controller.position.cbf.alpha=0.5", "controller.position.cbf.beta=4",
          "seed=0", "random_obstacles={kind: dynamic, count: 6, radius: [0.3, 0.5], "
          "speed: [0.5, 1.0]}"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pq") / "run"
    args = ["run", "tuned", "--out", str(out)]
    for s in FLIGHT:
        args += ["--set", s]
    assert main(args) == 0
    return out


def _npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), k


def test_parquet_round_trip_equals_the_npz(run_dir: Path) -> None:
    npz = _npz(run_dir / "log.npz")
    assert npz["h_obstacle"].shape[1] >= 6 and len(npz["t"]) > 100
    back = read_log_parquet(run_dir / "log.parquet")
    _same(npz, back.trimmed())
    # read by pandas as it is: the flat columns of RunLog.to_pandas
    flat = pd.read_parquet(run_dir / "log.parquet")
    pd.testing.assert_frame_equal(flat, RunLog.load(run_dir / "log.npz").to_pandas())


def test_npz_is_compressed_and_loads_the_same(run_dir: Path) -> None:
    with zipfile.ZipFile(run_dir / "log.npz") as z:
        infos = z.infolist()
    assert infos and all(i.compress_type == zipfile.ZIP_DEFLATED for i in infos)
    assert sum(i.compress_size for i in infos) < sum(i.file_size for i in infos)
    log = RunLog.load(run_dir / "log.npz")
    _same(_npz(run_dir / "log.npz"), log.trimmed())


def test_metadata_units_and_labels(run_dir: Path) -> None:
    meta = read_log_metadata(run_dir / "log.parquet")
    npz = _npz(run_dir / "log.npz")
    assert set(meta["units"]) == set(npz)  # every column has a unit
    assert all(isinstance(u, str) and u for u in meta["units"].values())
    assert {c.name for c in LogColumn} <= set(meta["units"])
    assert meta["units"]["t"] == "s" and meta["units"]["y"] == "m"
    assert meta["units"]["u1"] == "N" and meta["units"]["a_z"] == "m/s²"
    want = {
        "status_p": QPStatus, "status_o": QPStatus,
        "fallback_p": Fallback, "fallback_o": Fallback,
    }
    for col, enum in want.items():
        assert meta["labels"][col] == {str(m.value): m.name for m in enum}
        # every code the flight logged has its name
        assert {str(int(v)) for v in np.unique(npz[col])} <= set(meta["labels"][col])
    assert "RELAXED" in {meta["labels"]["fallback_p"][str(int(v))]
                         for v in np.unique(npz["fallback_p"])}
    # the metadata is the schema's: any Parquet reader sees it
    assert b"quadcbf.log" in pq.read_schema(run_dir / "log.parquet").metadata


def test_round_trip_of_a_log_without_obstacles(tmp_path: Path) -> None:
    log = RunLog(4, 0)
    log.length = 3
    log.columns["t"][:3] = [0.0, 1e-3, 2e-3]
    log.columns["status_p"][:3] = [0, 1, 2]
    write_log_parquet(log, tmp_path / "log.parquet")
    log.save(tmp_path / "log.npz")
    _same(_npz(tmp_path / "log.npz"), read_log_parquet(tmp_path / "log.parquet").trimmed())
