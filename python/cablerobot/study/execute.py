"""Running a study on Dask: the driver.

The driver computes the design, opens the database (refusing another study's), drops the
keys already finished, and keeps a bounded window of batches in flight on the Dask cluster,
consuming them with ``as_completed`` and committing each batch's runs as it arrives.

Batching: the first batches hold one run each; once a run's wall time w is known, batches
hold about ``TARGET_BATCH_SECONDS / w`` runs (at least 1), and never more than a fair share
of what is left, so the last batches still spread over every worker. For the 2 s paper path
(0.15-0.7 s a run) a batch is 7-30 runs; for a millisecond run function the fair share
bounds it, and the scheduler sees a few tasks per second per worker.

Failures: a run that raises is a failed record (run_batch). A worker that dies has its tasks
rescheduled by Dask on the other workers; a batch that kills workers repeatedly
(``KilledWorker``) is split into single runs, and a single run that does is recorded as failed
with that message. Ctrl-C (KeyboardInterrupt) cancels what is in flight, keeps every stored
run and raises :class:`StudyInterrupted` with the command that resumes.
"""

from __future__ import annotations

import asyncio
import collections
import concurrent.futures
import logging
import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Any, Deque, Dict, List, Optional, Sequence, Set, Tuple, Union

from cablerobot._outputs import check_output_path
from cablerobot.study.analysis import table
from cablerobot.study.design import (
    count_runs,
    design_blocks,
    design_from_canonical,
    design_size,
    keyed_blocks,
    samples,
)
from cablerobot.study.runs import BatchResult, RunRecord, resolve_run_function, run_batch
from cablerobot.study.spec import KeyMaker, Study, StudyFileError, load_study, run_key
from cablerobot.study.store import LOCK_WAIT_SECONDS, DriverLock, Store, StoreLockedError

__all__ = [
    "MAX_BATCH_RUNS",
    "StudyStopped",
    "adaptive_batch_size",
    "count_runs",
    "design_blocks",
    "design_size",
    "keyed_blocks",
    "ExecutionStats",
    "KeyMaker",
    "StudyInterrupted",
    "TaskTiming",
    "design_from_canonical",
    "execute",
    "local_cluster",
    "LOCAL_CLUSTER_CONFIG",
    "run",
    "run_key",
    "samples",
]

#: Batches aim at about this much work each [s]. A task costs ~10 ms of a worker's time
#: between tasks and ~12 ms of CPU in the driver, scheduler and worker (bench_study.py, on the
#: busy 2-core machine, one run per task: 1.5 % of a 0.7 s run); 5 s batches make that
#: ~0.2-0.4 %, while a killed worker or Ctrl-C still loses at most ~5 s of work per worker.
TARGET_BATCH_SECONDS = 5.0


@dataclass(frozen=True)
class TaskTiming:
    """One task on a worker: when it ran (the worker's clock) and the runs' share of it."""

    worker: str
    started: float
    finished: float
    runs: int
    run_seconds: float
    run_cpu_seconds: float


