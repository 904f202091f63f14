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
    """Rows are kept as tuples (one per step, the columns fixed by the first row); a full part becomes a Parquet
    file, each column typed from its first row's value."""

    def __init__(self, directory: Path, *, part_rows: int = 600):
        # pyarrow imports pandas on its first array (0.2-0.3 s): at set-up, not as a stall at the run's first
        # part (and before the log's folder exists, which tells a watcher that the run is about to start)
        pa.array([], type=pa.string())
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=False)
        self.part_rows = part_rows
        self._names: tuple[str, ...] = ()
        self._dtypes: tuple[np.dtype, ...] = ()
        self._text_columns: list[str] = []
        self._rows: list[tuple] = []
        self._part = 0
        self.rows_written = 0
        self.failed: OSError | None = None

    def append(self, row: dict) -> None:
        if self.failed is not None:
            return
        if not self._names:
            self._names = tuple(row)
            self._dtypes = tuple(_dtype_of(v) for v in row.values())
            self._text_columns = [name for name, dtype in zip(self._names, self._dtypes) if dtype == object]
        elif tuple(row) != self._names:
            raise ValueError(f"step log row has the columns {tuple(row)}, the log {self._names}: every row must "
                             f"carry the first row's columns, in its order")
        self._rows.append(tuple(row.values()))
        if len(self._rows) >= self.part_rows:
            self.flush()

    def flush(self) -> None:
        if not self._rows or self.failed is not None:
            return
        n = len(self._rows)
        columns = zip(*self._rows)
        table = pa.table({name: (pa.array(list(col), type=pa.string()) if dtype == object
                                 else np.array(col, dtype=dtype))
                          for name, dtype, col in zip(self._names, self._dtypes, columns)})
        name = f"part-{self._part:05d}.parquet"
        tmp = self.directory / f".{name}.tmp"
        try:
            # Dictionary encoding only for the text columns (phase, source): on float columns it finds no
            # repeats, and trying costs half the write time.
            pq.write_table(table, tmp, use_dictionary=self._text_columns)
            os.replace(tmp, self.directory / name)
        except OSError as exc:
            self.failed = exc
            tmp.unlink(missing_ok=True)
            raise
        self._part += 1
        self.rows_written += n
        self._rows = []

    def close(self) -> None:
        self.flush()
