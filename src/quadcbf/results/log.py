"""The step log of a flight: one row per attitude-loop step, stored column by column.

Columns are numpy arrays of equal length (2-D for per-obstacle and per-wall columns); the
file is a compressed ``.npz`` archive that ``numpy.load`` reads directly, and
:meth:`RunLog.to_pandas` flattens it to a DataFrame (``h_obstacle`` becomes ``h_obstacle_0``,
``h_obstacle_1``...). A run folder also holds the same columns as ``log.parquet``, with their
units and enum labels in its metadata (:mod:`quadcbf.results.log_parquet`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.layout import LOG_WIDTH
from quadcbf.kernels.layout import LogColumn

#: The scalar columns and their dtypes, in the order of
#: :class:`quadcbf.kernels.layout.LogColumn` (the one declaration of the log row).
_INTEGER_COLUMNS: dict[str, Any] = {
    "saturated": np.bool_,
    "status_p": np.int8,
    "status_o": np.int8,
    "fallback_p": np.int8,
    "fallback_o": np.int8,
    "position_updated": np.bool_,
    "n_active_p": np.int16,
    "near_rows": np.int32,
}
SCALAR_COLUMNS: dict[str, Any] = {
    column.name: _INTEGER_COLUMNS.get(column.name, np.float64) for column in LogColumn
}
OBSTACLE_COLUMNS = ("h_obstacle", "obs_y", "obs_z")
WALL_COLUMNS = ("h_wall",)
TIMING_COLUMNS = ("solve_time_p", "solve_time_o", "step_time")
#: the most per-obstacle values (rows × obstacles) a log keeps in each per-obstacle column;
#: above it (e.g. 10⁴ obstacles for more than 0.4 s at 1 kHz) the log keeps none of them
#: (``obs_y``, ``obs_z``, ``h_obstacle`` have no columns) and the metrics read the
#: per-step true-geometry ``clearance`` / ``clearance_obstacle`` the kernel logs instead
MAX_OBSTACLE_VALUES = 4_000_000


def logged_obstacles(capacity: int, n_obstacles: int, obstacle_columns: bool = True) -> int:
    """How many obstacles' columns a log of ``capacity`` rows keeps: all or none (none when
    ``obstacle_columns`` is off: a flight whose log is not kept, e.g. a campaign trial's)."""
    if not obstacle_columns:
        return 0
    return n_obstacles if capacity * n_obstacles <= MAX_OBSTACLE_VALUES else 0


class Recorder:
    """The arrays a flight fills row by row (:func:`quadcbf.kernels.flight.record`): the
    scalar columns as one float matrix holding a column a row (so each column is handed
    over without a copy), and the per-obstacle and per-wall columns."""

    def __init__(self, capacity: int, n_obstacles: int, obstacle_columns: bool = True) -> None:
        kept = logged_obstacles(capacity, n_obstacles, obstacle_columns)
        # not filled: a flight writes every entry of each row it records (record() and
        # settle(); tests/test_kernel_shortcuts.py), and only those rows are handed over
        self.matrix = np.empty((LOG_WIDTH, capacity))  # a column a row: handed over as is
        self.obs_y = np.empty((capacity, kept))
        self.obs_z = np.empty((capacity, kept))
        self.h_obstacle = np.empty((capacity, kept))
        self.h_wall = np.empty((capacity, 4))
        self.n_obstacles = n_obstacles
        self.length = 0

    @property
    def arrays(self) -> tuple[NDArray[Any], ...]:
        """``(matrix, obs_y, obs_z, h_obstacle, h_wall)``, as the kernels take them."""
        return self.matrix, self.obs_y, self.obs_z, self.h_obstacle, self.h_wall

    def finish(self) -> RunLog:
        """The rows written, as a :class:`RunLog` with each column in its dtype. The
        recorder hands its arrays over: it is not to be written again."""
        rows = self.length
        log = RunLog(0, self.n_obstacles)
        for column in LogColumn:
            dtype = SCALAR_COLUMNS[column.name]
            values = self.matrix[int(column), :rows]
            log.columns[column.name] = values if dtype is np.float64 else values.astype(dtype)
        log.columns["obs_y"] = self.obs_y[:rows]
        log.columns["obs_z"] = self.obs_z[:rows]
        log.columns["h_obstacle"] = self.h_obstacle[:rows]
        log.columns["h_wall"] = self.h_wall[:rows]
        log.length = rows
        return log


class RunLog:
    """The columns of a flight (``capacity`` rows preallocated)."""

    def __init__(self, capacity: int, n_obstacles: int) -> None:
        self.n_obstacles = n_obstacles
        self.columns: dict[str, NDArray[Any]] = {
            name: np.zeros(capacity, dtype=dt) for name, dt in SCALAR_COLUMNS.items()
        }
        for name in OBSTACLE_COLUMNS:
            self.columns[name] = np.full((capacity, n_obstacles), np.nan)
        for name in WALL_COLUMNS:
            self.columns[name] = np.full((capacity, 4), np.nan)
        self.length = 0

    @staticmethod
    def recorder(capacity: int, n_obstacles: int, obstacle_columns: bool = True) -> Recorder:
        """The arrays a flight of at most ``capacity`` rows fills (see :class:`Recorder`;
        ``obstacle_columns`` off: no per-obstacle columns, :func:`logged_obstacles`)."""
        return Recorder(capacity, n_obstacles, obstacle_columns)

    def __getitem__(self, name: str) -> NDArray[Any]:
        return self.columns[name][: self.length]

    def __len__(self) -> int:
        return self.length

    def trimmed(self) -> dict[str, NDArray[Any]]:
        """All columns cut to the rows written."""
        return {k: v[: self.length] for k, v in self.columns.items()}

    def save(self, path: Path) -> None:
        """Write the columns as a compressed ``.npz`` archive (``numpy.load`` reads it)."""
        np.savez_compressed(path, **self.trimmed())  # type: ignore[arg-type]

    def save_parquet(self, path: Path) -> None:
        """Write the columns as a Parquet file with units and enum labels in its metadata
        (:mod:`quadcbf.results.log_parquet`)."""
        from quadcbf.results.log_parquet import write_log_parquet

        write_log_parquet(self, path)

    @staticmethod
    def load(path: Path) -> RunLog:
        """Read a log written by :meth:`save`."""
        with np.load(path) as data:
            cols = {k: data[k] for k in data.files}
        n = int(cols["t"].shape[0])
        log = RunLog(0, cols["h_obstacle"].shape[1] if "h_obstacle" in cols else 0)
        log.columns = cols
        log.length = n
        return log

    def to_pandas(self) -> Any:
        """The log as a pandas DataFrame (needs pandas), 2-D columns split per index."""
        import pandas as pd

        flat: dict[str, NDArray[Any]] = {}
        for k, v in self.trimmed().items():
            if v.ndim == 1:
                flat[k] = v
            else:
                for j in range(v.shape[1]):
                    flat[f"{k}_{j}"] = v[:, j]
        return pd.DataFrame(flat)
