"""The step log of a flight: one row per attitude-loop step, stored column by column.

Columns are numpy arrays of equal length (2-D for per-obstacle and per-wall columns); the
file is a ``.npz`` archive that ``numpy.load`` reads directly, and :meth:`RunLog.to_pandas`
flattens it to a DataFrame (``h_obstacle`` becomes ``h_obstacle_0``, ``h_obstacle_1``...).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

# name -> (per-row width: 0 scalar, "obstacles", "walls"; dtype)
SCALAR_COLUMNS: dict[str, Any] = {
    "t": np.float64,
    "y": np.float64,
    "vy": np.float64,
    "z": np.float64,
    "vz": np.float64,
    "phi": np.float64,
    "omega": np.float64,
    "u1": np.float64,  # applied (after rotor saturation)
    "u2": np.float64,
    "u1_cmd": np.float64,  # what the controller asked for
    "u2_cmd": np.float64,
    "saturated": np.bool_,
    "u1d": np.float64,
    "phi_d": np.float64,
    "a_y": np.float64,
    "a_z": np.float64,
    "V_p": np.float64,
    "V_o": np.float64,
    "delta_p_clf": np.float64,
    "delta_p_cbf": np.float64,
    "delta_o_clf": np.float64,
    "delta_o_cbf": np.float64,
    "status_p": np.int8,
    "status_o": np.int8,
    "fallback_p": np.int8,
    "fallback_o": np.int8,
    "position_updated": np.bool_,
    "n_active_p": np.int16,
    "solve_time_p": np.float64,
    "solve_time_o": np.float64,
    "step_time": np.float64,
    "h_tilt": np.float64,
}
OBSTACLE_COLUMNS = ("h_obstacle", "obs_y", "obs_z")
WALL_COLUMNS = ("h_wall",)
TIMING_COLUMNS = ("solve_time_p", "solve_time_o", "step_time")


class RunLog:
    """Preallocated columns that the simulator fills row by row."""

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

    def __getitem__(self, name: str) -> NDArray[Any]:
        return self.columns[name][: self.length]

    def __len__(self) -> int:
        return self.length

    def trimmed(self) -> dict[str, NDArray[Any]]:
        """All columns cut to the rows written."""
        return {k: v[: self.length] for k, v in self.columns.items()}

    def save(self, path: Path) -> None:
        """Write the columns as an uncompressed ``.npz`` archive."""
        np.savez(path, **self.trimmed())  # type: ignore[arg-type]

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
