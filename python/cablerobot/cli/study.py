"""``cablerobot study run|status|report``: uncertainty studies (docs/uncertainty-studies.md)."""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

from cablerobot import study
from cablerobot.cli._common import COMMAND_HELP


def register(sub: Any) -> None:
    """Adds the ``study`` command and its subcommands to the top-level subparsers."""
    p = sub.add_parser(
        "study",
        help=COMMAND_HELP["study"],
        description="Uncertainty studies from a study file (docs/study-file.md): run them on "
        "a local Dask cluster or an existing one, storing every run in SQLite; show the "
        "progress of a database; write the statistics and figures.",
    )
    actions = p.add_subparsers(dest="study_command", metavar="ACTION")
    actions.required = True
    r = actions.add_parser("run", help="run a study (or the runs its database does not hold)")
    r.add_argument("file", metavar="FILE", help="study file (.toml)")
    r.add_argument("--db", required=True, metavar="PATH", help="results database (SQLite)")
    r.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: one per core)",
    )
    r.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="tcp://HOST:PORT of a running Dask scheduler",
    )
    r.add_argument(
        "--batch-size",
        type=int,
        default=None,
        metavar="K",
        help="runs per Dask task (default: adaptive)",
    )
    r.add_argument(
        "--connect-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="seconds to reach --scheduler, its handshake included (default 30)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    s = actions.add_parser("status", help="progress of a study database")
    s.add_argument("db", metavar="PATH", help="results database")
    o = actions.add_parser("report", help="statistics and figures of a study database")
    o.add_argument("db", metavar="PATH", help="results database")
    o.add_argument("--out", required=True, metavar="DIR", help="output folder")


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot study ...``; errors propagate to cablerobot.cli.main's handlers."""
    if args.study_command == "status":
        print(study.read_status(args.db).describe())
        return 0
    if args.study_command == "report":
        report = study.write_report(args.db, args.out)
        print(report.markdown.split("\n## ")[0].strip())
        print(f"\nwrote {len(report.files)} files to {args.out}")
        return 0
    # Dask's own log lines (a lost connection is reported once, by the exception) stay quiet.

    import distributed  # noqa: F401  (it configures its loggers when imported)

    for name in ("distributed", "distributed.client", "distributed.comm", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    try:
        frame = study.run(
            args.file,
            args.db,
            scheduler=args.scheduler,
            workers=args.workers,
            quiet=args.quiet,
            batch_size=args.batch_size,
            connect_timeout=args.connect_timeout,
        )
    except study.StudyInterrupted as stop:
        print(f"cablerobot study run: {stop}", file=sys.stderr)
        return 130
    done = int((frame["status"] != "pending").sum())
    failed = int((frame["status"] == "failed").sum())
    print(f"{done} of {len(frame)} runs stored in {args.db} ({failed} failed)")
    if "feasible" in frame and done > failed:
        ok = frame[frame["status"] == "ok"]
        print(
            f"constraints held in {int((ok['feasible'] == 1).sum())} of {len(ok)} successful runs"
        )
    return 0
