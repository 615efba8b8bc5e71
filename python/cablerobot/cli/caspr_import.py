"""``cablerobot import caspr``: another tool's robot model converted to a robot file."""

from __future__ import annotations

import argparse
from typing import Any

from cablerobot import caspr
from cablerobot.cli._common import COMMAND_HELP

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``import`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "import",
        help=COMMAND_HELP["import"],
        description="Convert a CASPR model (bodies and cables XML files) to a robot file.",
    )
    p.add_argument("format", choices=("caspr",), help="the model format (caspr)")
    p.add_argument("bodies", metavar="BODIES.xml")
    p.add_argument("cables", metavar="CABLES.xml")
    p.add_argument("--cable-set", default=None, help="cable set id (default: the file's default)")
    p.add_argument("--out", required=True, metavar="ROBOT.toml", help="robot file to write")


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot import caspr`` on the parsed `args`; returns the exit code."""
    caspr.import_caspr(args.bodies, args.cables, out=args.out, cable_set=args.cable_set)
    print(f"wrote {args.out}")
    return 0
