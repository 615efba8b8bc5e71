"""Uncertainty studies at scale (docs/study-file.md, docs/uncertainty-studies.md).

A study file names the robot, path, controller and timing, the uncertain parameters with their
distributions, a design (Monte Carlo, Saltelli/Sobol', full-factorial grid), the constraints
and outputs. :func:`~cablerobot.study.execute.run` executes its runs on Dask (a local cluster of worker processes by
default), stores each finished run in SQLite (resumable) and returns the table;
:func:`~cablerobot.study.report.write_report` writes the statistics and figures.

>>> import cablerobot.study as study                                    # doctest: +SKIP
>>> frame = study.run("examples/study_fig7_payload.toml", db="fig7.db")  # doctest: +SKIP
>>> study.write_report("fig7.db", "fig7-report")                         # doctest: +SKIP
"""

from __future__ import annotations

from cablerobot.study.analysis import (
    Failure,
    MetricSummary,
    Probability,
    SobolIndices,
    StudyAnalysis,
    analyze,
    clopper_pearson,
    table,
)
from cablerobot.study.execute import StudyInterrupted, StudyStopped, run
from cablerobot.study.report import Report, write_report
from cablerobot.study.runs import RunOutput, RunRecord, closed_loop
from cablerobot.study.spec import Parameter, Study, StudyFileError, load_study, parse_study
from cablerobot.study.store import (
    SCHEMA_VERSION,
    StoreStatus,
    StudyDatabaseError,
    StudyInUseError,
    StudyMismatchError,
    read_status,
)

__all__ = [
    "Failure",
    "MetricSummary",
    "Parameter",
    "Probability",
    "Report",
    "RunOutput",
    "RunRecord",
    "SCHEMA_VERSION",
    "SobolIndices",
    "StoreStatus",
    "Study",
    "StudyAnalysis",
    "StudyFileError",
    "StudyDatabaseError",
    "StudyInUseError",
    "StudyInterrupted",
    "StudyMismatchError",
    "StudyStopped",
    "analyze",
    "clopper_pearson",
    "closed_loop",
    "load_study",
    "parse_study",
    "read_status",
    "run",
    "table",
    "write_report",
]
