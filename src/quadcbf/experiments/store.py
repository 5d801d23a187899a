"""The results folder: durable one-file-a-trial parts, compacted into one table.

Layout of a results folder::

    OUT/
      parts/<trial_id>.json   one finished trial (its row), written as it finishes
      results.parquet         the table: one row a trial, sorted by trial id
      results.csv             the same table as CSV
      results.json            sidecar: package version, the spec, counts, skipped points
      rejected/               parts that could not be read, moved aside (never deleted)
      .lock                   held (flock) while a campaign runs in the folder

Durability: a part is written to a temporary file in ``parts/`` and renamed onto
``<trial_id>.json`` (``os.replace`` is atomic) the moment its row arrives. A process killed
at any instant (``kill -9``) leaves either the complete part or none, plus at most a
temporary file that the next run deletes; so a rerun sees each finished trial exactly once
(the file name *is* the identity) and flies only the missing ones. The flushes to disk
(``fsync`` of the parts and of ``parts/``) are batched: at most every
:data:`SYNC_INTERVAL` seconds, and before the table is written (one flush of the folder
for many parts instead of two flushes a part). So a crash of the machine itself can cost
at most the parts of the last :data:`SYNC_INTERVAL` seconds; such a part that is missing
is flown again, one left empty or cut cannot be read, and a part that cannot be read
anyway (a machine crash, a hand edit) is moved to ``rejected/``, reported, and its trial is
flown again; reading a folder without its lock (``--dry-run``) changes nothing. The
table, the CSV and the sidecar are replaced the same way, so a reader never sees half of
one. The parts are the
source of truth and are kept; the table is rebuilt from them at the end of every run
(also an interrupted one).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import platform
import sys
import time
from collections.abc import Iterator
from datetime import UTC
from datetime import datetime
from pathlib import Path
from typing import Any

from quadcbf.errors import QuadcbfError
from quadcbf.experiments.plan import Trial
from quadcbf.experiments.trial import ID_COLUMNS
from quadcbf.experiments.trial import nondeterministic
from quadcbf.experiments.trial import relabel
from quadcbf.results.atomic import atomic_target
from quadcbf.results.atomic import atomic_write_bytes
from quadcbf.results.atomic import clean_temporaries
from quadcbf.results.atomic import fsync_dir
from quadcbf.results.atomic import fsync_file
from quadcbf.results.run_dir import json_default

PARTS = "parts"
TABLE = "results.parquet"
CSV = "results.csv"
SIDECAR = "results.json"
LOCK = ".lock"
REJECTED = "rejected"
METADATA_KEY = b"quadcbf"
FORMAT = 1
#: s: the longest a written part waits for its flush to disk (module docstring)
SYNC_INTERVAL = 1.0


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a fsync'ed temporary file and an atomic rename."""
    atomic_write_bytes(path, data)


