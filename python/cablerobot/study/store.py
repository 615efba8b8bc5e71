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

import contextlib
import errno
import fcntl
import functools
import json
import math
import os
import socket
import sqlite3
import sys
import time
import urllib.parse
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Set, Tuple, TypeVar

import numpy as np

from cablerobot._outputs import create_temporary
from cablerobot.errors import OutputError
from cablerobot.study.runs import RunRecord
from cablerobot.study.spec import Study, canonical_json

__all__ = [
    "DriverLock",
    "SCHEMA_VERSION",
    "Store",
    "StoreLockedError",
    "StoreStatus",
    "StudyDatabaseError",
    "StudyInUseError",
    "StudyMismatchError",
    "json_value",
    "open_database",
    "read_status",
]

T = TypeVar("T")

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


class StudyDatabaseError(StudyMismatchError):
    """A file that is not a readable study database: not SQLite, damaged, a table missing,
    another schema version, a row whose values are not what the schema stores. The message
    is the same from ``study run``, ``status`` and ``report`` (:func:`open_database`): "study
    <command> fails: <path>: <what is wrong>"; exit code 2 (an input that cannot be read)."""


class StudyInUseError(ValueError):
    """Another study driver holds the database's lock (``<db>.lock``, with its PID)."""


class StoreLockedError(RuntimeError):
    """Another process kept the database locked longer than the driver waits for a commit."""


