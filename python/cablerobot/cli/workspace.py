"""``cablerobot workspace``: the wrench-feasible workspace and static capacity map of a slice."""

from __future__ import annotations

import argparse
from typing import Any

from cablerobot import workspace
from cablerobot.cli._common import COMMAND_HELP, _jobs, _non_negative, _positive

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``workspace`` to the top-level subparsers `sub`."""
    # docs/workspace.md
    p = sub.add_parser(
        "workspace",
        help=COMMAND_HELP["workspace"],
        description="Classify a 2-D slice of poses of one body (wrench-feasible for gravity "
        "with a payload range, wrench-closure, interference-free) and map the static payload "
        "capacity; writes map.npz, map.png and summary.json into DIR.",
    )
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name or robot file (.toml)")
    p.add_argument(
        "--slice", action="append", metavar="COORD=VALUE", help="fix a coordinate (repeatable)"
    )
    p.add_argument(
        "--range", action="append", metavar="COORD=LO:HI", help="vary a coordinate over [LO, HI]"
    )
    p.add_argument("--body", default=None, help="the body analysed (default: the payload body)")
    p.add_argument("--resolution", type=_jobs, default=41, help="points per axis (default 41)")
    p.add_argument(
        "--payload", type=_non_negative, default=0.0, help="payload range 0..KG to hold [kg]"
    )
    p.add_argument(
        "--capacity-max", type=_positive, default=1000.0, help="capacity search limit [kg]"
    )
    p.add_argument(
        "--method",
        choices=("qp", "closed_form", "nearest"),
        default=None,
        help="tension distribution (default: the robot's)",
    )
    p.add_argument("--threads", type=_jobs, default=None, help="threads (default: all CPUs)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot workspace`` on the parsed `args`; returns the exit code."""
    return workspace.run_cli(args)
