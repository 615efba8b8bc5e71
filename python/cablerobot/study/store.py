"""The results database of a study (SQLite, WAL) and the per-run time-series files.

Only the driver writes. One row per finished run, keyed by the hash of the run's canonical
inputs (:func:`~cablerobot.study.spec.run_key`), committed as the results arrive; a SIGKILL of the driver loses
at most the runs in flight (SQLite's journal keeps the file consistent: ``PRAGMA
integrity_check`` passes). Time series go to ``<db>.series/<key>.npz``, each written under a
temporary name and renamed into place before its row is committed, so a row never points to
a missing or partial file.

The ``meta`` table holds the schema version and the study (its id and canonical JSON), so a
database answers for itself (``study status``, ``study report``) and a changed study file is
refused instead of mixing two studies' runs.
"""

from __future__ import annotations

import json
import os
import sqlite3
import tempfile
import time
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Optional, Set, Tuple

import numpy as np

from cablerobot.study.runs import RunRecord
from cablerobot.study.spec import Study, canonical_json

__all__ = ["SCHEMA_VERSION", "Store", "StudyMismatchError", "StoreStatus", "read_status"]

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
  key TEXT PRIMARY KEY,
  study_id TEXT NOT NULL,
  idx INTEGER NOT NULL,
  params TEXT NOT NULL,
  status TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
  metrics TEXT NOT NULL,
  error TEXT NOT NULL,
  detail TEXT NOT NULL,
  wall_time REAL NOT NULL,
  worker TEXT NOT NULL,
  finished REAL NOT NULL,
  series TEXT
);
-- status reads only this index (a covering index: no scan of the wide rows)
CREATE INDEX IF NOT EXISTS runs_progress ON runs (status, finished, wall_time);
"""


class StudyMismatchError(ValueError):
    """The database holds another study's runs (or another schema)."""


def _diff(old: Any, new: Any, path: str = "") -> List[str]:
    """Paths where two canonical studies differ (at most a few, for the message)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out: List[str] = []
        for key in sorted(set(old) | set(new)):
            out += _diff(old.get(key), new.get(key), f"{path}.{key}" if path else str(key))
        return out
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        out = []
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            out += _diff(a, b, f"{path}[{i}]")
        return out
    return [] if old == new else [path or "(whole study)"]


@dataclass(frozen=True)
class StoreStatus:
    """What ``study status`` prints."""

    path: str
    name: str
    study_id: str
    total: int
    done: int
    failed: int
    first_finished: Optional[float]
    last_finished: Optional[float]
    run_seconds: float

    def describe(self) -> str:
        """Several lines: the study, progress and failures."""
        lines = [
            f"study '{self.name}' ({self.study_id[:12]}) in {self.path}",
            f"runs: {self.done} of {self.total} finished ({self.done - self.failed} ok, "
            f"{self.failed} failed), {max(self.total - self.done, 0)} to go",
        ]
        if self.done and self.first_finished is not None and self.last_finished is not None:
            span = self.last_finished - self.first_finished
            rate = (self.done - 1) / span if span > 0 else float("nan")
            lines.append(
                f"mean run {self.run_seconds / self.done:.3g} s; last result "
                f"{time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(self.last_finished))}"
                + (f"; {rate:.3g} runs/s over the recorded span" if rate == rate else "")
            )
        if self.done < self.total:
            lines.append("resume: cablerobot study run STUDY_FILE --db " + self.path)
        return "\n".join(lines)


def _connect(path: str, readonly: bool = False) -> sqlite3.Connection:
    if readonly:
        connection = sqlite3.connect(f"file:{os.path.abspath(path)}?mode=ro", uri=True, timeout=30)
    else:
        connection = sqlite3.connect(path, timeout=30)
        connection.execute("PRAGMA journal_mode=WAL")
        connection.execute("PRAGMA synchronous=NORMAL")
    return connection


def _meta(connection: sqlite3.Connection) -> Dict[str, str]:
    try:
        return dict(connection.execute("SELECT key, value FROM meta").fetchall())
    except sqlite3.DatabaseError as error:
        raise StudyMismatchError(f"not a study database ({error})") from None


def read_status(path: str) -> StoreStatus:
    """The progress of the study in a database (fast: a few aggregate queries)."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"study status fails: no database {path!r}")
    connection = _connect(path, readonly=True)
    try:
        meta = _meta(connection)
        if "study_id" not in meta:
            raise StudyMismatchError(f"study status fails: {path} is not a study database")
        done, failed, first, last, seconds = connection.execute(
            "SELECT COUNT(*), COALESCE(SUM(status = 'failed'), 0), MIN(finished), MAX(finished), "
            "COALESCE(SUM(wall_time), 0) FROM runs"
        ).fetchone()
    finally:
        connection.close()
    return StoreStatus(
        path,
        meta["name"],
        meta["study_id"],
        int(meta["total_runs"]),
        done,
        failed,
        first,
        last,
        seconds,
    )


