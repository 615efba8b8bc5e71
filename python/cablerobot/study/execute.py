"""Running a study on Dask: the driver.

The driver computes the design, opens the database (refusing another study's), drops the
keys already finished, and keeps a bounded window of batches in flight on the Dask cluster,
consuming them with ``as_completed`` and committing each batch's runs as it arrives.

Batching: the first batches hold one run each; once a run's wall time w is known, batches
hold about ``target_batch_seconds / w`` runs (at least 1), and never more than a fair share
of what is left, so the last batches still spread over every worker. For 2 s runs a batch is
one run (the scheduler's few milliseconds per task are < 1 % of it); for a millisecond run
function batches of ~1000 runs keep the scheduler's load at a few tasks per second.

Failures: a run that raises is a failed record (run_batch). A worker that dies has its tasks
rescheduled by Dask on the other workers; a batch that kills workers repeatedly
(``KilledWorker``) is split into single runs, and a single run that does is recorded as failed
with that message. Ctrl-C (KeyboardInterrupt) cancels what is in flight, keeps every stored
run and raises :class:`StudyInterrupted` with the command that resumes.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import math
import os
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from cablerobot.study.distributions import Distribution, design_matrix
from cablerobot.study.runs import RunRecord, resolve_run_function, run_batch
from cablerobot.study.spec import Study, canonical_json, load_study, sha256
from cablerobot.study.store import Store

__all__ = ["run", "StudyInterrupted", "KeyMaker", "design_from_canonical", "run_key", "samples"]

#: Batches aim at about this much work each [s].
TARGET_BATCH_SECONDS = 1.0


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a study; every finished run is stored. str() says how to resume."""


class KeyMaker:
    """The key of a run: SHA-256 of the canonical JSON ``{"params": {...}, "run": "<SHA-256
    of the canonical JSON of the shared run inputs>"}`` (one definition). The shared inputs
    (with the robot file's text, kilobytes) are hashed once, so a key costs one small hash."""

    def __init__(self, run_inputs: Dict[str, Any]):
        self._run = sha256(canonical_json(run_inputs))

    def __call__(self, values: Dict[str, float]) -> str:
        params = canonical_json({k: float(v) for k, v in values.items()})
        return sha256('{"params":' + params + ',"run":"' + self._run + '"}')


def run_key(run_inputs: Dict[str, Any], values: Dict[str, float]) -> str:
    """The key of one run (see :class:`KeyMaker`)."""
    return KeyMaker(run_inputs)(values)


def design_from_canonical(canonical: Dict[str, Any]) -> Tuple[List[str], np.ndarray]:
    """Parameter names and the design matrix of a study in canonical form (the study file's
    or the one stored in a database: the same design either way)."""
    names = [p["name"] for p in canonical["parameters"]]
    distributions = []
    levels: Dict[int, int] = {}
    design = canonical["design"]
    for i, p in enumerate(canonical["parameters"]):
        args = {k: v for k, v in p.items() if k not in ("name", "how", "levels", "distribution")}
        for key in ("values", "weights"):
            if key in args:
                args[key] = tuple(args[key])
        distributions.append(Distribution(p["distribution"], **args))
        levels[i] = int(p.get("levels") or design.get("levels", 0))
    matrix = design_matrix(
        design["type"],
        distributions,
        int(design.get("n", 0)),
        int(design.get("seed", 0)),
        levels,
        bool(design.get("second_order", False)),
    )
    return names, matrix


def samples(canonical: Dict[str, Any]) -> Tuple[List[str], np.ndarray, List[str]]:
    """(names, design matrix, key of each row)."""
    names, matrix = design_from_canonical(canonical)
    key = KeyMaker(canonical["run"])
    keys = [key(dict(zip(names, row, strict=True))) for row in matrix.tolist()]
    return names, matrix, keys


def _client(client: Any, scheduler: Optional[str], workers: Optional[int]) -> Tuple[Any, Any]:
    """(client, what to close when done: None for the caller's client, else our client
    (a scheduler address) or our local cluster)."""
    if client is not None:
        return client, None
    from dask import distributed

    dd: Any = distributed  # dask's functions are not annotated

    if scheduler:
        try:
            own = dd.Client(scheduler, timeout="30s")
            return own, own
        except (OSError, TimeoutError) as error:
            raise RuntimeError(
                f"study run fails: cannot reach the Dask scheduler at {scheduler} ({error})"
            ) from None
    # Workers inherit the environment: one BLAS thread each (one process per core).
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    n = workers or os.cpu_count() or 1
    cluster = dd.LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        memory_limit=0,
        silence_logs=logging.ERROR,
    )
    return dd.Client(cluster), cluster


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


