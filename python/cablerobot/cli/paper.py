"""``cablerobot paper``: every study of the paper, its figures and results table."""

from __future__ import annotations

import argparse
import os
from typing import Any

from cablerobot._outputs import check_output_directory
from cablerobot.cli._common import COMMAND_HELP, UsageError, _jobs, _positive, _progress_enabled
from cablerobot.paper import studies
from cablerobot.paper.jobs import PaperSettings

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``paper`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "paper",
        help=COMMAND_HELP["paper"],
        description="Run the paper's studies (Figs. 7-14): write every figure as PNG "
        "and a results table (Markdown and JSON) next to the paper's "
        "numbers.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--jobs",
        type=_jobs,
        default=None,
        help="concurrent runs (threads; default: number of CPUs, at most 2)",
    )
    p.add_argument(
        "--only",
        default=None,
        metavar="STUDIES",
        help="comma-separated subset of the studies (see docs/studies.md; default: the "
        "paper's figures; 'controllers' runs the controller comparison, "
        "docs/controller-comparison.md)",
    )
    p.add_argument(
        "--tolerance",
        type=_positive,
        default=0.01,
        help="tolerance of the DLCC searches [kg] (default 0.01)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot paper`` on the parsed `args`; returns the exit code."""
    only = None
    if args.only:
        only = tuple(s.strip() for s in args.only.split(",") if s.strip())
        unknown = [s for s in only if s not in studies.STUDIES]
        if unknown or not only:
            raise UsageError(
                f"--only: unknown study {unknown[0] if unknown else args.only!r}, "
                f"expected some of {', '.join(studies.STUDIES)}"
            )
    jobs = args.jobs or max(1, min(2, os.cpu_count() or 1))
    check_output_directory(args.out, "cablerobot paper --out")
    settings = PaperSettings(tolerance=args.tolerance)
    report = studies.run_paper(
        args.out, settings, only=only, jobs=jobs, progress=_progress_enabled(args)
    )
    print(f"wrote {len(report.files)} files to {args.out} in {report.wall_time:.0f} s:")
    for f in report.files:
        print(f"  {f}")
    return 0
