"""``cablerobot pulley-errors``: the point model's cable-length error against pulley variants."""

from __future__ import annotations

import argparse
from typing import Any

from cablerobot.cli._common import COMMAND_HELP, update_marked_block
from cablerobot.pulleys import length_error_table

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``pulley-errors`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "pulley-errors",
        help=COMMAND_HELP["pulley-errors"],
        description="Print the point model's cable-length error against the pulley variants of "
        "the built-in robots (cablerobot.pulleys: dual_stage and cogiro with 10 and 25 mm "
        "pulleys) along the paper's path, raw and after a constant offset per cable, as a "
        "Markdown table (docs/pulleys.md).",
    )
    p.add_argument(
        "--update",
        metavar="FILE",
        default=None,
        help="also write the table into FILE between its pulley-errors markers",
    )


_PULLEY_TABLE_BEGIN = (
    "<!-- pulley-errors: begin (written by `cablerobot pulley-errors --update`) -->"
)
_PULLEY_TABLE_END = "<!-- pulley-errors: end -->"


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot pulley-errors`` on the parsed `args`; returns the exit code."""
    table = length_error_table()
    print(table, end="")
    if args.update:
        update_marked_block(
            args.update, _PULLEY_TABLE_BEGIN, _PULLEY_TABLE_END, table, "pulley-errors"
        )
    return 0