def run(
    study: Union[str, Study],
    db: str,
    *,
    client: Any = None,
    scheduler: Optional[str] = None,
    workers: Optional[int] = None,
    quiet: bool = True,
    batch_size: Optional[int] = None,
) -> Any:
    """Runs a study (or the runs its database does not hold yet) and returns its table.

    Parameters
    ----------
    study : str or Study
        A study file (docs/study-file.md) or a parsed :class:`Study`.
    db : str
        The results database (SQLite); created if missing, resumed if it holds this study.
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

    Returns
    -------
    pandas.DataFrame
        One row per design sample (see :func:`cablerobot.study.table`).

    Raises
    ------
    StudyFileError, StudyMismatchError, StudyInterrupted
    """
    from cablerobot.study.analysis import table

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
    resolve_run_function(study.run_function)  # fail here, not on every worker
    canonical = study.canonical()
    names, matrix, keys = samples(canonical)
    unique: Dict[str, Tuple[int, Dict[str, float]]] = {}
    for index, (key, row) in enumerate(zip(keys, matrix.tolist(), strict=True)):
        unique.setdefault(key, (index, dict(zip(names, row, strict=True))))
    store = Store(db, study, len(unique))
    try:
        done = store.finished_keys()
        pending = [(k, i, p) for k, (i, p) in unique.items() if k not in done]
        if pending:
            show = not quiet and sys.stderr.isatty()
            failed = int(
                store.connection.execute(
                    "SELECT COUNT(*) FROM runs WHERE status = 'failed'"
                ).fetchone()[0]
            )
            progress = _Progress(len(unique), len(unique) - len(pending), failed, show)
            try:
                _drive(study, store, pending, client, scheduler, workers, batch_size, progress)
            finally:
                progress.close()
    finally:
        store.close()
    return table(db)


def _drive(
    study: Study,
    store: Store,
    pending: List[Tuple[str, int, Dict[str, float]]],
    client: Any,
    scheduler: Optional[str],
    workers: Optional[int],
    batch_size: Optional[int],
    progress: _Progress,
) -> None:
    from dask import distributed
    from distributed.scheduler import KilledWorker

    dd: Any = distributed  # dask's functions are not annotated

    client, cluster = _client(client, scheduler, workers)
    futures: Dict[Any, List[Tuple[str, int, Dict[str, float]]]] = {}
    try:
        threads = max(1, sum(client.nthreads().values()))
        window = study.window or 2 * threads
        fixed = batch_size or study.batch_size
        inputs = study.run_inputs()
        queue = list(reversed(pending))  # pop() from the end = design order
        retry: List[List[Tuple[str, int, Dict[str, float]]]] = []
        mean_run = math.nan
        finished_runs, finished_seconds = 0, 0.0

        def next_batch() -> List[Tuple[str, int, Dict[str, float]]]:
            if retry:
                return retry.pop()
            if fixed:
                size = fixed
            elif math.isnan(mean_run):
                size = 1
            else:
                size = max(1, int(TARGET_BATCH_SECONDS / max(mean_run, 1e-9)))
                size = min(size, max(1, math.ceil(len(queue) / (2 * threads))))
            return [queue.pop() for _ in range(min(size, len(queue)))]

        def submit(ac: Any) -> None:
            while len(futures) < window and (queue or retry):
                batch = next_batch()
                future = client.submit(run_batch, study.run_function, inputs, batch, pure=False)
                futures[future] = batch
                ac.add(future)

        ac = dd.as_completed()
        submit(ac)
        for future in ac:
            batch = futures.pop(future)
            try:
                records = future.result()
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
                store.add(records)
                progress.update(records)
                finished_runs += len(records)
                finished_seconds += sum(r.wall_time for r in records)
                mean_run = finished_seconds / finished_runs
            submit(ac)
    except (OSError, asyncio.CancelledError, concurrent.futures.CancelledError) as error:
        # the scheduler went away: CommClosedError is an OSError; the futures of a client
        # that lost its scheduler are cancelled (FutureCancelledError)
        raise RuntimeError(
            f"study run fails: lost the Dask cluster ({type(error).__name__}: {error}); "
            f"{len(store.finished_keys())} runs are stored in {store.path}; resume with: "
            f"cablerobot study run {study.source} --db {store.path}"
        ) from None
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        raise StudyInterrupted(
            f"interrupted: {len(store.finished_keys())} runs are stored in {store.path}; "
            f"resume with: cablerobot study run {study.source} --db {store.path}"
        ) from None
    finally:
        if cluster is not None:
            try:
                client.close(timeout=5)
                if cluster is not client:
                    cluster.close(timeout=10)
            except Exception:  # noqa: BLE001 - shutting down after an error; the data is safe
                pass
