"""``cablerobot check ROBOT``: a robot file's validity and static feasibility at home."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from cablerobot.cli._common import COMMAND_HELP, _non_negative, _print_json
from cablerobot.model import Robot, load_robot
from cablerobot.paper.studies import static_capacity_at

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``check`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "check",
        help=COMMAND_HELP["check"],
        description="Validate a robot file (or built-in name) and print its static "
        "tensions at home, whether they are positive, and the wrench "
        "matrix's condition number.",
    )
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name or robot file (.toml)")
    p.add_argument("--payload", type=_non_negative, default=0.0, help="payload [kg] (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot check`` on the parsed `args`; returns the exit code."""
    robot = load_robot(args.robot)
    home = np.asarray(robot.home, dtype=float)
    try:
        tensions = np.asarray(robot.static_tensions(home, payload=args.payload), dtype=float)
    except RuntimeError as exc:
        # A robot the loader accepts whose statics have no solution at home (too few cables,
        # a singular cable Jacobian): a finding of the check, not a failure of it.
        return _report_infeasible(args, robot, " ".join(str(exc).split()))
    radius = np.array([m["drum_radius"] for m in robot.motors])
    at_rest = np.zeros(robot.num_coordinates)
    stall = np.asarray(robot.torque_limits(np.zeros(robot.num_cables)), dtype=float)
    torques = radius * tensions
    t_min = float(robot.limits["min_tension"])
    cond = float(robot.wrench_condition_number(home))
    positive = tensions > t_min
    within = np.abs(torques) <= stall
    feasible = bool(positive.all() and within.all())
    capacity, capacity_limit = static_capacity_at(robot, home, at_rest, t_min)
    if math.isnan(capacity):
        capacity = 0.0
    names = list(robot.cable_names)
    out = {
        "robot": robot.name,
        "source": robot.source,
        "valid": True,
        "bodies": list(robot.body_names),
        "num_coordinates": int(robot.num_coordinates),
        "num_cables": int(robot.num_cables),
        "payload_kg": args.payload,
        "home": home.tolist(),
        "limits": dict(robot.limits),
        "static_tensions": dict(zip(names, tensions.tolist(), strict=True)),
        "tensions_positive": dict(zip(names, positive.tolist(), strict=True)),
        "min_static_tension": float(tensions.min()),
        "static_torques": dict(zip(names, torques.tolist(), strict=True)),
        "torques_within_stall": dict(zip(names, within.tolist(), strict=True)),
        "condition_number": cond,
        "statically_feasible": feasible,
        "static_capacity_kg": capacity,
        "static_capacity_limit": capacity_limit,
    }
    if args.json:
        _print_json(out)
    else:
        print(
            f"robot {robot.name!r} ({robot.source}): valid; {len(robot.body_names)} moving "
            f"bodies ({', '.join(robot.body_names)}), {robot.num_coordinates} coordinates, "
            f"{robot.num_cables} cables"
        )
        print(
            f"static tensions and torques at home, payload {args.payload:g} kg "
            f"(T_min = {t_min:g} N):"
        )
        for name, value, tau, ok, ok_tau, ts in zip(
            names, tensions, torques, positive, within, stall, strict=True
        ):
            flag = (
                "ok"
                if ok and ok_tau
                else ("TENSION NOT ABOVE T_min" if not ok else "ABOVE STALL TORQUE")
            )
            print(f"  {name:>8s} {value:10.4f} N  {tau:8.4f} N m (stall {ts:g})  {flag}")
        print(f"wrench matrix condition number at home: {cond:.4g}")
        print(f"static capacity at home: {capacity:.4g} kg (limited by the {capacity_limit})")
        print("statically feasible at home" if feasible else "NOT statically feasible at home")
    return 0 if feasible else 1


def _report_infeasible(args: argparse.Namespace, robot: "Robot", reason: str) -> int:
    out = {
        "robot": robot.name,
        "source": robot.source,
        "valid": True,
        "bodies": list(robot.body_names),
        "num_coordinates": int(robot.num_coordinates),
        "num_cables": int(robot.num_cables),
        "payload_kg": args.payload,
        "statically_feasible": False,
        "reason": reason,
    }
    if args.json:
        _print_json(out)
    else:
        print(
            f"robot {robot.name!r} ({robot.source}): valid; {len(robot.body_names)} moving "
            f"bodies, {robot.num_coordinates} coordinates, {robot.num_cables} cables"
        )
        print(f"NOT statically feasible at home: {reason}")
    return 1
