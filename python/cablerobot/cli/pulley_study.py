"""``cablerobot pulley-study``: the point model against pulley plants (docs/pulleys.md)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import cablerobot.pulleys as pulleys
from cablerobot.cli._common import COMMAND_HELP, update_marked_block

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``pulley-study`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "pulley-study",
        help=COMMAND_HELP["pulley-study"],
        description="For the dual stage (pulleys at the winches, and on C where cables 7-12 "
        "turn) and cogiro with 10 and 25 mm pulleys: the point model's length error along the "
        "paper's path, the DLCC of the point and the pulley robot, and the largest position "
        "error of the SDRE on the pulley plant with the pulley model, with the point model, "
        "and with the point model and integral action, as a Markdown table. Takes minutes "
        "(18 DLCC searches).",
    )
    p.add_argument(
        "--update",
        metavar="FILE",
        default=None,
        help="also write the table into FILE between its pulley-study markers",
    )


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot pulley-study`` on the parsed `args`; returns the exit code."""

    def progress(row: pulleys.StudyRow) -> None:
        where = "on bodies" if row.on_bodies else "at winches"
        print(f"  {row.robot}, {where}, {1e3 * row.radius:g} mm: done", file=sys.stderr)

    table = pulleys.pulley_study_table(pulleys.pulley_study(progress=progress))
    print(table, end="")
    if args.update:
        update_marked_block(
            args.update, pulleys.STUDY_BEGIN, pulleys.STUDY_END, table, "pulley-study"
        )
    return 0
