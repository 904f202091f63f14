"""The per-step log: a directory of Parquet parts that ``pandas.read_parquet(DIR)`` reads as one table.

Rows are buffered and written as a Parquet part every ``part_rows`` rows.  A
part is written under a dot-prefixed temporary name and renamed when
complete, and readers skip dot-prefixed files, so at any moment, even after a
SIGKILL, the directory holds only complete parts: a killed run loses at most
the rows of the part in progress.

A part that cannot be written (disk full, directory gone) raises the OSError
once, with its temporary file removed; the log is then failed: the parts
already written stay complete and readable, and later appends and ``close``
do nothing, so the run's other outputs can still be closed.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


def _dtype_of(value) -> np.dtype:
    if isinstance(value, (bool, np.bool_)):
        return np.dtype(bool)
    if isinstance(value, (int, np.integer)):
        return np.dtype(np.int64)
    if isinstance(value, (float, np.floating)):
        return np.dtype(np.float64)
    return np.dtype(object)


class StepLog:
    """Rows go into preallocated numpy columns (one assignment per value); a full part becomes a Parquet file."""

    def __init__(self, directory: Path, *, part_rows: int = 600):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=False)
        self.part_rows = part_rows
        self._columns: dict[str, np.ndarray] = {}
        self._n = 0
        self._part = 0
        self.rows_written = 0
        self.failed: OSError | None = None

    def append(self, row: dict) -> None:
        if self.failed is not None:
            return
        if not self._columns:
            self._columns = {k: np.empty(self.part_rows, dtype=_dtype_of(v)) for k, v in row.items()}
        n = self._n
        cols = self._columns
        for k, v in row.items():
            cols[k][n] = v
        self._n = n + 1
        if self._n >= self.part_rows:
            self.flush()

    def flush(self) -> None:
        if self._n == 0 or self.failed is not None:
            return
        n = self._n
        table = pa.table({k: (pa.array(v[:n].tolist(), type=pa.string()) if v.dtype == object else v[:n])
                          for k, v in self._columns.items()})
        name = f"part-{self._part:05d}.parquet"
        tmp = self.directory / f".{name}.tmp"
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, self.directory / name)
        except OSError as exc:
            self.failed = exc
            tmp.unlink(missing_ok=True)
            raise
        self._part += 1
        self.rows_written += n
        self._n = 0

    def close(self) -> None:
        self.flush()
