"""``cablerobot workspace``: the wrench-feasible workspace and static capacity map of a slice."""

from __future__ import annotations

import argparse
import json
import os
from typing import Any, Dict, Tuple

import numpy as np

from cablerobot._outputs import check_output_directory, write_file
from cablerobot.cli._common import COMMAND_HELP, _jobs, _non_negative, _positive
from cablerobot.model import load_robot
from cablerobot.workspace import _body_index, _coordinate, default_ranges, plot_slice, slice_map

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


def _parse_assignment(text: str, what: str) -> Tuple[str, str]:
    if "=" not in text:
        raise ValueError(f"{what} must look like NAME=VALUE, got {text!r}")
    name, value = text.split("=", 1)
    name = name.strip()
    _coordinate(name)
    return name, value.strip()


def _float(text: str, item: str, option: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{option} {item!r}: expected a number, got {text.strip()!r}") from None


def run(args: argparse.Namespace) -> int:
    """``cablerobot workspace ROBOT --slice z=VALUE --out DIR``: writes map.npz, map.png and
    summary.json into DIR and prints a one-line summary."""
    check_output_directory(args.out, "cablerobot workspace --out")
    robot = load_robot(args.robot)
    core = robot.core
    names = list(core.body_names)
    b = int(core.payload_body) if args.body is None else _body_index(names, args.body)
    fixed: Dict[str, float] = {}
    given: Dict[str, str] = {}  # coordinate -> the option that named it first

    def once(name: str, item: str, option: str) -> None:
        # A coordinate is fixed or varied once: a second --range x=... would silently win.
        if name in given:
            raise ValueError(
                f"{option} {item!r}: coordinate {name} is already given by {given[name]!r}; "
                "give each coordinate once"
            )
        given[name] = f"{option} {item}"

    for item in args.slice or []:
        name, value = _parse_assignment(item, "--slice")
        once(name, item, "--slice")
        fixed[name] = _float(value, item, "--slice")
    ranges: Dict[str, Tuple[float, float]] = {}
    for item in args.range or []:
        name, value = _parse_assignment(item, "--range")
        if ":" not in value:
            raise ValueError(f"--range must look like NAME=LO:HI, got {item!r}")
        once(name, item, "--range")
        lo, hi = value.split(":", 1)
        ranges[name] = (_float(lo, item, "--range"), _float(hi, item, "--range"))
    free = [c for c in ("x", "y", "z") if c not in fixed and c not in ranges]
    while len(ranges) < 2 and free:
        ranges.update(default_ranges(robot, b, [free.pop(0)]))
    if len(ranges) != 2:
        raise ValueError(
            f"workspace: expected two varied coordinates, got {sorted(ranges)} "
            "(fix one of x, y, z with --slice, give the others with --range or let them default)"
        )
    os.makedirs(args.out, exist_ok=True)
    wmap = slice_map(
        robot,
        fixed,
        ranges,
        body=names[b],
        resolution=args.resolution,
        payload_range=(0.0, args.payload),
        method=args.method,
        capacity_max=args.capacity_max,
        threads=args.threads or 0,
    )
    wmap.save_npz(os.path.join(args.out, "map.npz"))
    plot_slice(wmap, os.path.join(args.out, "map.png"))
    feasible = wmap.grid("wrench_feasible")
    cap = wmap.grid("capacity")
    summary = {
        "robot": wmap.robot,
        "body": wmap.body,
        "axes": list(wmap.axes),
        "ranges": {
            a: [float(v[0]), float(v[-1])] for a, v in zip(wmap.axes, wmap.values, strict=True)
        },
        "fixed": wmap.fixed,
        "payload_range": list(wmap.payload_range),
        "poses": int(feasible.size),
        "wrench_feasible": int(feasible.sum()),
        "wrench_closure": int(wmap.grid("wrench_closure").sum()),
        "interference_free": int(wmap.grid("interference_free").sum()),
        "max_capacity_kg": float(np.nanmax(cap)) if np.any(np.isfinite(cap)) else None,
    }
    write_file(
        os.path.join(args.out, "summary.json"), json.dumps(summary, indent=2) + "\n", "workspace"
    )
    print(
        f"{wmap.robot}: {summary['wrench_feasible']} of {summary['poses']} poses wrench-feasible "
        f"(payload 0-{args.payload:g} kg), max static capacity "
        f"{summary['max_capacity_kg']:.4g} kg; wrote {args.out}/map.npz, map.png, summary.json"
        if summary["max_capacity_kg"] is not None
        else f"{wmap.robot}: no valid pose; wrote {args.out}"
    )
    return 0