class ResultsFolder:
    """A campaign's results folder (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.parts = self.path / PARTS
        self._lock_fd: int | None = None
        self._unsynced: list[Path] = []
        self._synced_at = time.monotonic()

    # -- locking -----------------------------------------------------------------------

    def prepare(self) -> int:
        """Create the folder and its lock file (refusing a file, a read-only or full
        place with one line); returns the lock file's descriptor (the caller closes it)."""
        if self.path.exists() and not self.path.is_dir():
            raise QuadcbfError(f"out: '{self.path}' exists and is not a folder")
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise QuadcbfError(f"out: cannot create '{self.path}': {exc.strerror}") from None
        try:
            return os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise QuadcbfError(f"out: cannot write in '{self.path}': {exc.strerror}") from None

    @contextlib.contextmanager
    def locked(self) -> Iterator[ResultsFolder]:
        """Hold the folder's lock (one campaign at a time; released even by ``kill -9``)."""
        fd = self.prepare()
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise QuadcbfError(
                f"out: '{self.path}' is in use by another campaign (wait for it or choose "
                "another folder)"
            ) from None
        self._lock_fd = fd
        try:
            self._clean_temporaries()
            yield self
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
            self._lock_fd = None

    def _clean_temporaries(self) -> None:
        # the lock is held: no other writer is alive in this folder
        clean_temporaries(self.parts, any_pid=True)
        clean_temporaries(self.path, any_pid=True)

    # -- parts -------------------------------------------------------------------------

    def write_part(self, row: dict[str, Any]) -> None:
        """Record one finished trial, atomically at once and durably within
        :data:`SYNC_INTERVAL` seconds (module docstring)."""
        text = json.dumps(row, default=json_default, sort_keys=True)
        path = self.parts / f"{row['trial_id']}.json"
        atomic_write_bytes(path, text.encode(), sync=False)
        self._unsynced.append(path)
        if time.monotonic() - self._synced_at >= SYNC_INTERVAL:
            self.sync_parts()

    def sync_parts(self) -> None:
        """Flush the parts written since the last flush, then ``parts/`` itself, to disk."""
        pending, self._unsynced = self._unsynced, []
        for path in pending:
            with contextlib.suppress(FileNotFoundError):  # moved away by hand: not ours
                fsync_file(path)
        if pending:
            fsync_dir(self.parts)
        self._synced_at = time.monotonic()

    def finished(self, quarantine: bool = False) -> dict[str, dict[str, Any]]:
        """Every finished trial in ``parts/``: identity → row. A part that cannot be read
        (empty, truncated, not a row of its own trial) counts as not finished, so its
        trial is flown again; with ``quarantine`` (only under the lock) it is moved aside
        to ``rejected/`` (never deleted) and reported on stderr."""
        out: dict[str, dict[str, Any]] = {}
        if not self.parts.is_dir():
            return out
        for p in sorted(self.parts.glob("*.json")):
            if p.name.startswith("."):
                continue  # a writer's temporary file, not a part
            try:
                row = json.loads(p.read_bytes().decode("utf-8"))
                if not isinstance(row, dict):
                    raise ValueError(f"holds {type(row).__name__}, not a row")
                if row.get("trial_id") != p.stem:
                    raise ValueError("identity does not match the file name")
            except (OSError, ValueError) as exc:
                if quarantine:
                    self._reject(p, exc)
                continue
            out[p.stem] = row
        return out

    def _reject(self, part: Path, why: Exception) -> None:
        dest_dir = self.path / REJECTED
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
        dest = dest_dir / f"{part.stem}.{stamp}.{os.getpid()}.json"
        try:
            dest_dir.mkdir(exist_ok=True)
            os.replace(part, dest)
        except OSError as exc:
            print(f"quadcbf: warning: cannot move the unreadable part {part} aside "
                  f"({exc.strerror}); its trial is flown again", file=sys.stderr)
            return
        reason = " ".join(str(why).split())[:120]
        print(f"quadcbf: warning: part {part.name} could not be read ({reason}): moved to "
              f"{dest}; its trial is flown again", file=sys.stderr)

    # -- the table ---------------------------------------------------------------------

    def compact(self, trials: list[Trial], meta: dict[str, Any]) -> tuple[int, dict[str, Any]]:
        """Rebuild the table, CSV and sidecar from the parts of ``trials`` (labelled as the
        current plan names them).

        Returns the number of rows and the metadata written."""
        self.sync_parts()
        rows_by_id = self.finished()
        by_id = {t.trial_id: t for t in trials}
        ids = sorted(by_id)
        rows = [relabel(rows_by_id[i], by_id[i]) for i in ids if i in rows_by_id]
        table = rows_to_table(rows)
        versions = sorted({str(r.get("quadcbf_version")) for r in rows})
        errors = sum(1 for r in rows if r.get("status") == "error")
        meta = dict(meta)
        meta.update({
            "format": FORMAT,
            "trials_in_table": len(rows),
            "trials_failed": errors,
            "complete": len(rows) == len(ids),
            "versions_in_table": versions,
            "parts_outside_spec": len(set(rows_by_id) - set(ids)),
            "nondeterministic_columns": [c for c in table.column_names if nondeterministic(c)],
            "written_at": datetime.now(UTC).isoformat(timespec="seconds"),
            "python": platform.python_version(),
            "platform": platform.platform(),
        })
        write_table(table, meta, self.path)
        return len(rows), meta


