"""``cablerobot sag``: per cable at a pose, whether the cables' weight matters (docs/sag.md)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from cablerobot import sag, viz
from cablerobot.cli._common import COMMAND_HELP, _non_negative, _positive, add_pose_payload
from cablerobot.model import load_robot

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``sag`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "sag",
        help=COMMAND_HELP["sag"],
        description="The catenaries of the cables with weight (mu in the robot file, or --mu "
        "for every cable) under the static tensions at a pose: each cable's sag over its "
        "chord, the angles of its tangents to the chord and its static tension against the "
        "straight cables (docs/sag.md).",
    )
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name or robot file (.toml)")
    add_pose_payload(p)
    p.add_argument(
        "--mu",
        type=_non_negative,
        default=None,
        metavar="KG_PER_M",
        help="mass per length of every cable (a robot file without mu)",
    )
    p.add_argument(
        "--ea",
        type=_positive,
        default=None,
        metavar="N",
        help="EA of every cable with --mu (a robot file without ea; default rigid)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot sag`` on the parsed `args`; returns the exit code (0)."""
    robot = load_robot(args.robot)
    if args.mu is not None:
        robot = sag.with_cable_weight(robot, args.mu, args.ea)
    elif args.ea is not None:
        raise ValueError("sag fails: --ea is given with --mu only")
    X = viz.parse_pose(robot, args.pose)
    report = sag.report(robot, X, args.payload)
    rows = sag.rows(robot, report)
    status = report.status.describe(list(robot.cable_names))
    if args.json:
        print(
            json.dumps(
                {
                    "robot": robot.name,
                    "payload_kg": args.payload,
                    "pose": [float(v) for v in X],
                    "status": status,
                    "iterations": int(report.iterations),
                    "cables": rows,
                },
                indent=2,
            )
        )
        return 0
    weighted = "cables with weight" if sag.has_cable_weight(robot) else "no cable has weight"
    print(
        f"{robot.name}: {weighted}, payload {args.payload:g} kg, statics {status} "
        f"({int(report.iterations)} iterations)"
    )
    print(
        f"{'cable':>8} {'chord m':>8} {'T winch N':>10} {'T body N':>10} {'dT/T %':>8} "
        f"{'sag mm':>8} {'sag/c %':>8} {'body deg':>9} {'ground deg':>10}"
    )
    for r in rows:
        print(
            f"{r['cable']:>8} {r['chord_m']:>8.3f} {r['tension_n']:>10.2f} "
            f"{r['end_tension_n']:>10.2f} {100 * r['tension_change']:>8.3f} "
            f"{1000 * r['sag_m']:>8.1f} {100 * r['sag_ratio']:>8.3f} "
            f"{r['end_angle_deg']:>9.3f} {r['start_angle_deg']:>10.3f}"
        )
    return 0