@dataclass(frozen=True)
class ExecutionStats:
    """Where the time of a study's execution went (docs/uncertainty-studies.md, "Overhead").

    Between ``started`` (the driver submits the first task) and ``finished`` (the last
    batch committed) every worker thread is, at each moment, either inside a run, inside a
    task but outside its runs (``run_batch``'s bookkeeping), idle between two of its tasks
    (``gap``: the scheduler's round trip, the driver's commit and next submit when nothing
    was queued), idle before its first task (``head``) or after its last (``tail``, the
    other workers finishing the last runs). So ``threads * wall = run_seconds +
    task_overhead + gap + head + tail`` (exactly, on one machine's clock). The overhead per
    run of the scheduler and the database is ``(task_overhead + gap) / runs``; head and
    tail are per study (and shrink relative to the study as it grows)."""

    runs: int
    tasks: int
    threads: int
    started: float
    finished: float
    run_seconds: float
    run_cpu_seconds: float
    task_seconds: float
    gap_seconds: float
    head_seconds: float
    tail_seconds: float
    store_seconds: float  # the driver writing and committing runs to SQLite
    submit_seconds: float  # the driver submitting tasks (pickling them)

    @property
    def wall(self) -> float:
        """Wall time of the execution [s]."""
        return self.finished - self.started

    @property
    def task_overhead_seconds(self) -> float:
        """Time in tasks outside the runs [s] (summed over tasks)."""
        return self.task_seconds - self.run_seconds

    @property
    def overhead_per_run(self) -> float:
        """Scheduler, transfer and database time per run that kept a worker from running."""
        return (self.task_overhead_seconds + self.gap_seconds) / max(self.runs, 1)

    @staticmethod
    def from_tasks(
        tasks: Sequence[TaskTiming],
        threads: int,
        started: float,
        finished: float,
        store_seconds: float,
        submit_seconds: float,
    ) -> "ExecutionStats":
        """Aggregates the per-task timings of one execution."""
        by_worker: Dict[str, List[TaskTiming]] = {}
        for task in tasks:
            by_worker.setdefault(task.worker, []).append(task)
        gap = head = tail = 0.0
        for own in by_worker.values():
            own.sort(key=lambda t: t.started)
            head += own[0].started - started
            tail += finished - own[-1].finished
            gap += sum(b.started - a.finished for a, b in zip(own, own[1:], strict=False))
        # threads that never got a task were idle throughout; a worker that joined later (or
        # replaced one that died: another pid) counts as a thread idle until its first task
        threads = max(threads, len(by_worker))
        idle = (threads - len(by_worker)) * (finished - started)
        return ExecutionStats(
            runs=sum(t.runs for t in tasks),
            tasks=len(tasks),
            threads=threads,
            started=started,
            finished=finished,
            run_seconds=sum(t.run_seconds for t in tasks),
            run_cpu_seconds=sum(t.run_cpu_seconds for t in tasks),
            task_seconds=sum(t.finished - t.started for t in tasks),
            gap_seconds=gap,
            head_seconds=head + idle / 2,
            tail_seconds=tail + idle / 2,
            store_seconds=store_seconds,
            submit_seconds=submit_seconds,
        )


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a study; every finished run is stored. str() says how to resume."""


class StudyStopped(RuntimeError):
    """The driver stopped a study it could not go on with (the database stayed locked by
    another process); every run committed is kept and str() says how to resume."""


#: The most runs in one task whatever the run time, so that a task's inputs and results (~100
#: bytes a run in the task graph, 0.6 kB a record) and the driver's commit of its runs stay
#: small (a megabyte, a fraction of a second) and Ctrl-C or a lost worker loses little.
MAX_BATCH_RUNS = 10_000


def adaptive_batch_size(
    mean_run: float, driver_per_run: float, remaining: int, threads: int
) -> int:
    """Runs in the next task: about ``TARGET_BATCH_SECONDS`` of work, counting each run's
    time on its worker (``mean_run``) and the driver's bookkeeping of it (``driver_per_run``:
    its key, submitting, committing; for runs of microseconds this is most of the time), at
    most a fair share of what is left (``remaining / (2 threads)``, so the last tasks spread
    over every worker) and at most :data:`MAX_BATCH_RUNS`; 1 while no run time is known."""
    if math.isnan(mean_run):
        return 1
    size = int(TARGET_BATCH_SECONDS / max(mean_run + max(driver_per_run, 0.0), 1e-9))
    fair = math.ceil(max(remaining, 0) / (2 * max(threads, 1)))
    return max(1, min(size, fair, MAX_BATCH_RUNS))


Run = Tuple[str, int, Dict[str, float]]


class _Pending:
    """The runs still to do, in design order, a block of the design at a time: a row is
    skipped if its key is stored, in flight (``outstanding``) or earlier in its block (a
    design that repeats a sample runs it once). The queue is refilled only when empty, so
    each key is checked against the database and the keys in flight at the same moment."""

    def __init__(self, canonical: Dict[str, Any], store: Store, outstanding: Set[str]):
        self.names = [p["name"] for p in canonical["parameters"]]
        self.blocks = keyed_blocks(canonical)
        self.queue: Deque[Run] = collections.deque()
        self.store = store
        self.outstanding = outstanding
        self.exhausted = False

    def pop(self) -> Optional[Run]:
        while not self.queue:
            if self.exhausted:
                return None
            block = next(self.blocks, None)
            if block is None:
                self.exhausted = True
                return None
            start, values, keys = block
            done = self.store.stored(keys)
            seen: Set[str] = set()
            for i, (key, row) in enumerate(zip(keys, values, strict=True)):
                if key in done or key in self.outstanding or key in seen:
                    continue
                seen.add(key)
                self.queue.append((key, start + i, dict(zip(self.names, row, strict=True))))
        run = self.queue.popleft()
        self.outstanding.add(run[0])
        return run


def _probe(scheduler: str, timeout: float) -> None:
    """Connects to ``scheduler`` and completes Dask's handshake within ``timeout`` seconds
    (Dask's own connect bounds the TCP connection but not the handshake: a port that
    accepts and never answers would block the client for minutes)."""
    from distributed import comm as dask_comm

    connect: Any = getattr(dask_comm, "connect")  # noqa: B009 - not re-exported in its stubs

    async def attempt() -> None:
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout), timeout)
        await comm.close()

    try:
        asyncio.run(attempt())
    except (OSError, TimeoutError, asyncio.TimeoutError) as error:
        why = str(error) or f"no Dask handshake within {timeout:g} s"
        raise RuntimeError(
            f"study run fails: cannot reach the Dask scheduler at {scheduler} ({why})"
        ) from None


def _client(
    client: Any, scheduler: Optional[str], workers: Optional[int], timeout: float = 30.0
) -> Tuple[Any, Any]:
    """(client, what to close when done: None for the caller's client, else our client
    (a scheduler address) or our local cluster)."""
    if client is not None:
        return client, None
    from dask import distributed

    dd: Any = distributed  # dask's functions are not annotated

    if scheduler:
        _probe(scheduler, timeout)
        try:
            own = dd.Client(scheduler, timeout=f"{timeout}s")
            return own, own
        except (OSError, TimeoutError) as error:
            raise RuntimeError(
                f"study run fails: cannot reach the Dask scheduler at {scheduler} ({error})"
            ) from None
    cluster = local_cluster(workers or os.cpu_count() or 1)
    return dd.Client(cluster), cluster


#: Dask settings of the local cluster. Dask's defaults suit interactive work; a study's
#: workers only run long tasks, and on a machine whose cores the workers fill, every
#: background cycle is taken from the runs. Measured on the 2-core development machine with
#: an idle LocalCluster of 2 workers (benchmarks/bench_study.py prints the same account for
#: a study): the cluster's processes used 70 ms of CPU per second with the defaults, 17.5 ms
#: with these three (each alone: 62-65 ms; together they remove the wake-ups of the worker's
#: statistical profiler every 10 ms, the event loops' tick check every 20 ms and the system
#: monitor every 0.5 s, which the dashboard shows and a study does not need).
LOCAL_CLUSTER_CONFIG: Dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


def local_cluster(workers: int) -> Any:
    """The local Dask cluster of a study: ``workers`` processes of one thread, BLAS pinned to
    one thread, no memory limit (the runs are small; a limit would only make a busy machine
    pause workers), no fixed dashboard port, and :data:`LOCAL_CLUSTER_CONFIG` (the workers
    inherit it from the nannies)."""
    import dask
    from dask import distributed

    dd: Any = distributed  # dask's functions are not annotated
    # Workers inherit the environment: one BLAS thread each (one process per core).
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return dd.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            memory_limit=0,
            silence_logs=logging.ERROR,
        )


class _Progress:
    def __init__(self, total: int, initial: int, failed: int, show: bool):
        self.bar: Any = None
        self.failed = failed
        if show:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="run", dynamic_ncols=True)
            self.bar.set_postfix(failed=failed)

    def update(self, records: Sequence[RunRecord]) -> None:
        if self.bar is None:
            return
        self.failed += sum(r.status == "failed" for r in records)
        self.bar.update(len(records))
        self.bar.set_postfix(failed=self.failed)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(study: Union[str, Study], db: str, **options: Any) -> Any:
    """Runs a study (or the runs its database does not hold yet) and returns its table: a
    pandas DataFrame, one row per design sample (see :func:`cablerobot.study.analysis.table`).
    ``options`` are :func:`execute`'s (client, scheduler, workers, quiet, batch_size,
    connect_timeout, lock_wait).

    Raises
    ------
    StudyFileError, StudyMismatchError, StudyInterrupted
    """
    execute(study, db, **options)
    return table(db, "run")


def execute(
    study: Union[str, Study],
    db: str,
    *,
    client: Any = None,
    scheduler: Optional[str] = None,
    workers: Optional[int] = None,
    quiet: bool = True,
    batch_size: Optional[int] = None,
    connect_timeout: float = 30.0,
    lock_wait: float = LOCK_WAIT_SECONDS,
) -> Optional[ExecutionStats]:
    """Runs a study (or the runs its database does not hold yet) and returns where the
    time went (:class:`ExecutionStats`; None if nothing was left to run). :func:`run` is this
    and the table.

    Parameters
    ----------
    study : str or Study
        A study file (docs/study-file.md) or a parsed :class:`~cablerobot.study.spec.Study`.
    db : str
        The results database (SQLite); created if missing, resumed if it holds this study.
        One driver at a time: ``<db>.lock`` holds its PID (:class:`~cablerobot.study.store.StudyInUseError`).
    client : dask.distributed.Client, optional
        Run on this client's cluster.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler (``dask scheduler`` / ``dask worker``).
    workers : int, optional
        Without client or scheduler: the number of local worker processes (default: one per
        core).
    quiet : bool
        No progress bar (default for Python; the CLI shows one on a terminal).
    batch_size : int, optional
        Runs per Dask task; default the study's ``execution.batch_size``, else adaptive.
    connect_timeout : float
        Seconds to reach ``scheduler``, its handshake included.
    lock_wait : float
        Seconds a commit waits for another process that holds the database locked before the
        study stops (:class:`StudyStopped`; what is stored is kept).

    Returns
    -------
    ExecutionStats or None

    Raises
    ------
    StudyFileError, StudyMismatchError, StudyDatabaseError, StudyInUseError, OutputError,
    StudyInterrupted, StudyStopped
    """
    if not isinstance(study, Study):
        study = load_study(str(study))
    if client is not None and (scheduler or workers):
        raise ValueError("study run fails: give a client, or a scheduler / a number of workers")
    if scheduler and workers:
        raise ValueError(
            "study run fails: --workers starts a local cluster; with --scheduler the cluster's workers run the study"
        )
    if workers is not None and workers < 1:
        raise ValueError(f"study run fails: workers must be >= 1, got {workers}")
    if not (connect_timeout > 0 and math.isfinite(connect_timeout)):
        raise ValueError(f"study run fails: connect_timeout must be > 0 s, got {connect_timeout}")
    resolve_run_function(study.run_function)  # fail here, not on every worker
    canonical = study.canonical()
    check_output_path(db, "study run --db")  # a directory, a device, a missing folder
    lock = DriverLock(db)
    store: Optional[Store] = None
    try:
        if os.path.isfile(db) and os.path.getsize(db) > 0:
            store = Store(db, study, lock_wait=lock_wait)
            if store.count() >= store.total_runs:
                return None
        own_client, cluster = _client(client, scheduler, workers, connect_timeout)
        try:
            if store is None:  # created once the cluster is there: a failure leaves no file
                try:
                    total = count_runs(canonical)
                except ValueError as error:
                    raise StudyFileError(f"{study.source}: design: {error}") from None
                store = Store(db, study, total, lock_wait=lock_wait)
            return _drive(study, store, canonical, own_client, batch_size, quiet)
        except BaseException:
            if store is not None and store.created and store.count() == 0:
                store.remove()  # a new database that holds nothing: not left behind
                store = None
            raise
        finally:
            if cluster is not None:
                try:
                    own_client.close(timeout=5)
                    if cluster is not own_client:
                        cluster.close(timeout=10)
                except Exception:  # noqa: BLE001 - shutting down after an error; the data is safe
                    pass
    finally:
        if store is not None:
            store.close()
        lock.release()


def _resume(study: Study, store: Store) -> str:
    return (
        f"{store.count()} runs are stored in {store.path}; resume with: "
        f"cablerobot study run {study.source} --db {store.path}"
    )


def _drive(
    study: Study,
    store: Store,
    canonical: Dict[str, Any],
    client: Any,
    batch_size: Optional[int],
    quiet: bool,
) -> Optional[ExecutionStats]:
    from dask import distributed
    from distributed.scheduler import KilledWorker

    dd: Any = distributed  # dask's functions are not annotated

    stored = store.count()
    if stored >= store.total_runs:
        return None
    show = not quiet and sys.stderr.isatty()
    progress = _Progress(store.total_runs, stored, store.count("failed"), show)
    futures: Dict[Any, List[Run]] = {}
    outstanding: Set[str] = set()  # keys submitted (or to retry) and not yet stored
    try:
        threads = max(1, sum(client.nthreads().values()))
        window = study.window or 2 * threads
        fixed = batch_size or study.batch_size
        inputs = study.run_inputs()
        pending = _Pending(canonical, store, outstanding)
        retry: List[List[Run]] = []
        mean_run = math.nan
        finished_runs, finished_seconds = 0, 0.0
        timings: List[TaskTiming] = []
        store_seconds = submit_seconds = 0.0

        def next_batch() -> List[Run]:
            if retry:
                return retry.pop()
            if fixed:
                size = fixed
            else:
                handled = max(finished_runs, 1)
                size = adaptive_batch_size(
                    mean_run,
                    (store_seconds + submit_seconds) / handled,
                    store.total_runs - stored - len(outstanding),
                    threads,
                )
            batch: List[Run] = []
            while len(batch) < size:
                run = pending.pop()
                if run is None:
                    break
                batch.append(run)
            return batch

        def submit(ac: Any) -> None:
            nonlocal submit_seconds
            start = time.perf_counter()
            while len(futures) < window:
                batch = next_batch()
                if not batch:
                    break
                future = client.submit(run_batch, study.run_function, inputs, batch, pure=False)
                futures[future] = batch
                ac.add(future)
            submit_seconds += time.perf_counter() - start

        ac = dd.as_completed()
        started = time.time()
        submit(ac)
        for future in ac:
            batch = futures.pop(future)
            try:
                result: BatchResult = future.result()
                records = result.records
                timings.append(
                    TaskTiming(
                        result.worker,
                        result.started,
                        result.finished,
                        len(records),
                        sum(r.wall_time for r in records),
                        sum(r.cpu_time for r in records),
                    )
                )
            except KilledWorker as error:
                if len(batch) > 1:
                    retry.extend([[run] for run in batch])
                    records = []
                else:
                    key, index, params = batch[0]
                    records = [
                        RunRecord(
                            key,
                            index,
                            params,
                            "failed",
                            {},
                            f"KilledWorker: the run killed its worker process repeatedly ({error})",
                        )
                    ]
            if records:
                start = time.perf_counter()
                stored += store.add(records)
                store_seconds += time.perf_counter() - start
                outstanding.difference_update(r.key for r in records)
                progress.update(records)
                finished_runs += len(records)
                finished_seconds += sum(r.wall_time for r in records)
                mean_run = finished_seconds / finished_runs
            submit(ac)
        return ExecutionStats.from_tasks(
            timings, threads, started, time.time(), store_seconds, submit_seconds
        )
    except (OSError, asyncio.CancelledError, concurrent.futures.CancelledError) as error:
        # the scheduler went away: CommClosedError is an OSError; the futures of a client
        # that lost its scheduler are cancelled (FutureCancelledError)
        raise RuntimeError(
            f"study run fails: lost the Dask cluster ({type(error).__name__}: {error}); "
            + _resume(study, store)
        ) from None
    except StoreLockedError as error:
        for future in futures:
            future.cancel()
        raise StudyStopped(f"study run stopped: {error}; " + _resume(study, store)) from None
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        raise StudyInterrupted("interrupted: " + _resume(study, store)) from None
    finally:
        progress.close()
