"""The ``cablerobot show`` and ``cablerobot animate`` commands (docs/visualisation.md)."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Tuple

import cablerobot.viz as viz
from cablerobot.cli._common import COMMAND_HELP, _positive, add_pose_payload
from cablerobot.model import load_robot

__all__ = ["register", "run", "show_command", "animate_command"]


def register(sub: Any) -> None:
    """Adds ``show`` and ``animate`` to the top-level subparsers `sub`."""
    add_show_parser(sub)
    add_animate_parser(sub)


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot show`` or ``cablerobot animate``; returns the exit code."""
    return show_command(args) if args.command == "show" else animate_command(args)


def add_show_parser(sub: Any) -> None:
    """Registers ``show`` on the subparsers `sub`."""
    p = sub.add_parser(
        "show",
        help=COMMAND_HELP["show"],
        description="Draw a robot held still at a pose: anchors, bodies, pulleys, the cables "
        "coloured by their static tension, slack and over-limit cables and cable pairs closer "
        "than d_min marked. A .png has iso, close-up, top and side views; a .html is an "
        "interactive, self-contained page (rotate, zoom, hover for a cable's tension and length).",
    )
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name or robot file (.toml)")
    add_pose_payload(p)
    p.add_argument("--out", required=True, metavar="FILE", help="FILE.png or FILE.html")


def add_animate_parser(sub: Any) -> None:
    """Registers ``animate`` on the subparsers `sub`."""
    p = sub.add_parser(
        "animate",
        help=COMMAND_HELP["animate"],
        description="Animate a run saved by `cablerobot simulate --out RUN.npz|RUN.csv` (or "
        "cablerobot-run): the robot in 3D with its cables coloured by tension, the tracking "
        "error and the torque margins beside it, a time stamp.",
    )
    p.add_argument("run", metavar="RUN", help="saved run (.npz or .csv)")
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="FILE.mp4, FILE.gif, FILE.html (interactive), or FILE.png (the frame at --start)",
    )
    p.add_argument(
        "--robot",
        default=None,
        metavar="ROBOT",
        help="the run's robot (required for a .csv; default for a .npz: the one it carries)",
    )
    p.add_argument("--fps", type=_positive, default=20.0, help="frames per second (default 20)")
    p.add_argument(
        "--speed",
        type=_positive,
        default=1.0,
        help="simulated seconds per second of video (default 1: real time)",
    )
    p.add_argument("--start", type=float, default=None, help="first time shown [s]")
    p.add_argument("--end", type=float, default=None, help="last time shown [s]")
    p.add_argument("--dpi", type=_positive, default=100.0, help="pixels per inch (default 100)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _extension(path: str, allowed: Tuple[str, ...], option: str = "--out") -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in allowed:
        raise ValueError(f"{option} must end in {' or '.join(allowed)}, got {path!r}")
    return ext


def show_command(args: argparse.Namespace) -> int:
    """Runs ``cablerobot show``; returns the exit code."""
    ext = _extension(args.out, (".png", ".html"))
    robot = load_robot(args.robot)
    X = viz.parse_pose(robot, args.pose)
    if ext == ".png":
        viz.save_png(viz.robot_figure(robot, X, payload=args.payload), args.out)
    else:
        viz.write_html(viz.robot_page(robot, X, payload=args.payload), args.out)
    scene = viz.SceneLayout(robot).static_scene(X, payload=args.payload)
    print(f"{robot.name}: {scene.describe_status()}")
    print(f"wrote {args.out}")
    return 0


def animate_command(args: argparse.Namespace) -> int:
    """Runs ``cablerobot animate``; returns the exit code."""
    ext = _extension(args.out, (".mp4", ".gif", ".html", ".png"))
    robot = None if args.robot is None else load_robot(args.robot)
    run, robot = viz.load_run(args.run, robot)
    if ext == ".html":
        viz.write_html(viz.run_page(run, robot), args.out)
        print(f"wrote {args.out}")
        return 0
    if ext == ".png":
        # one frame: the sample shown at --start (default the first)
        at = float(run.t[0]) if args.start is None else args.start
        index = int(viz.frame_indices(run.t, start=at, end=at)[0])
        figure = viz.run_frame_figure(run, robot, index=index, dpi=args.dpi)
        viz.save_png(figure, args.out, dpi=args.dpi)
        print(f"wrote {args.out}: the frame at t = {run.t[index]:.3f} s")
        return 0
    info = viz.animate(
        run,
        robot,
        args.out,
        fps=args.fps,
        speed=args.speed,
        start=args.start,
        end=args.end,
        dpi=args.dpi,
        progress=not args.quiet and sys.stderr.isatty(),
    )
    print(
        f"wrote {info.path}: {info.frames} frames, {info.width} x {info.height} px, {info.fps:g} fps"
    )
    return 0
