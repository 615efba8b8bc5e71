"""``cablerobot dlcc``: the dynamic load-carrying capacity on the paper's path."""

from __future__ import annotations

import argparse
import sys
from typing import Any, NoReturn, Optional, Tuple

from tqdm import tqdm

from cablerobot.cli._common import (
    COMMAND_HELP,
    UsageError,
    _non_negative,
    _positive,
    _print_json,
    _progress_enabled,
)
from cablerobot.cli._run_options import (
    _add_controller,
    _add_robot,
    _add_run_options,
    _path_dict,
    _simulation_options,
    _trajectory,
)
from cablerobot.dlcc import CONSTRAINTS, ConstraintSet, DLCCSettings, SearchStep, find_dlcc
from cablerobot.model import load_robot

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Adds ``dlcc`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "dlcc",
        help=COMMAND_HELP["dlcc"],
        description="Search the dynamic load-carrying capacity (DLCC): the largest "
        "payload whose closed-loop run meets every constraint.",
    )
    _add_robot(p)
    _add_controller(p)
    known = p.add_mutually_exclusive_group()
    known.add_argument(
        "--model-payload",
        type=_non_negative,
        default=None,
        help="payload the controller always assumes [kg] (default: it knows each run's payload)",
    )
    known.add_argument(
        "--unknown-payload",
        action="store_true",
        help="the controller assumes no payload (same as --model-payload 0)",
    )
    p.add_argument(
        "--constraints",
        type=_constraint_list,
        default=None,
        metavar="LIST",
        help="comma-separated subset of torque,accuracy,tension,interference (default: all)",
    )
    p.add_argument(
        "--max-error",
        type=_positive,
        default=None,
        help="accuracy bound e_w [m] (default: the robot's, 1 mm)",
    )
    p.add_argument(
        "--min-tension",
        type=_non_negative,
        default=None,
        help="tension bound T_min [N] (default: the robot's, 0)",
    )
    p.add_argument(
        "--min-distance",
        type=_non_negative,
        default=None,
        help="cable distance bound d_min [m] (default: the robot's, 2 mm)",
    )
    p.add_argument(
        "--tolerance", type=_positive, default=0.01, help="search tolerance [kg] (default 0.01)"
    )
    p.add_argument(
        "--max-payload",
        type=_positive,
        default=100.0,
        help="largest payload searched [kg] (default 100)",
    )
    p.add_argument(
        "--probe-payload",
        type=_positive,
        default=1.0,
        help="payload of the probe run [kg] (default 1)",
    )
    p.add_argument(
        "--full-runs", action="store_true", help="never stop a run at its first violation (slower)"
    )
    _add_run_options(p, "no progress bar")


def _constraint_list(text: str) -> Tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CONSTRAINTS]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated list of {', '.join(CONSTRAINTS)}, got {text!r}"
        )
    return names


class _SearchBar:
    """tqdm progress of one DLCC search (one tick per closed-loop run)."""

    def __init__(self, enabled: bool, desc: str) -> None:
        self.bar: Optional[tqdm[NoReturn]] = None
        if enabled:
            self.bar = tqdm(desc=desc, unit="run", file=sys.stderr, leave=False)
        self.lo: float = 0.0
        self.hi: Optional[float] = None

    def __call__(self, step: SearchStep) -> None:
        if step.feasible:
            self.lo = max(self.lo, step.payload)
        elif self.hi is None or step.payload < self.hi:
            self.hi = step.payload
        if self.bar is not None:
            hi = "?" if self.hi is None else f"{self.hi:.3f}"
            self.bar.set_postfix_str(
                f"{step.phase} {step.payload:.3f} kg "
                f"{'ok' if step.feasible else step.first_violation}; "
                f"bracket [{self.lo:.3f}, {hi}] kg"
            )
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot dlcc`` on the parsed `args`; returns the exit code."""
    names = args.constraints or CONSTRAINTS
    model_payload = 0.0 if args.unknown_payload else args.model_payload
    try:
        settings = DLCCSettings(
            constraints=ConstraintSet(
                **{n: (n in names) for n in CONSTRAINTS},
                max_tracking_error=args.max_error,
                min_tension=args.min_tension,
                min_cable_distance=args.min_distance,
            ),
            model_payload=model_payload,
            tolerance=args.tolerance,
            max_payload=args.max_payload,
            probe_payload=args.probe_payload,
            stop_on_violation=not args.full_runs,
            simulation=_simulation_options(args),
        )
    except ValueError as error:
        # The settings' own checks (one definition), reported with the options' names.
        text = str(error).replace("DLCCSettings fails: ", "")
        for name in ("probe_payload", "max_payload", "tolerance"):
            text = text.replace(name, "--" + name.replace("_", "-"))
        raise UsageError(text) from None
    robot = load_robot(args.robot)
    trajectory = _trajectory(args)
    bar = _SearchBar(_progress_enabled(args), f"DLCC {robot.name}")
    try:
        result = find_dlcc(robot, trajectory, args.controller, settings, progress=bar)
    finally:
        bar.close()
    if args.json:
        out = {"robot": robot.name, "controller": args.controller, "path": _path_dict(args)}
        out.update(result.to_dict())
        _print_json(out)
    else:
        print(
            f"{robot.name}, {args.controller}, "
            + (
                "controller knows the payload"
                if model_payload is None
                else f"controller assumes {model_payload:g} kg"
            )
            + f", constraints: {', '.join(result.constraints)}"
        )
        print(result.describe())
    return 0