def _column_values(rows: list[dict[str, Any]], col: str) -> list[Any]:
    values = [r.get(col) for r in rows]
    if any(isinstance(v, float) for v in values):
        values = [float(v) if isinstance(v, int | float) and not isinstance(v, bool) else v
                  for v in values]
    return values


def rows_to_table(rows: list[dict[str, Any]]) -> Any:
    """A pyarrow table from rows (columns: identity and labels, ``param.*``, ``cfg.*``, then
    the metrics in name order; a column a row lacks is null in it)."""
    import pyarrow as pa

    keys: set[str] = set()
    for r in rows:
        keys.update(k for k in r if not k.startswith("_"))
    head = [c for c in ID_COLUMNS if c in keys or not rows]
    params = sorted(k for k in keys if k.startswith("param."))
    cfg = sorted(k for k in keys if k.startswith("cfg."))
    rest = sorted(keys - set(head) - set(params) - set(cfg))
    columns = head + params + cfg + rest
    arrays = {}
    for col in columns:
        values = _column_values(rows, col)
        try:
            arrays[col] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, OverflowError):
            arrays[col] = pa.array(
                [None if v is None else json.dumps(v, default=json_default) for v in values],
                type=pa.string(),
            )
    if not rows:
        return pa.table({c: pa.array([], type=pa.string()) for c in columns})
    return pa.table(arrays)


def load_table_writer() -> None:
    """Import what :func:`write_table` needs: pyarrow, which also imports pandas on its
    first array (about 0.3 s). A campaign calls it while its workers start (a core is idle
    then), rather than after the last trial."""
    import pyarrow as pa
    import pyarrow.csv
    import pyarrow.parquet

    pa.array([0.0])


def write_table(table: Any, meta: dict[str, Any], folder: Path) -> None:
    """Write ``results.parquet`` (metadata in the schema), ``results.csv`` and the sidecar."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    text = json.dumps(meta, default=json_default, sort_keys=True)
    with_meta = table.replace_schema_metadata({METADATA_KEY: text.encode()})
    with atomic_target(folder / TABLE) as tmp:
        pq.write_table(with_meta, tmp)
    csv_table = table.select(
        [c for c in table.column_names if str(table.schema.field(c).type) != "null"]
    ) if table.num_columns else table
    with atomic_target(folder / CSV) as tmp:
        pacsv.write_csv(csv_table, tmp)
    atomic_write(folder / SIDECAR, (json.dumps(meta, indent=2, default=json_default,
                                               sort_keys=True) + "\n").encode())
    fsync_dir(folder)


def read_results(source: str | Path) -> tuple[Any, dict[str, Any], Path]:
    """The table (pandas), its metadata and its folder, from a results folder or a
    ``.parquet`` file."""
    import pyarrow.parquet as pq

    path = Path(source)
    if path.is_dir():
        path = path / TABLE
    if not path.exists():
        raise QuadcbfError(
            f"results: '{source}' is not a results folder or a .parquet file (no {path.name})"
        )
    try:
        table = pq.read_table(path)
    except Exception as exc:
        raise QuadcbfError(f"results: cannot read '{path}': {exc}") from None
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    meta: dict[str, Any] = json.loads(raw) if raw else {}
    df = table.to_pandas()
    return df, meta, path.parent


def deterministic_view(df: Any) -> Any:
    """The table without its wall-clock columns, rows sorted by trial id: two runs of the
    same trials agree on it exactly, whichever executor ran them and in which order."""
    keep = [c for c in df.columns if not nondeterministic(c)]
    return df[keep].sort_values("trial_id").reset_index(drop=True)
