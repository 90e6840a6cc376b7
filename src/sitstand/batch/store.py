"""Where a sweep's results live: an append-only journal, compacted to Parquet.

``DIR/journal.jsonl`` holds one JSON line per finished case, written by the sweep's one
client process as results arrive (``write`` + ``flush`` per batch, so a ``kill -9`` of
the client loses only cases in flight; ``fsync`` every few seconds and at the end, so a
power cut loses at most those seconds). A line cut short by a kill is dropped when the
journal is next opened, and the file is truncated back to its last whole line before
anything is appended. A re-run reads the journal, skips every ``case_id`` in it and
appends the rest, so no case is ever written twice; if a line should ever repeat a
``case_id`` the last one wins (``--retry-errors`` relies on that).

``DIR/results.parquet`` (and ``results.csv`` on request) is rewritten from the journal
at the end of every run, atomically (written aside, then renamed), sorted by case index.
A lock file (``DIR/.lock``, ``flock``) keeps two sweeps from writing one folder at once.
"""

from __future__ import annotations

import fcntl
import json
import os
import time
from pathlib import Path
from typing import IO, Any

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from sitstand.errors import InputError

JOURNAL = "journal.jsonl"
RESULTS = "results.parquet"
RESULTS_CSV = "results.csv"
FSYNC_EVERY_S = 2.0


class Journal:
    """The append-only record of finished cases in a sweep folder (use as a context manager)."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.path = self.folder / JOURNAL
        self._lock: IO[str] | None = None
        self._file: IO[bytes] | None = None
        self._rows: dict[str, dict[str, Any]] = {}
        self._last_sync = time.monotonic()
        self.dropped_partial = False

    def __enter__(self) -> Journal:
        self.folder.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.folder / ".lock", "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            self._lock = None
            raise InputError(f"--out: {self.folder}: another sweep is writing there") from None
        self._rows, good_end, self.dropped_partial = read_journal(self.path)
        self._file = open(self.path, "ab")
        if self._file.tell() != good_end:
            self._file.truncate(good_end)
            self._file.seek(good_end)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._file is not None:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self._file = None
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    @property
    def rows(self) -> dict[str, dict[str, Any]]:
        """case_id -> its row (as written), for every case in the journal."""
        return self._rows

    def append(self, rows: list[dict[str, Any]]) -> None:
        """Record finished cases (each a dict with at least ``case_id``)."""
        assert self._file is not None, "open the journal with 'with'"
        data = b"".join(
            json.dumps(r, separators=(",", ":"), allow_nan=True).encode() + b"\n" for r in rows
        )
        self._file.write(data)
        self._file.flush()
        if time.monotonic() - self._last_sync > FSYNC_EVERY_S:
            os.fsync(self._file.fileno())
            self._last_sync = time.monotonic()
        for r in rows:
            self._rows[r["case_id"]] = r


def read_journal(path: Path) -> tuple[dict[str, dict[str, Any]], int, bool]:
    """Rows of a journal: (case_id -> row (last wins), byte length of the whole lines,
    whether a partial last line was dropped)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return {}, 0, False
    end = data.rfind(b"\n") + 1
    rows: dict[str, dict[str, Any]] = {}
    for line in data[:end].splitlines():
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            raise InputError(
                f"{path}: a line in the middle is not JSON; the journal is damaged"
            ) from None
        rows[row["case_id"]] = row
    return rows, end, end != len(data)


def write_table(folder: Path, table: pa.Table, csv: bool = False) -> list[Path]:
    """Write ``results.parquet`` (and ``results.csv``) atomically; returns the paths."""
    out = []
    target = folder / RESULTS
    tmp = folder / f".{RESULTS}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, target)
    out.append(target)
    if csv:
        target_csv = folder / RESULTS_CSV
        tmp_csv = folder / f".{RESULTS_CSV}.tmp"
        pa_csv.write_csv(table, tmp_csv)
        os.replace(tmp_csv, target_csv)
        out.append(target_csv)
    return out


def read_results(folder: str | Path) -> pa.Table:
    """``DIR/results.parquet`` as a :class:`pyarrow.Table`."""
    path = Path(folder) / RESULTS
    if not path.is_file():
        raise InputError(f"{folder}: no {RESULTS} here (run 'sitstand sweep --out {folder}')")
    return pq.read_table(path)
