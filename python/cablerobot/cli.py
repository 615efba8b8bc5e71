"""The ``cablerobot`` command line::

    cablerobot check ROBOT [--payload KG] [--json]
    cablerobot simulate [--robot R] [--controller C] [--payload KG] [--model-payload KG]
                        [path and timing options] [--out FILE.npz|FILE.csv] [--json]
    cablerobot dlcc [--robot R] [--controller C] [--unknown-payload | --model-payload KG]
                    [--constraints LIST] [--max-error M] [--tolerance KG] ... [--json] [--quiet]
    cablerobot paper --out DIR [--jobs N] [--only STUDY,...] [--quiet]
    cablerobot workspace ROBOT --slice z=VALUE [--range x=LO:HI ...] --out DIR
    cablerobot import caspr BODIES.xml CABLES.xml --out ROBOT.toml
    cablerobot show ROBOT [--pose BODY=x,y,z[,psi,theta,phi]] [--payload KG] --out FILE.png|FILE.html
    cablerobot animate RUN.npz|RUN.csv [--robot R] --out FILE.mp4|FILE.gif|FILE.html [--fps F]
    cablerobot calibrate ROBOT DATA.csv --params FILE --out calibrated.toml (and plan, simulate)
    cablerobot modes ROBOT [--pose BODY=x,y,z[,psi,theta,phi]] [--payload KG] [--ea N] [--out FIG]

Without options ``simulate`` and ``dlcc`` use the paper's section 7 path (C on the 5 cm
circle at z = -0.45 m, 20 s) with the middle platform B fixed 0.20 m below A, and SDRE.
Exit codes: 0 success; 1 a run failed or (``check``) the robot is not statically feasible at
home; 2 bad arguments or a bad robot file (one line on stderr).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Dict, NoReturn, Optional, Sequence, Tuple

import numpy as np

if TYPE_CHECKING:  # the package is imported late: `cablerobot --help` stays fast
    from tqdm import tqdm

    from cablerobot.dlcc import RunOptions, SearchStep
    from cablerobot.model import Robot
    from cablerobot.trajectories import PaperPath

__all__ = ["main", "build_parser"]

CONTROLLERS = ("sdre", "lqr", "open_loop", "computed_torque")


class UsageError(Exception):
    """Bad command-line input found after parsing (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(text: str, accept: Callable[[float], bool], expected: str) -> float:
    """The float in ``text`` if ``accept(value)``, else an argparse error naming ``expected``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and accept(value)):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number(text, lambda v: v > 0, "a finite number > 0")


def _non_negative(text: str) -> float:
    return _number(text, lambda v: v >= 0, "a finite number >= 0")


def _finite(text: str) -> float:
    return _number(text, lambda v: True, "a finite number")


def _controller(text: str) -> str:
    name = text.strip().lower().replace("-", "_")
    if name not in CONTROLLERS:
        raise argparse.ArgumentTypeError(
            f"unknown controller {text!r}, expected one of {', '.join(CONTROLLERS)}"
        )
    return name


def _constraint_list(text: str) -> Tuple[str, ...]:
    from cablerobot.dlcc import CONSTRAINTS

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CONSTRAINTS]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated list of {', '.join(CONSTRAINTS)}, got {text!r}"
        )
    return names


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


# --------------------------------------------------------------------------------------
# Parser
# --------------------------------------------------------------------------------------
def _add_robot(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        default="dual_stage",
        metavar="ROBOT",
        help="built-in robot name or robot file (.toml) (default: dual_stage)",
    )


def _path_default(name: str) -> Any:  # PAPER_PATH_DEFAULTS: values of several types
    from cablerobot.trajectories import PAPER_PATH_DEFAULTS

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
    g = p.add_argument_group("simulation")
    g.add_argument(
        "--duration",
        type=_positive,
        default=None,
        help="simulated time [s] (default: the path's duration)",
    )
    g.add_argument(
        "--timing",
        choices=("continuous", "exact", "sampled"),
        default=None,
        help="controller timing (default: continuous)",
    )
    g.add_argument("--gain-rate", type=_positive, default=None, help="SDRE gain updates [Hz]")
    g.add_argument(
        "--control-rate",
        type=_positive,
        default=None,
        help="control rate of the sampled timing [Hz]",
    )
    g.add_argument(
        "--gain-hold",
        choices=("first_order", "zero_order"),
        default=None,
        help="the SDRE gain between updates, continuous timing (default: first_order; "
        "docs/simulation.md 'Gain hold')",
    )
    g.add_argument(
        "--max-gain-interval",
        type=_positive,
        default=None,
        help="first-order hold: the longest time between gain updates [s] (default 0.02)",
    )
    g.add_argument(
        "--gain-tolerance",
        type=_non_negative,
        default=None,
        help="skip a CARE solve when the old solution's gain is within this relative error "
        "(default 0: every update solves)",
    )
    g.add_argument("--output-dt", type=_positive, default=None, help="output sample period [s]")
    g.add_argument("--rtol", type=_positive, default=None, help="CVODE relative tolerance")
    g.add_argument("--atol", type=_positive, default=None, help="CVODE absolute tolerance")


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


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``cablerobot`` (exposed for docs and tests)."""
    from cablerobot import __version__

    parser = _Parser(
        prog="cablerobot",
        description="Model, control and rate multi-stage cable-driven parallel robots.",
    )
    parser.add_argument("--version", action="version", version=f"cablerobot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser(
        "check",
        help="validate a robot file; static feasibility at home",
        description="Validate a robot file (or built-in name) and print its static "
        "tensions at home, whether they are positive, and the wrench "
        "matrix's condition number.",
    )
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name or robot file (.toml)")
    p.add_argument("--payload", type=_non_negative, default=0.0, help="payload [kg] (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")

    p = sub.add_parser(
        "pulley-errors",
        help="the point model's length error against pulley variants",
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

    p = sub.add_parser(
        "simulate",
        help="one closed-loop run on the paper's path",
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

    p = sub.add_parser(
        "dlcc",
        help="dynamic load-carrying capacity on the paper's path",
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

    p = sub.add_parser(
        "paper",
        help="every study of the paper: figures and results table",
        description="Run the paper's studies (Figs. 7-14): write every figure as PNG "
        "and a results table (Markdown and JSON) next to the paper's "
        "numbers.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--jobs",
        type=_jobs,
        default=None,
        help="concurrent runs (threads; default: number of CPUs, at most 2)",
    )
    p.add_argument(
        "--only",
        default=None,
        metavar="STUDIES",
        help="comma-separated subset of the studies (see docs/studies.md; default: the "
        "paper's figures; 'controllers' runs the controller comparison, "
        "docs/controller-comparison.md)",
    )
    p.add_argument(
        "--tolerance",
        type=_positive,
        default=0.01,
        help="tolerance of the DLCC searches [kg] (default 0.01)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    # Workspace maps and CASPR import (docs/workspace.md, docs/caspr-import.md).
    p = sub.add_parser(
        "workspace",
        help="wrench-feasible workspace and static capacity map of a 2-D slice",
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

    p = sub.add_parser(
        "import",
        help="convert another tool's robot model to a robot file",
        description="Convert a CASPR model (bodies and cables XML files) to a robot file.",
    )
    p.add_argument("format", choices=("caspr",), help="the model format (caspr)")
    p.add_argument("bodies", metavar="BODIES.xml")
    p.add_argument("cables", metavar="CABLES.xml")
    p.add_argument("--cable-set", default=None, help="cable set id (default: the file's default)")
    p.add_argument("--out", required=True, metavar="ROBOT.toml", help="robot file to write")
    from cablerobot.viz_commands import add_animate_parser, add_show_parser

    add_show_parser(sub, _non_negative)
    add_animate_parser(sub, _positive)

    from cablerobot.optimize_cli import add_parser as add_optimize_parser

    add_optimize_parser(sub)  # cablerobot optimize middle-path / design (optimize_cli.py)
    from cablerobot.retime_cli import add_parsers as add_retime_parsers

    add_retime_parsers(sub)  # cablerobot retime / front (retime_cli.py)
    from cablerobot.study.cli import register as register_study

    register_study(sub)
    from cablerobot.calibration_cli import add_parser as add_calibrate_parser

    add_calibrate_parser(sub)  # cablerobot calibrate [plan|simulate] (calibration_cli.py)
    from cablerobot.elastic_cli import add_parser as add_modes_parser

    add_modes_parser(sub, _non_negative, _positive)  # cablerobot modes (elastic_cli.py)
    __import__("cablerobot.sag_cli").sag_cli.register(sub, _COMMANDS)  # cablerobot sag (sag_cli.py)
    return parser


# --------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------
def _progress_enabled(args: argparse.Namespace) -> bool:
    return not getattr(args, "quiet", False) and sys.stdout.isatty()


def _load_robot(spec: str) -> Robot:
    import cablerobot

    return cablerobot.load_robot(spec)


def _trajectory(args: argparse.Namespace) -> PaperPath:
    import cablerobot

    if getattr(args, "middle_file", None):
        from cablerobot.optimize import read_middle_csv

        return cablerobot.paper_path(
            rotation=args.rotation,
            middle=read_middle_csv(args.middle_file),
            duration=args.path_duration,
        )
    return cablerobot.paper_path(
        rotation=args.rotation,
        middle=args.middle,
        middle_offset=tuple(args.middle_offset),
        middle_scale=args.middle_scale,
        duration=args.path_duration,
    )


def _simulation_options(args: argparse.Namespace) -> RunOptions:
    from cablerobot.dlcc import RunOptions

    return RunOptions(
        duration=args.duration,
        timing=args.timing,
        gain_rate=args.gain_rate,
        control_rate=args.control_rate,
        output_dt=args.output_dt,
        rtol=args.rtol,
        atol=args.atol,
        gain_hold=args.gain_hold,
        max_gain_interval=args.max_gain_interval,
        gain_tolerance=args.gain_tolerance,
    )


def _path_dict(args: argparse.Namespace) -> Dict[str, Any]:
    return {
        "name": "paper_path",
        "rotation": args.rotation,
        "middle": args.middle if not getattr(args, "middle_file", None) else args.middle_file,
        "middle_offset": list(args.middle_offset),
        "middle_scale": args.middle_scale,
        "duration": args.path_duration,
    }


def _jsonable(value: Any) -> Any:
    from cablerobot._outputs import jsonable

    return jsonable(value)


def _print_json(obj: Dict[str, Any]) -> None:
    print(json.dumps(_jsonable(obj), indent=2, allow_nan=False))


# --------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------
def _cmd_check(args: argparse.Namespace) -> int:
    robot = _load_robot(args.robot)
    home = np.asarray(robot.home, dtype=float)
    try:
        tensions = np.asarray(robot.static_tensions(home, payload=args.payload), dtype=float)
    except RuntimeError as exc:
        # A robot the loader accepts whose statics have no solution at home (too few cables,
        # a singular cable Jacobian): a finding of the check, not a failure of it.
        return _report_infeasible(args, robot, " ".join(str(exc).split()))
    from cablerobot.studies import static_capacity_at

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


def _summary_entry(entry: Any) -> Any:
    return _jsonable(entry)


def _cmd_simulate(args: argparse.Namespace) -> int:
    import cablerobot
    from cablerobot.dlcc import ConstraintSet, check_constraints

    if args.out is not None and os.path.splitext(args.out)[1].lower() not in (".npz", ".csv"):
        raise UsageError(f"--out must end in .npz or .csv, got {args.out!r}")
    if args.out is not None:
        from cablerobot._outputs import check_output_path

        check_output_path(args.out, "cablerobot simulate --out")
    robot = _load_robot(args.robot)
    trajectory = _trajectory(args)
    kwargs = _simulation_options(args).kwargs()
    start = time.perf_counter()
    result = cablerobot.simulate(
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
        "summary": _summary_entry(result.summary),
        "torque_clipping": _summary_entry(result.torque_clipping_summary),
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


class _SearchBar:
    """tqdm progress of one DLCC search (one tick per closed-loop run)."""

    def __init__(self, enabled: bool, desc: str) -> None:
        self.bar: Optional[tqdm[NoReturn]] = None
        if enabled:
            from tqdm import tqdm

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


def _cmd_dlcc(args: argparse.Namespace) -> int:
    from cablerobot.dlcc import CONSTRAINTS, ConstraintSet, DLCCSettings, find_dlcc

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
    robot = _load_robot(args.robot)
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


def _cmd_paper(args: argparse.Namespace) -> int:
    from cablerobot import studies

    only = None
    if args.only:
        only = tuple(s.strip() for s in args.only.split(",") if s.strip())
        unknown = [s for s in only if s not in studies.STUDIES]
        if unknown or not only:
            raise UsageError(
                f"--only: unknown study {unknown[0] if unknown else args.only!r}, "
                f"expected some of {', '.join(studies.STUDIES)}"
            )
    jobs = args.jobs or max(1, min(2, os.cpu_count() or 1))
    from cablerobot._outputs import check_output_directory

    check_output_directory(args.out, "cablerobot paper --out")
    settings = studies.PaperSettings(tolerance=args.tolerance)
    report = studies.run_paper(
        args.out, settings, only=only, jobs=jobs, progress=_progress_enabled(args)
    )
    print(f"wrote {len(report.files)} files to {args.out} in {report.wall_time:.0f} s:")
    for f in report.files:
        print(f"  {f}")
    return 0


def _cmd_workspace(args: argparse.Namespace) -> int:
    from . import workspace

    return workspace.run_cli(args)


def _cmd_import(args: argparse.Namespace) -> int:
    from . import caspr

    caspr.import_caspr(args.bodies, args.cables, out=args.out, cable_set=args.cable_set)
    print(f"wrote {args.out}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from cablerobot.viz_commands import show_command

    return show_command(args)


def _cmd_animate(args: argparse.Namespace) -> int:
    from cablerobot.viz_commands import animate_command

    return animate_command(args)


def _cmd_optimize(args: argparse.Namespace) -> int:
    from cablerobot.optimize_cli import run

    return run(args)


def _cmd_retime(args: argparse.Namespace) -> int:
    from cablerobot.retime_cli import retime_command

    return retime_command(args)


def _cmd_front(args: argparse.Namespace) -> int:
    from cablerobot.retime_cli import front_command

    return front_command(args)


def _cmd_study(args: argparse.Namespace) -> int:
    from cablerobot.study.cli import main as study_main

    return study_main(args)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from cablerobot.calibration_cli import run

    return run(args)


_PULLEY_TABLE_BEGIN = (
    "<!-- pulley-errors: begin (written by `cablerobot pulley-errors --update`) -->"
)
_PULLEY_TABLE_END = "<!-- pulley-errors: end -->"


def _cmd_pulley_errors(args: argparse.Namespace) -> int:
    import pathlib

    from cablerobot._outputs import write_file
    from cablerobot.pulleys import length_error_table

    table = length_error_table()
    print(table, end="")
    if args.update:
        path = pathlib.Path(args.update)
        text = path.read_text(encoding="utf-8")
        begin, end = text.find(_PULLEY_TABLE_BEGIN), text.find(_PULLEY_TABLE_END)
        if begin < 0 or end < begin:
            raise UsageError(
                f"--update: {path} has no block between '{_PULLEY_TABLE_BEGIN}' and "
                f"'{_PULLEY_TABLE_END}' to replace"
            )
        text = text[: begin + len(_PULLEY_TABLE_BEGIN)] + "\n\n" + table + "\n" + text[end:]
        write_file(path, text, "pulley-errors")
        print(f"wrote the table into {path}")
    return 0


def _cmd_modes(args: argparse.Namespace) -> int:
    from cablerobot.elastic_cli import run

    return run(args)


_COMMANDS: Dict[str, Callable[[argparse.Namespace], int]] = {
    "check": _cmd_check,
    "simulate": _cmd_simulate,
    "dlcc": _cmd_dlcc,
    "paper": _cmd_paper,
    "workspace": _cmd_workspace,
    "import": _cmd_import,
    "show": _cmd_show,
    "animate": _cmd_animate,
    "optimize": _cmd_optimize,
    "study": _cmd_study,
    "calibrate": _cmd_calibrate,
    "retime": _cmd_retime,
    "front": _cmd_front,
    "pulley-errors": _cmd_pulley_errors,
    "modes": _cmd_modes,
}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``cablerobot``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    prog = f"cablerobot {args.command}"
    try:
        return _COMMANDS[args.command](args)
    except BaseException as exc:  # every failure: one line (JSON with --json), an exit code
        return _fail(prog, args, exc)


def _exit_code(exc: BaseException) -> int:
    """The exit code of a failure (docs/bad-input.md): 2 bad input (arguments, files that
    cannot be read or written), 1 a numerical failure or another OS error, 130 Ctrl-C."""
    from cablerobot.errors import OutputError

    if isinstance(exc, KeyboardInterrupt):
        return 130
    if isinstance(exc, (UsageError, ValueError, OutputError)):
        return 2
    if isinstance(exc, (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)):
        return 2
    return 1


def _fail(prog: str, args: Any, exc: BaseException) -> int:
    if isinstance(exc, SystemExit):
        raise exc
    if isinstance(exc, BrokenPipeError):
        # the reader went away (e.g. `| head`): no traceback; silence the final flush too
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    if not isinstance(exc, (Exception, KeyboardInterrupt)):
        raise exc
    code = _exit_code(exc)
    message = " ".join(str(exc).split())
    if isinstance(exc, KeyboardInterrupt):
        saved = getattr(exc, "saved", None)
        kept = getattr(exc, "kept", None)  # what the command kept, in its own words
        line = "interrupted" + (f" (finished jobs kept in {saved})" if saved else "")
        line += f" ({kept})" if kept else ""
    elif code == 2:
        line = f"error: {message}"
    else:
        line = f"failed: {type(exc).__name__}: {message}"
    if getattr(args, "json", False):
        # --json: stdout always carries one JSON object, also on failure.
        with contextlib.suppress(OSError):
            _print_json({"error": {"type": type(exc).__name__, "message": line, "exit_code": code}})
    with contextlib.suppress(OSError):
        print(f"{prog}: {line}", file=sys.stderr)
        sys.stderr.flush()
        sys.stdout.flush()
    if isinstance(exc, KeyboardInterrupt) and threading.active_count() > 1:
        # Worker threads still running C++ jobs (paper --jobs 2) cannot be interrupted and
        # the interpreter would wait for them at exit: leave now, what finished is saved.
        os._exit(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