def json_value(value: Any) -> str:
    """The JSON stored in a run row: sorted keys, floats by repr (exact), and a non-finite
    metric (a run function may return inf) as the string "inf", "-inf" or "nan", which
    ``float()`` reads back; the row is always JSON (``json.dumps`` would write Infinity)."""

    def finite(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return repr(v)
        if isinstance(v, dict):
            return {k: finite(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [finite(x) for x in v]
        return v

    return json.dumps(finite(value), sort_keys=True, separators=(",", ":"), allow_nan=False)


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


#: The busy timeout of one attempt to write [s], short, so that Ctrl-C is seen while another
#: process holds the database locked (the driver retries, see :meth:`Store.add`).
BUSY_SECONDS = 0.5

#: How long the driver keeps retrying a commit while another process holds the database
#: locked before it stops as on Ctrl-C (what is stored is kept; the command resumes) [s].
LOCK_WAIT_SECONDS = 300.0


def _fails(command: str, path: str) -> str:
    return f"study {command} fails: {path}"


def _check_database_file(path: str, command: str) -> None:
    """FileNotFoundError / StudyDatabaseError unless ``path`` is an existing regular file."""
    if not os.path.lexists(path):
        raise FileNotFoundError(f"{_fails(command, path)}: no such database")
    if os.path.isdir(path):
        raise StudyDatabaseError(f"{_fails(command, path)}: not a study database (a directory)")
    if not os.path.isfile(path):
        raise StudyDatabaseError(
            f"{_fails(command, path)}: not a study database (not a regular file)"
        )


def _connect_readonly(path: str) -> sqlite3.Connection:
    """A read-only connection; on read-only storage (where SQLite cannot create a WAL
    database's ``-shm`` file) the database is opened ``immutable``, as it is there."""
    uri = "file:" + urllib.parse.quote(os.path.abspath(path))
    connection = sqlite3.connect(uri + "?mode=ro", uri=True, timeout=BUSY_SECONDS)
    try:
        connection.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return connection
    except sqlite3.OperationalError as error:
        connection.close()
        if "unable to open" not in str(error) and "readonly" not in str(error):
            raise
    return sqlite3.connect(uri + "?mode=ro&immutable=1", uri=True, timeout=BUSY_SECONDS)


def _meta(connection: sqlite3.Connection, path: str, command: str) -> Dict[str, str]:
    """The meta table of a study database, checked: StudyDatabaseError for anything else."""
    where = _fails(command, path)
    try:
        tables = {
            name
            for (name,) in connection.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }
    except sqlite3.DatabaseError as error:
        raise StudyDatabaseError(f"{where}: not a study database ({error})") from None
    missing = [t for t in ("meta", "runs") if t not in tables]
    if missing:
        raise StudyDatabaseError(f"{where}: not a study database (no table {' or '.join(missing)})")
    try:
        meta = {str(k): str(v) for k, v in connection.execute("SELECT key, value FROM meta")}
    except sqlite3.DatabaseError as error:
        raise StudyDatabaseError(f"{where}: not a study database ({error})") from None
    absent = [
        k for k in ("schema_version", "study_id", "study", "name", "total_runs") if k not in meta
    ]
    if absent:
        raise StudyDatabaseError(f"{where}: not a study database (meta has no {', '.join(absent)})")
    if meta["schema_version"] != str(SCHEMA_VERSION):
        raise StudyDatabaseError(
            f"{where}: has schema version {meta['schema_version']!r}; this cablerobot reads "
            f"version {SCHEMA_VERSION}"
        )
    try:
        study = json.loads(meta["study"])
        total = int(meta["total_runs"])
    except ValueError as error:
        raise StudyDatabaseError(f"{where}: meta is damaged ({error})") from None
    if not isinstance(study, dict) or total < 0:
        raise StudyDatabaseError(f"{where}: meta is damaged (study or total_runs)")
    return meta


def open_database(path: str, command: str) -> Tuple[sqlite3.Connection, Dict[str, str]]:
    """The one way ``study status``, ``report`` and ``run`` open an existing database for
    reading: (read-only connection, checked meta). Errors: FileNotFoundError (no file) or
    :class:`StudyDatabaseError`, each "study <command> fails: <path>: <why>" (exit 2)."""
    _check_database_file(path, command)
    try:
        connection = _connect_readonly(path)
    except sqlite3.DatabaseError as error:
        raise StudyDatabaseError(
            f"{_fails(command, path)}: not a study database ({error})"
        ) from None
    try:
        return connection, _meta(connection, path, command)
    except BaseException:
        connection.close()
        raise


def _query(connection: sqlite3.Connection, path: str, command: str, sql: str) -> List[Any]:
    try:
        return connection.execute(sql).fetchall()
    except sqlite3.DatabaseError as error:
        raise StudyDatabaseError(f"{_fails(command, path)}: damaged ({error})") from None


#: Finish times a row may hold: from 2000 to 3000 (time.time() of the driver that stored it).
_TIMES = (946684800.0, 32503680000.0)


def bad_finish_time(path: str, command: str, index: Any, key: Any, value: Any) -> Optional[str]:
    """The message for a row whose finish time is not a time (None if it is one)."""
    if isinstance(value, (int, float)) and _TIMES[0] <= value <= _TIMES[1]:
        return None
    return (
        f"study {command} fails: {path}: the row of run {index} (key {key}) has "
        f"finished = {value!r}, not a time (seconds since 1970)"
    )


def read_status(path: str) -> StoreStatus:
    """The progress of the study in a database (fast: a few aggregate queries)."""
    connection, meta = open_database(path, "status")
    try:
        [(done, failed, first, last, seconds)] = _query(
            connection,
            path,
            "status",
            "SELECT COUNT(*), COALESCE(SUM(status = 'failed'), 0), MIN(finished), MAX(finished), "
            "COALESCE(SUM(wall_time), 0) FROM runs",
        )
        for value, order in ((first, "ASC"), (last, "DESC")):
            if value is not None and bad_finish_time(path, "status", 0, 0, value):
                [(key, index)] = _query(
                    connection,
                    path,
                    "status",
                    f"SELECT key, idx FROM runs ORDER BY finished {order} LIMIT 1",
                )
                raise StudyDatabaseError(bad_finish_time(path, "status", index, key, value))
        if not isinstance(seconds, (int, float)) or not math.isfinite(seconds):
            raise StudyDatabaseError(
                f"study status fails: {path}: the runs' wall times do not add up to a number "
                f"({seconds!r})"
            )
    finally:
        connection.close()
    return StoreStatus(
        path,
        meta["name"],
        meta["study_id"],
        int(meta["total_runs"]),
        int(done),
        int(failed),
        first,
        last,
        float(seconds),
    )


class DriverLock:
    """The one driver of a database: an exclusive ``flock`` on ``<db>.lock``, which holds the
    driver's PID and host. A second driver is refused naming that PID. The kernel releases
    the lock when its process ends, however it ends (SIGKILL, a crash), so a lock file left by
    a dead driver is taken over (and said so on stderr); the lock file is removed when the
    driver ends."""

    def __init__(self, db: str, command: str = "run"):
        self.path = db + ".lock"
        self.db = db
        self.fd = -1
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as error:
                raise OutputError(
                    f"study {command} --db fails: cannot write '{self.path}' ({error.strerror})"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                holder = _read_holder(fd)
                os.close(fd)
                if error.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EACCES):
                    raise
                raise StudyInUseError(
                    f"study {command} fails: {db} is in use by another study driver "
                    f"({holder or 'a process'}, lock file {self.path}); wait for it to end "
                    "or stop it, then run the same command to resume"
                ) from None
            # the file may have been removed (and another created) between open and flock
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        self.fd = fd
        previous = _read_holder(fd)
        me = f"process {os.getpid()} on {socket.gethostname()}"
        if previous and previous != me:
            print(
                f"cablerobot study {command}: took over the lock {self.path} of {previous}, "
                "which ended without releasing it",
                file=sys.stderr,
            )
        os.ftruncate(fd, 0)
        os.pwrite(fd, (me + "\n").encode(), 0)

    def release(self) -> None:
        if self.fd < 0:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self.fd)
        self.fd = -1

    def __enter__(self) -> "DriverLock":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


def _read_holder(fd: int) -> str:
    try:
        return os.pread(fd, 256, 0).decode("utf-8", "replace").strip()
    except OSError:
        return ""


def _diff_message(path: str, meta: Dict[str, str], study: Study) -> str:
    changed = _diff(json.loads(meta["study"]), study.canonical())
    shown = ", ".join(changed[:6]) + (f" and {len(changed) - 6} more" if len(changed) > 6 else "")
    return (
        f"study run fails: {path} holds the runs of another version of study "
        f"'{meta['name']}' (from {meta.get('source', '?')}); the study file "
        f"{study.source} differs in: {shown}. Use a new --db for the changed "
        "study, or the original study file to resume"
    )


class Store:
    """The database of one study, opened by the driver (which holds its :class:`DriverLock`).

    ``Store(path, study)`` opens an existing database (checked by :func:`open_database`, then
    refused if it holds another study); ``Store(path, study, total_runs)`` creates a new one.
    Every write waits for another process holding the database locked: each attempt waits
    :data:`BUSY_SECONDS` (so Ctrl-C is seen), the attempts go on for ``lock_wait`` seconds
    (a message on stderr says so once), then :class:`StoreLockedError`."""

    def __init__(
        self,
        path: str,
        study: Study,
        total_runs: Optional[int] = None,
        lock_wait: float = LOCK_WAIT_SECONDS,
    ):
        self.path = path
        self.series_dir = path + ".series"
        self.study = study
        self.lock_wait = lock_wait
        self.created = total_runs is not None
        if total_runs is None:
            reader, meta = open_database(path, "run")
            reader.close()
            if meta["study_id"] != study.study_id:
                raise StudyMismatchError(_diff_message(path, meta, study))
            self.total_runs = int(meta["total_runs"])
        else:
            self.total_runs = total_runs
        self.connection = sqlite3.connect(path, timeout=BUSY_SECONDS)
        try:
            self._retry(lambda: self.connection.execute("PRAGMA journal_mode=WAL").fetchone())
            self.connection.execute("PRAGMA synchronous=NORMAL")
            if self.created:
                self._retry(self._create)
        except BaseException:
            self.connection.close()
            raise

    def _retry(self, attempt: Callable[[], T], kept: int = 0) -> T:
        """``attempt()``, again while another process holds the database locked."""
        deadline: Optional[float] = None
        while True:
            try:
                return attempt()
            except sqlite3.OperationalError as error:
                if "locked" not in str(error) and "busy" not in str(error):
                    raise
                now = time.monotonic()
                if deadline is None:
                    deadline = now + self.lock_wait
                    print(
                        f"cablerobot study run: {self.path} is locked by another process; "
                        f"retrying for up to {self.lock_wait:g} s"
                        + (f" ({kept} finished runs are kept until then)" if kept else ""),
                        file=sys.stderr,
                    )
                if now >= deadline:
                    raise StoreLockedError(
                        f"{self.path} stayed locked by another process for {self.lock_wait:g} s"
                        + (f" ({kept} finished runs could not be stored)" if kept else "")
                    ) from None
                time.sleep(0.2)

    def _create(self) -> None:
        with self.connection:
            self.connection.executescript(_SCHEMA)
            meta = {
                "schema_version": str(SCHEMA_VERSION),
                "study_id": self.study.study_id,
                "study": canonical_json(self.study.canonical()),
                "name": self.study.name,
                "source": self.study.source,
                "created": repr(time.time()),
                "total_runs": str(self.total_runs),
            }
            self.connection.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", meta.items())

    def stored(self, keys: Sequence[str]) -> Set[str]:
        """The keys among ``keys`` that the database holds (primary-key lookups)."""
        found: Set[str] = set()

        def lookup(sql: str, part: List[str]) -> List[Any]:
            return self.connection.execute(sql, part).fetchall()

        for start in range(0, len(keys), 500):
            part = list(keys[start : start + 500])
            sql = f"SELECT key FROM runs WHERE key IN ({','.join('?' * len(part))})"
            found.update(row[0] for row in self._retry(functools.partial(lookup, sql, part)))
        return found

    def count(self, status: Optional[str] = None) -> int:
        """The runs stored (with ``status``: of that status)."""
        sql = "SELECT COUNT(*) FROM runs" + ("" if status is None else " WHERE status = ?")
        args: Tuple[str, ...] = () if status is None else (status,)
        return int(self._retry(lambda: self.connection.execute(sql, args).fetchone()[0]))

    def _write_series(self, key: str, series: Dict[str, np.ndarray]) -> str:
        os.makedirs(self.series_dir, exist_ok=True)
        name = f"{key}.npz"
        fd, tmp = create_temporary(self.series_dir, f".{key}.", ".tmp")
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
        """Stores finished runs (one transaction); a key already there is left as it is.
        While another process holds the database locked the commit is retried with the runs
        kept (see the class); :class:`StoreLockedError` if it stays locked."""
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
                    json_value(r.params),
                    r.status,
                    json_value(r.metrics),
                    r.error,
                    r.detail,
                    r.wall_time,
                    r.worker,
                    now,
                    series,
                )
            )

        def commit() -> int:
            with self.connection:
                cursor = self.connection.executemany(
                    "INSERT OR IGNORE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows
                )
            return int(cursor.rowcount)

        return self._retry(commit, kept=len(rows))

    def close(self) -> None:
        """Closes the database connection."""
        self.connection.close()

    def remove(self) -> None:
        """Closes and deletes a database this store created (nothing stored in it)."""
        self.close()
        for suffix in ("", "-wal", "-shm", "-journal"):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.path + suffix)
        with contextlib.suppress(OSError):
            os.rmdir(self.series_dir)


def load_rows(path: str, command: str = "report") -> Tuple[Dict[str, str], List[Tuple[Any, ...]]]:
    """The meta table and every run row (key, idx, params, status, metrics, error, detail,
    wall_time, worker, finished, series) of a database (:func:`open_database`)."""
    connection, meta = open_database(path, command)
    try:
        rows = _query(
            connection,
            path,
            command,
            "SELECT key, idx, params, status, metrics, error, detail, wall_time, worker, "
            "finished, series FROM runs",
        )
    finally:
        connection.close()
    return meta, rows
