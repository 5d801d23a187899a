"""The step log as a Parquet file (``log.parquet``, beside ``log.npz`` in a run folder).

One Parquet column per scalar log column, in its numpy dtype, and one per index of a 2-D
column (``h_obstacle_0``, ``h_obstacle_1``, ...; the split :meth:`RunLog.to_pandas` makes),
so pandas, polars or DuckDB read it as it is. The schema metadata (key ``quadcbf.log``,
JSON) carries what the numbers mean:

- ``units``: the unit of every column (``"1"``: dimensionless, a count or an index);
- ``labels``: the names of the codes of the enum columns (QP status, fallback), from the
  enums of :mod:`quadcbf.kernels.layout` (``{"0": "OPTIMAL", ...}``);
- ``columns`` and ``matrices``: the log's columns in order, and the 2-D ones with their
  widths, so :func:`read_log_parquet` rebuilds the log exactly (same columns, dtypes and
  bits as the ``.npz``).
"""

from __future__ import annotations

import json
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import QPStatus
from quadcbf.results.log import RunLog

METADATA_KEY = b"quadcbf.log"
FORMAT = 1
#: barrier values and their slacks are in the barrier's own units: m² (disc, h = |d|² − R²)
#: or m (ellipse distance, walls), and their derivatives per s and s²
_BARRIER = "barrier units (m² disc, m ellipse/wall)"
_BARRIER_SLACK = "barrier units/s² (m²/s² disc, m/s² ellipse/wall)"

#: the unit of every column of the step log
UNITS: dict[str, str] = {
    "t": "s",
    "y": "m",
    "vy": "m/s",
    "z": "m",
    "vz": "m/s",
    "phi": "rad",
    "omega": "rad/s",
    "u1": "N",
    "u2": "N·m",
    "u1_cmd": "N",
    "u2_cmd": "N·m",
    "saturated": "1",
    "u1d": "N",
    "phi_d": "rad",
    "a_y": "m/s²",
    "a_z": "m/s²",
    "ref_y": "m",
    "ref_z": "m",
    "V_p": "CLF value (q-weighted m², m²/s²)",
    "V_o": "CLF value (q-weighted rad², rad²/s²)",
    "delta_p_clf": "CLF value/s",
    "delta_p_cbf": _BARRIER_SLACK,
    "delta_o_clf": "CLF value/s",
    "delta_o_cbf": _BARRIER_SLACK,
    "status_p": "1",
    "status_o": "1",
    "fallback_p": "1",
    "fallback_o": "1",
    "position_updated": "1",
    "n_active_p": "1",
    "solve_time_p": "s",
    "solve_time_o": "s",
    "step_time": "s",
    "h_tilt": "rad²",
    "relax_p": "m/s²",
    "relax_row_p": "1",
    "relax_rows_p": "1",
    "relax_o": "m/s²",
    "relax_row_o": "1",
    "full_qp_p": "1",
    "full_qp_o": "1",
    "clearance": "m",
    "clearance_obstacle": "1",
    "near_rows": "1",
    "h_obstacle": _BARRIER,
    "obs_y": "m",
    "obs_z": "m",
    "h_wall": "m",
    # a lidar flight's (quadcbf.scanned)
    "lidar_scan": "1",
    "lidar_points": "1",
    "h_points_min": _BARRIER,
}

#: the enum behind each coded column
ENUM_COLUMNS: dict[str, type[IntEnum]] = {
    "status_p": QPStatus,
    "status_o": QPStatus,
    "fallback_p": Fallback,
    "fallback_o": Fallback,
}


def labels() -> dict[str, dict[str, str]]:
    """``{column: {code: name}}`` of the enum columns."""
    return {
        col: {str(int(member)): member.name for member in enum}
        for col, enum in ENUM_COLUMNS.items()
    }


def log_metadata(log: RunLog) -> dict[str, Any]:
    """The schema metadata of ``log``'s Parquet file (see the module docstring)."""
    cols = log.trimmed()
    matrices = {k: int(v.shape[1]) for k, v in cols.items() if v.ndim == 2}
    units = {}
    for name in cols:
        if name not in UNITS:
            raise QuadcbfError(f"log: column '{name}' has no unit (add it to UNITS)")
        units[name] = UNITS[name]
    return {
        "format": FORMAT,
        "rows": len(log),
        "n_obstacles": log.n_obstacles,
        "units": units,
        "labels": labels(),
        "matrices": matrices,
        "columns": list(cols),  # the log's columns, in its order
    }


def write_log_parquet(log: RunLog, path: Path) -> None:
    """Write ``log`` as a Parquet file (columns and metadata: the module docstring)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays: dict[str, Any] = {}
    for name, values in log.trimmed().items():
        if values.ndim == 1:
            arrays[name] = pa.array(values)
        else:
            for j in range(values.shape[1]):
                arrays[f"{name}_{j}"] = pa.array(np.ascontiguousarray(values[:, j]))
    table = pa.table(arrays) if arrays else pa.table({})
    meta = json.dumps(log_metadata(log), sort_keys=True, ensure_ascii=False)
    pq.write_table(table.replace_schema_metadata({METADATA_KEY: meta.encode()}), path)


def read_log_metadata(path: Path) -> dict[str, Any]:
    """The ``quadcbf.log`` metadata of a log's Parquet file."""
    import pyarrow.parquet as pq

    raw = (pq.read_schema(path).metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise QuadcbfError(f"log: '{path}' is not a quadcbf step log (no {METADATA_KEY!r})")
    out: dict[str, Any] = json.loads(raw)
    return out


def read_log_parquet(path: Path) -> RunLog:
    """The :class:`RunLog` of a file written by :func:`write_log_parquet` (the same
    columns, dtypes and values as the ``.npz`` of the same log)."""
    import pyarrow.parquet as pq

    meta = read_log_metadata(path)
    table = pq.read_table(path)
    rows = int(meta["rows"])
    cols: dict[str, NDArray[Any]] = {}
    matrices: dict[str, int] = meta["matrices"]
    for name in meta["columns"]:
        if name in matrices:
            width = matrices[name]
            parts = [table.column(f"{name}_{j}").to_numpy() for j in range(width)]
            cols[name] = (np.stack(parts, axis=1) if parts
                          else np.empty((rows, 0), dtype=np.float64))
        else:
            cols[name] = table.column(name).to_numpy()
    log = RunLog(0, int(meta["n_obstacles"]))
    log.columns = cols
    log.length = rows
    return log

