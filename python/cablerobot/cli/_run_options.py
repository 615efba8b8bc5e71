"""The run option groups of the commands that run closed loops (``simulate``, ``dlcc``): the
robot, the controller, the path, the timing and the plant options, and the run options,
trajectory and path description they build (one unit, moved from cli.py as a whole)."""

from __future__ import annotations

import argparse
from typing import Any, Dict

from cablerobot.cli._common import _finite, _non_negative, _positive
from cablerobot.cli._run_settings import add_timing_group, timing_values
from cablerobot.controllers import CONTROLLER_NAMES as CONTROLLERS
from cablerobot.dlcc import RunOptions
from cablerobot.optimize.search import read_middle_csv
from cablerobot.trajectories import PAPER_PATH_DEFAULTS, PaperPath, paper_path


def _controller(text: str) -> str:
    name = text.strip().lower().replace("-", "_")
    if name not in CONTROLLERS:
        raise argparse.ArgumentTypeError(
            f"unknown controller {text!r}, expected one of {', '.join(CONTROLLERS)}"
        )
    return name


def _add_robot(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        default="dual_stage",
        metavar="ROBOT",
        help="built-in robot name or robot file (.toml) (default: dual_stage)",
    )


def _path_default(name: str) -> Any:  # PAPER_PATH_DEFAULTS: values of several types
    return PAPER_PATH_DEFAULTS[name]


def _add_path(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "path (the paper's section 7 circle; defaults: B fixed 0.20 m below A)"
    )
    g.add_argument(
        "--rotation",
        action="store_true",
        help="add psi_C = 0.03 sin(pi t / 2) (the paper's Eqs. 29-30)",
    )
    g.add_argument(
        "--middle",
        choices=("fixed", "follow"),
        default=_path_default("middle"),
        help="middle platform B fixed, or following C's x,y (dual-stage only)",
    )
    g.add_argument(
        "--middle-offset",
        nargs=3,
        type=_finite,
        metavar=("X", "Y", "Z"),
        default=_path_default("middle_offset"),
        help="B's position / offset [m] (default %s)"
        % " ".join(f"{v:g}" for v in _path_default("middle_offset")),
    )
    g.add_argument(
        "--middle-scale",
        type=_finite,
        default=_path_default("middle_scale"),
        help="with --middle follow: B's x,y = scale * C's x,y + offset (default %(default)g)",
    )
    g.add_argument(
        "--middle-file",
        default=None,
        metavar="CSV",
        help="B's path from a CSV file (rows t, x, y, z, psi, theta, phi; e.g. the "
        "middle_path.csv of cablerobot optimize middle-path); replaces --middle",
    )
    g.add_argument(
        "--path-duration",
        type=_positive,
        default=_path_default("duration"),
        help="duration of the path [s] (default %(default)g; longer = slower)",
    )


def _add_controller(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller",
        type=_controller,
        default="sdre",
        help=f"{', '.join(CONTROLLERS)} (default: sdre)",
    )


def _add_run_options(p: argparse.ArgumentParser, quiet_help: str) -> None:
    """The path, the timing and the output flags of a command that runs closed loops."""
    _add_path(p)
    _add_timing(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help=quiet_help)


def _add_timing(p: argparse.ArgumentParser) -> None:
    # The flags of the C++ field list of the run settings (cli/_run_settings.py).
    add_timing_group(p, {"positive": _positive, "nonnegative": _non_negative, "none": _finite})


def _add_plant(p: argparse.ArgumentParser) -> None:
    """The plant options of :func:`cablerobot.simulate` (docs/simulation.md), all off."""
    g = p.add_argument_group("plant")
    g.add_argument(
        "--saturate-motors",
        action="store_true",
        help="clip the torques to the torque-speed envelope (the clipping is reported)",
    )
    g.add_argument(
        "--noise-position",
        type=_non_negative,
        default=0.0,
        help="std of the noise on the coordinates the controller sees [m, rad]",
    )
    g.add_argument(
        "--noise-velocity",
        type=_non_negative,
        default=0.0,
        help="std of the noise on the velocities the controller sees [m/s, rad/s]",
    )
    g.add_argument("--noise-seed", type=int, default=0, help="seed of the noise (default 0)")
    g.add_argument(
        "--measurement-delay",
        type=_non_negative,
        default=0.0,
        help="age of the state the controller sees [s] (sampled timing; whole periods)",
    )
    g.add_argument(
        "--computation-delay",
        action="store_true",
        help="sampled timing: apply each torque one control sample late",
    )


def _plant_kwargs(args: argparse.Namespace) -> Dict[str, Any]:
    return {
        "saturate_motors": bool(args.saturate_motors),
        "measurement_noise_position": args.noise_position,
        "measurement_noise_velocity": args.noise_velocity,
        "noise_seed": args.noise_seed,
        "measurement_delay": args.measurement_delay,
        "computation_delay": bool(args.computation_delay),
    }


def _trajectory(args: argparse.Namespace) -> PaperPath:
    if getattr(args, "middle_file", None):
        return paper_path(
            rotation=args.rotation,
            middle=read_middle_csv(args.middle_file),
            duration=args.path_duration,
        )
    return paper_path(
        rotation=args.rotation,
        middle=args.middle,
        middle_offset=tuple(args.middle_offset),
        middle_scale=args.middle_scale,
        duration=args.path_duration,
    )


def _simulation_options(args: argparse.Namespace) -> RunOptions:
    return RunOptions(**timing_values(args))


def _path_dict(args: argparse.Namespace) -> Dict[str, Any]:
    return {
        "name": "paper_path",
        "rotation": args.rotation,
        "middle": args.middle if not getattr(args, "middle_file", None) else args.middle_file,
        "middle_offset": list(args.middle_offset),
        "middle_scale": args.middle_scale,
        "duration": args.path_duration,
    }
