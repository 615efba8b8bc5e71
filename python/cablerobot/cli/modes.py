"""``cablerobot modes``: the natural modes of a robot with elastic cables (docs/elastic.md)."""

from __future__ import annotations

import argparse
import json
from typing import Any, Callable, Dict, List

import numpy as np

from cablerobot import elastic, viz
from cablerobot.cli._common import COMMAND_HELP, _non_negative, _positive, add_pose_payload
from cablerobot.model import load_robot
from cablerobot.paper.figures import save_figure

__all__ = ["register", "add_parser", "run"]

_COORDINATES = ("x", "y", "z", "psi", "theta", "phi")


def add_parser(
    sub: Any, non_negative: Callable[[str], float], positive: Callable[[str], float]
) -> None:
    """Registers ``modes`` on the subparsers `sub` (cli.py's number types)."""
    p = sub.add_parser(
        "modes",
        help=COMMAND_HELP["modes"],
        description="The stiffness matrix (elastic + geometric + gravity) at a pose under the "
        "static tensions and the modes K v = omega^2 M v; a table of the frequencies and the "
        "coordinate each mode moves most (docs/elastic.md).",
    )
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name or robot file (.toml)")
    add_pose_payload(p)
    p.add_argument(
        "--ea",
        type=positive,
        default=None,
        metavar="N",
        help="EA [N] of every cable without `ea` in the robot file (else those are an error)",
    )
    p.add_argument(
        "--motors",
        choices=("locked", "free"),
        default="locked",
        help="motor angles fixed (locked, default) or constant torque (free: j joins the modes)",
    )
    p.add_argument("--out", default=None, metavar="FIG", help="figure of the mode shapes (.png)")
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")


def _labels(body_names: List[str], n: int, m: int) -> List[str]:
    labels = [f"{body_names[i // 6]}.{_COORDINATES[i % 6]}" for i in range(n)]
    return labels + [f"beta{k + 1}" for k in range(m)]


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot modes`` on the parsed `args`; returns the exit code (0)."""
    robot = load_robot(args.robot)
    X = viz.parse_pose(robot, args.pose)
    tensions = robot.static_tensions(X, args.payload)
    if np.min(tensions) < 0:
        raise ValueError(
            f"modes fails: the static tensions at this pose are not all >= 0 (min "
            f"{np.min(tensions):.6g} N): a cable would push"
        )
    modes = elastic.modes(robot, X, tensions, payload=args.payload, ea=args.ea, motors=args.motors)
    shapes = np.asarray(modes.shapes)
    labels = _labels(
        list(robot.body_names), robot.num_coordinates, shapes.shape[0] - robot.num_coordinates
    )
    rows: List[Dict[str, Any]] = []
    for i, f in enumerate(np.asarray(modes.frequencies)):
        v = shapes[:, i]
        j = int(np.argmax(np.abs(v)))
        rows.append(
            {
                "mode": i + 1,
                "frequency_hz": float(f),
                "eigenvalue": float(modes.eigenvalues[i]),
                "stable": bool(modes.eigenvalues[i] >= 0),
                "dominant": labels[j],
            }
        )
    if args.out:
        _figure(rows, shapes, labels, args.out)
    if args.json:
        print(json.dumps({"robot": robot.name, "motors": args.motors, "modes": rows}, indent=2))
        return 0
    print(f"{robot.name}: {len(rows)} modes, motors {args.motors}, payload {args.payload:g} kg")
    print(f"{'mode':>4}  {'f [Hz]':>10}  {'omega^2 [1/s^2]':>16}  dominant")
    for r in rows:
        flag = "" if r["stable"] else "  (unstable)"
        print(
            f"{r['mode']:>4}  {r['frequency_hz']:>10.4g}  {r['eigenvalue']:>16.6g}  {r['dominant']}{flag}"
        )
    return 0


def _figure(rows: List[Dict[str, Any]], shapes: np.ndarray, labels: List[str], path: str) -> None:
    from matplotlib.figure import Figure

    count = min(len(rows), 6)
    fig = Figure(figsize=(8, 1.6 * count + 0.6), layout="constrained")
    axes = fig.subplots(count, 1, squeeze=False)[:, 0]
    for i in range(count):
        v = shapes[:, i] / max(float(np.max(np.abs(shapes[:, i]))), 1e-300)
        axes[i].bar(range(len(labels)), v, color="tab:blue")
        axes[i].set_ylabel(f"{rows[i]['frequency_hz']:.3g} Hz")
        axes[i].set_ylim(-1.05, 1.05)
        axes[i].set_xticks(range(len(labels)))
        axes[i].set_xticklabels(labels if i == count - 1 else [], rotation=90, fontsize=7)
    axes[0].set_title("mode shapes (normalised to the largest coordinate)")
    save_figure(fig, path)


def register(sub: Any) -> None:
    """Adds ``modes`` to the top-level subparsers `sub` (cablerobot.cli.COMMANDS)."""
    add_parser(sub, _non_negative, _positive)