class Store:
    """The database of one study, opened by the driver."""

    def __init__(self, path: str, study: Study, total_runs: int):
        self.path = path
        self.series_dir = path + ".series"
        self.study = study
        existed = os.path.exists(path) and os.path.getsize(path) > 0
        self.connection = _connect(path)
        try:
            if existed:
                self._check(total_runs)
            else:
                self._create(total_runs)
        except BaseException:
            self.connection.close()
            raise

    def _create(self, total_runs: int) -> None:
        with self.connection:
            self.connection.executescript(_SCHEMA)
            meta = {
                "schema_version": str(SCHEMA_VERSION),
                "study_id": self.study.study_id,
                "study": canonical_json(self.study.canonical()),
                "name": self.study.name,
                "source": self.study.source,
                "created": repr(time.time()),
                "total_runs": str(total_runs),
            }
            self.connection.executemany("INSERT INTO meta VALUES (?, ?)", meta.items())

    def _check(self, total_runs: int) -> None:
        meta = _meta(self.connection)
        if "schema_version" not in meta or "study_id" not in meta:
            raise StudyMismatchError(f"study run fails: {self.path} is not a study database")
        if int(meta["schema_version"]) != SCHEMA_VERSION:
            raise StudyMismatchError(
                f"study run fails: {self.path} has schema version {meta['schema_version']}, "
                f"this cablerobot reads version {SCHEMA_VERSION}"
            )
        if meta["study_id"] != self.study.study_id:
            changed = _diff(json.loads(meta["study"]), self.study.canonical())
            shown = ", ".join(changed[:6]) + (
                f" and {len(changed) - 6} more" if len(changed) > 6 else ""
            )
            raise StudyMismatchError(
                f"study run fails: {self.path} holds the runs of another version of study "
                f"'{meta['name']}' (from {meta.get('source', '?')}); the study file "
                f"{self.study.source} differs in: {shown}. Use a new --db for the changed "
                "study, or the original study file to resume"
            )

    def finished_keys(self) -> Set[str]:
        """Keys of the runs stored so far."""
        return {row[0] for row in self.connection.execute("SELECT key FROM runs")}

    def _write_series(self, key: str, series: Dict[str, np.ndarray]) -> str:
        os.makedirs(self.series_dir, exist_ok=True)
        name = f"{key}.npz"
        fd, tmp = tempfile.mkstemp(prefix=f".{key}.", suffix=".tmp", dir=self.series_dir)
        try:
            with os.fdopen(fd, "wb") as out:
                savez: Any = np.savez  # numpy's stub types **arrays too narrowly
                savez(out, **series)
                out.flush()
                os.fsync(out.fileno())
            os.replace(tmp, os.path.join(self.series_dir, name))
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return name

    def add(self, records: Iterable[RunRecord]) -> int:
        """Stores finished runs (one transaction); a key already there is left as it is."""
        rows = []
        study_id = self.study.study_id
        now = time.time()
        for r in records:
            series = self._write_series(r.key, r.series) if r.series is not None else None
            rows.append(
                (
                    r.key,
                    study_id,
                    r.index,
                    canonical_json(r.params),
                    r.status,
                    canonical_json(r.metrics),
                    r.error,
                    r.detail,
                    r.wall_time,
                    r.worker,
                    now,
                    series,
                )
            )
        with self.connection:
            cursor = self.connection.executemany(
                "INSERT OR IGNORE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows
            )
        return cursor.rowcount

    def close(self) -> None:
        """Closes the database connection."""
        self.connection.close()


def load_rows(path: str) -> Tuple[Dict[str, str], List[Tuple[Any, ...]]]:
    """The meta table and every run row (key, idx, params, status, metrics, error, detail,
    wall_time, worker, finished, series) of a database."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"no database {path!r}")
    connection = _connect(path, readonly=True)
    try:
        meta = _meta(connection)
        rows = connection.execute(
            "SELECT key, idx, params, status, metrics, error, detail, wall_time, worker, "
            "finished, series FROM runs"
        ).fetchall()
    finally:
        connection.close()
    return meta, rows
