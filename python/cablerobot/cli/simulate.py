"""``cablerobot simulate``: one closed-loop run on the paper's path and its summary."""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from cablerobot._outputs import check_output_path, jsonable
from cablerobot.cli._common import COMMAND_HELP, UsageError, _non_negative, _print_json
from cablerobot.cli._run_options import (
    _add_controller,
    _add_plant,
    _add_robot,
    _add_run_options,
    _path_dict,
    _plant_kwargs,
    _simulation_options,
    _trajectory,
)
from cablerobot.dlcc import ConstraintSet, check_constraints
from cablerobot.model import load_robot
from cablerobot.simulation import simulate

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``simulate`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "simulate",
        help=COMMAND_HELP["simulate"],
        description="Simulate one closed-loop run and print its summary.",
    )
    _add_robot(p)
    _add_controller(p)
    p.add_argument("--payload", type=_non_negative, default=0.0, help="payload carried [kg]")
    p.add_argument(
        "--model-payload",
        type=_non_negative,
        default=None,
        help="payload the controller assumes [kg] (default: the true payload)",
    )
    p.add_argument(
        "--stop-on-violation", action="store_true", help="stop at the first sample breaking a limit"
    )
    p.add_argument("--out", default=None, metavar="FILE", help="save the run (.npz or .csv)")
    _add_run_options(p, "no progress output")
    _add_plant(p)


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot simulate`` on the parsed `args`; returns the exit code."""
    if args.out is not None and os.path.splitext(args.out)[1].lower() not in (".npz", ".csv"):
        raise UsageError(f"--out must end in .npz or .csv, got {args.out!r}")
    if args.out is not None:
        check_output_path(args.out, "cablerobot simulate --out")
    robot = load_robot(args.robot)
    trajectory = _trajectory(args)
    kwargs = _simulation_options(args).kwargs()
    start = time.perf_counter()
    result = simulate(
        robot,
        trajectory,
        controller=args.controller,
        payload=args.payload,
        model_payload=args.model_payload,
        stop_on_violation=args.stop_on_violation,
        **kwargs,
        **_plant_kwargs(args),
    )
    wall = time.perf_counter() - start
    checks = check_constraints(result, robot, ConstraintSet())
    if args.out is not None:
        if args.out.lower().endswith(".npz"):
            result.save_npz(args.out)
        else:
            result.save_csv(args.out)
    out = {
        "robot": robot.name,
        "controller": args.controller,
        "payload_kg": args.payload,
        "model_payload_kg": args.payload if args.model_payload is None else args.model_payload,
        "path": _path_dict(args),
        "end_time_s": float(result.t[-1]),
        "stopped_early": bool(result.stopped_early),
        "timing": result.settings["timing"],
        "gain_hold": result.settings["gain_hold_used"],
        "gain_updates": int(result.gain_update_time_us.count),
        "summary": jsonable(result.summary),
        "torque_clipping": jsonable(result.torque_clipping_summary),
        "constraints": {k: c.to_dict() for k, c in checks.items()},
        "feasible": all(c.satisfied for c in checks.values()),
        "wall_time_s": wall,
    }
    if args.out is not None:
        out["saved"] = args.out
    if args.json:
        _print_json(out)
    else:
        print(
            f"{robot.name}, {args.controller}, payload {args.payload:g} kg "
            f"(controller assumes {out['model_payload_kg']:g} kg): simulated "
            f"{out['end_time_s']:.3f} s in {wall:.2f} s wall"
            + (" (stopped at a violation)" if result.stopped_early else "")
        )
        for c in checks.values():
            print(("  ok        " if c.satisfied else "  VIOLATED  ") + c.describe())
        clip = result.torque_clipping_summary
        if args.saturate_motors:
            where = ""
            if clip.max.index >= 0:
                where = f" ({robot.cable_names[clip.max.index]}, t = {clip.max.time:.3f} s)"
            print(
                f"  saturated {clip.clipped_samples} samples, clipping at most "
                f"{clip.max.value:.4g} N m{where}"
            )
        if args.out is not None:
            print(f"saved {args.out}")
    return 0
