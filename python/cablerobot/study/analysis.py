"""Statistics of a finished (or partly finished) study, read from its database.

- the probability that the specification holds (every constraint of the study: the run's
  ``feasible`` flag) with an exact Clopper-Pearson interval;
- percentiles (5/50/95/99) of every metric over the successful runs;
- the failed runs, with their parameters and messages;
- with a Saltelli/Sobol' design, first-order and total Sobol' indices of every metric with
  bootstrap confidence intervals (SALib), computed on the unit-hypercube points the design was
  made from (the indices of the parameters themselves: Sobol' indices do not change under a
  per-input monotone transform such as a quantile function).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import asdict, dataclass
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from cablerobot.study.design import samples
from cablerobot.study.spec import METRICS
from cablerobot.study.store import StudyDatabaseError, bad_finish_time, load_rows

__all__ = [
    "Probability",
    "MetricSummary",
    "SobolIndices",
    "Failure",
    "StudyAnalysis",
    "clopper_pearson",
    "table",
    "analyze",
    "sobol_indices",
]

PERCENTILES = (5.0, 50.0, 95.0, 99.0)


@dataclass(frozen=True)
class Probability:
    """``successes`` of ``trials`` with an exact (Clopper-Pearson) interval."""

    successes: int
    trials: int
    estimate: float
    low: float
    high: float
    confidence: float


def clopper_pearson(successes: int, trials: int, confidence: float = 0.95) -> Probability:
    """The exact binomial interval: the Beta quantiles ``B(a/2; k, n-k+1)`` and ``B(1-a/2;
    k+1, n-k)`` (0 and 1 at the ends)."""
    from scipy.stats import beta

    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(
            f"clopper_pearson fails: expected 0 <= successes <= trials, trials >= 1, got {successes}, {trials}"
        )
    if not 0 < confidence < 1:
        raise ValueError(f"clopper_pearson fails: expected 0 < confidence < 1, got {confidence}")
    alpha = 1.0 - confidence
    k, n = successes, trials
    low = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return Probability(k, n, k / n, low, high, confidence)


@dataclass(frozen=True)
class MetricSummary:
    """Statistics of one metric over the finished runs: count, mean, extremes and
    percentiles (in the metric's unit)."""

    name: str
    count: int
    mean: float
    minimum: float
    maximum: float
    percentiles: Tuple[Tuple[float, float], ...]  # (percent, value)
    # runs whose value is inf or -inf (not in count and the statistics, which are over the
    # finite values: a percentile of a sample holding inf is not a number)
    nonfinite: int = 0

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile (one of those computed)."""
        return dict(self.percentiles)[q]


@dataclass(frozen=True)
class SobolIndices:
    """First-order (``S1``) and total (``ST``) Sobol' indices of one metric per parameter,
    with their bootstrap confidence half-widths."""

    metric: str
    names: Tuple[str, ...]
    S1: Tuple[float, ...]
    S1_conf: Tuple[float, ...]
    ST: Tuple[float, ...]
    ST_conf: Tuple[float, ...]
    warning: str = ""


@dataclass(frozen=True)
class Failure:
    """A run that raised: its design index, parameters and error message."""

    index: int
    params: Dict[str, float]
    error: str


@dataclass(frozen=True)
class StudyAnalysis:
    """Everything a study report shows: design, probabilities, metric statistics,
    Sobol' indices and failures."""

    name: str
    study_id: str
    design: Dict[str, Any]
    parameters: Tuple[str, ...]
    total: int
    done: int
    failed: int
    feasibility: Optional[Probability]
    metrics: Tuple[MetricSummary, ...]
    sobol: Tuple[SobolIndices, ...]
    failures: Tuple[Failure, ...]
    sobol_note: str = ""
    # design indices of the successful runs in which a motor's torque limit reached zero
    # (metric zero_torque_limit_samples > 0; their peak_torque_ratio excludes those samples)
    zero_limit_runs: Tuple[int, ...] = ()

    def to_dict(self) -> Dict[str, Any]:
        """The analysis as JSON-ready types."""
        return asdict(self)


def _study(meta: Dict[str, str]) -> Dict[str, Any]:
    return dict(json.loads(meta["study"]))


def _metrics(db: str, command: str, row: Tuple[Any, ...]) -> Dict[str, float]:
    """A row's metrics, checked: StudyDatabaseError naming the row if they are not a JSON
    object of numbers (a non-finite number is stored as "inf", "-inf" or "nan")."""
    where = f"study {command} fails: {db}: the row of run {row[1]} (key {row[0]})"
    try:
        value = json.loads(row[4])
        if not isinstance(value, dict):
            raise ValueError(f"expected a JSON object, got {type(value).__name__}")
        metrics = {str(k): float(v) for k, v in value.items()}
    except (TypeError, ValueError) as error:
        raise StudyDatabaseError(
            f"{where} has metrics that are not a JSON object of numbers ({error}): {str(row[4])[:80]!r}"
        ) from None
    if row[3] not in ("ok", "failed"):
        raise StudyDatabaseError(f"{where} has status {row[3]!r} (expected 'ok' or 'failed')")
    bad_time = bad_finish_time(db, command, row[1], row[0], row[9])
    if bad_time:
        raise StudyDatabaseError(bad_time)
    return metrics


def table(db: str, command: str = "report") -> Any:
    """The study as a pandas DataFrame, one row per design sample in design order: ``index``,
    ``key``, one column per parameter, ``status`` (``ok``, ``failed`` or ``pending``), one
    column per metric, ``error``, ``detail``, ``wall_time`` [s], ``worker``."""
    import pandas as pd

    meta, rows = load_rows(db, command)
    canonical = _study(meta)
    names, matrix, keys = samples(canonical)
    by_key = {row[0]: row for row in rows}
    parsed = {row[0]: _metrics(db, command, row) for row in rows}
    metric_names: List[str] = []
    for stored in parsed.values():
        for name in stored:
            if name not in metric_names:
                metric_names.append(name)
    records: List[Dict[str, Any]] = []
    for index, (key, values) in enumerate(zip(keys, matrix.tolist(), strict=True)):
        record: Dict[str, Any] = {"index": index, "key": key}
        record.update(zip(names, values, strict=True))
        row: Optional[Tuple[Any, ...]] = by_key.get(key)
        metrics = parsed[key] if row else {}
        record["status"] = row[3] if row else "pending"
        for m in metric_names:
            record[m] = float(metrics.get(m, math.nan))
        record["error"] = row[5] if row else ""
        record["detail"] = row[6] if row else ""
        record["wall_time"] = float(row[7]) if row else math.nan
        record["worker"] = row[8] if row else ""
        record["series"] = row[10] if row else None
        records.append(record)
    columns = [
        "index",
        "key",
        *names,
        "status",
        *metric_names,
        "error",
        "detail",
        "wall_time",
        "worker",
        "series",
    ]
    return pd.DataFrame.from_records(records, columns=columns)


def sobol_indices(
    names: List[str], Y: np.ndarray, second_order: bool, bootstrap: int, seed: int, metric: str
) -> SobolIndices:
    """SALib's Sobol' analysis of outputs Y (in the order of the Saltelli design)."""
    from SALib.analyze import sobol

    problem = {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = sobol.analyze(
            problem,
            np.asarray(Y, dtype=float),
            calc_second_order=second_order,
            num_resamples=bootstrap,
            conf_level=0.95,
            seed=seed,
        )
    # SALib warns when some of its sub-samples are constant: kept with the indices.
    note = "; ".join(sorted({str(w.message) for w in caught}))

    def floats(key: str) -> Tuple[float, ...]:
        return tuple(float(v) for v in result[key])

    return SobolIndices(
        metric,
        tuple(names),
        floats("S1"),
        floats("S1_conf"),
        floats("ST"),
        floats("ST_conf"),
        note,
    )


def _ordered(names: List[str]) -> List[str]:
    """The closed-loop metrics in the order of :data:`METRICS`, then any others by name."""
    known = [m for m in METRICS if m in names]
    return known + sorted(n for n in names if n not in METRICS)


def analyze(db: str, data: Any = None) -> StudyAnalysis:
    """Every statistic of the study in database ``db`` (``data``: its :func:`table`, if
    already read)."""
    meta, _ = load_rows(db)
    canonical = _study(meta)
    frame = table(db) if data is None else data
    names = [p["name"] for p in canonical["parameters"]]
    ok = frame[frame["status"] == "ok"]
    failed = frame[frame["status"] == "failed"]
    reserved = {
        "index",
        "key",
        "status",
        "error",
        "detail",
        "wall_time",
        "worker",
        "series",
        *names,
    }
    metric_names = _ordered([c for c in frame.columns if c not in reserved])
    summaries = []
    for m in metric_names:
        values = ok[m].to_numpy(dtype=float)
        values = values[~np.isnan(values)]
        infinite = int(np.sum(np.isinf(values)))
        values = values[np.isfinite(values)]
        if values.size == 0 and not infinite:
            continue
        nan = float("nan")
        summaries.append(
            MetricSummary(
                m,
                int(values.size),
                float(np.mean(values)) if values.size else nan,
                float(np.min(values)) if values.size else nan,
                float(np.max(values)) if values.size else nan,
                tuple(
                    (q, float(np.percentile(values, q)) if values.size else nan)
                    for q in PERCENTILES
                ),
                infinite,
            )
        )
    feasibility = None
    if "feasible" in ok.columns and len(ok):
        flags = ok["feasible"].to_numpy(dtype=float)
        feasibility = clopper_pearson(int(np.sum(flags == 1.0)), int(flags.size))
    sobol: List[SobolIndices] = []
    note = ""
    design = canonical["design"]
    if design["type"] == "sobol":
        if len(failed) or (frame["status"] == "pending").any():
            note = (
                f"Sobol' indices need every run of the design: {len(failed)} failed, "
                f"{int((frame['status'] == 'pending').sum())} not run"
            )
        else:
            for m in metric_names:
                Y = frame[m].to_numpy(dtype=float)
                if not np.all(np.isfinite(Y)) or np.var(Y) == 0:
                    continue
                sobol.append(
                    sobol_indices(
                        names,
                        Y,
                        bool(design.get("second_order", False)),
                        int(design.get("bootstrap", 1000)),
                        int(design.get("seed", 0)),
                        m,
                    )
                )
    failures = tuple(
        Failure(int(r["index"]), {n: float(r[n]) for n in names}, str(r["error"]))
        for _, r in failed.iterrows()
    )
    zero_limit_runs: Tuple[int, ...] = ()
    if "zero_torque_limit_samples" in ok.columns:
        hit = ok[ok["zero_torque_limit_samples"] > 0]
        zero_limit_runs = tuple(int(i) for i in hit["index"])
    return StudyAnalysis(
        canonical["name"],
        meta["study_id"],
        design,
        tuple(names),
        len(frame),
        int((frame["status"] != "pending").sum()),
        len(failed),
        feasibility,
        tuple(summaries),
        tuple(sobol),
        failures,
        note,
        zero_limit_runs,
    )
