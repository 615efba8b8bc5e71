"""``cablerobot retime`` and ``cablerobot front`` (docs/retime.md)."""

from __future__ import annotations

import argparse
import json
import os
from typing import Any, Dict, List

import numpy as np

from cablerobot._outputs import atomic_text, check_output_directory
from cablerobot.capacity import path_capacity
from cablerobot.cli._common import COMMAND_HELP, UsageError
from cablerobot.constraints import check_constraints
from cablerobot.model import load_robot
from cablerobot.paper.figures import save_figure
from cablerobot.retime import RetimeSettings, circle_path, payload_time_front, retime
from cablerobot.simulation import simulate
from cablerobot.trajectories import paper_path


def _payloads(text: str) -> List[float]:
    """``a:b:n`` (n values from a to b) or a comma list."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            values = list(np.linspace(float(a), float(b), int(n)))
        else:
            values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected FROM:TO:COUNT or a comma list of payloads [kg], got {text!r}"
        ) from None
    if not values or any(not np.isfinite(v) or v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"payloads must be finite and >= 0 kg, got {text!r}")
    return values


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name or robot file (.toml)")
    p.add_argument(
        "--middle",
        choices=("fixed", "follow"),
        default="fixed",
        help="the middle platform on the paper's circle (default fixed)",
    )
    p.add_argument("--grid", type=int, default=1000, help="grid intervals (default 1000)")
    p.add_argument(
        "--torque-margin",
        type=float,
        default=0.0,
        help="fraction of the envelope kept in reserve (default 0)",
    )
    p.add_argument(
        "--envelope",
        choices=("speed", "stall"),
        default="speed",
        help="torque-speed envelope or stall torque only (default speed)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")


def register(sub: Any) -> None:
    """Adds ``retime`` and ``front`` to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "retime",
        help=COMMAND_HELP["retime"],
        description="Time-optimal parameterisation of the paper's circle under the torque-"
        "speed envelopes and the tension bounds (reachability analysis), re-checked on a "
        "10x denser grid; writes retime.json and retime.csv (docs/retime.md). Exit 1 when "
        "no parameterisation exists (the first grid point and the constraint are printed).",
    )
    _common(p)
    p.add_argument("--payload", type=float, required=True, help="payload [kg]")
    p.add_argument(
        "--closed-loop",
        action="store_true",
        help="run the retimed path through the SDRE closed loop and record its constraints",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    f = sub.add_parser(
        "front",
        help=COMMAND_HELP["front"],
        description="One retiming per payload; writes front.csv, front.json and front.png, "
        "with the paper's 20 s point (docs/retime.md).",
    )
    _common(f)
    f.add_argument(
        "--payloads",
        type=_payloads,
        default=_payloads("0:5:11"),
        help="FROM:TO:COUNT or a comma list [kg] (default 0:5:11)",
    )
    f.add_argument(
        "--closed-loop",
        action="store_true",
        help="run each point's retimed path through the SDRE closed loop and record whether "
        "it keeps every constraint (filled markers in front.png)",
    )


def _settings(args: argparse.Namespace) -> Any:
    try:
        return RetimeSettings(
            grid_points=args.grid, torque_margin=args.torque_margin, envelope=args.envelope
        )
    except ValueError as error:
        text = str(error).replace("RetimeSettings fails: ", "")
        text = text.replace("grid_points", "--grid").replace("torque_margin", "--torque-margin")
        raise UsageError(text) from None


def _summary(res: Any) -> Dict[str, Any]:
    out: Dict[str, Any] = {
        "payload_kg": res.payload,
        "feasible": res.feasible,
        "duration_s": res.duration if res.feasible else None,
        "grid_intervals": len(res.s) - 1,
        "solve_seconds": res.solve_seconds + res.model_seconds,
    }
    if res.feasible:
        out["binding"] = [
            {"constraint": lab, "s_from": a, "s_to": b} for lab, a, b in res.binding_summary()
        ]
        if res.check is not None:
            c = res.check
            out["dense_check"] = {
                "samples": c.samples,
                "torque_excess": c.torque_excess,
                "tension_excess": c.tension_excess,
                "worst_constraint": c.worst_constraint,
                "worst_time_s": c.worst_time,
                "tolerance": c.tolerance,
                "passed": c.passed,
                "rounds": res.check_rounds,
            }
    else:
        inf = res.infeasibility
        out["infeasibility"] = {
            "reason": inf.reason,
            "grid_point": inf.index,
            "s": inf.s,
            "constraint": inf.constraint,
            "index": inf.constraint_index,
            "side": inf.side,
            "message": inf.message,
        }
    return out


def retime_command(args: argparse.Namespace) -> int:
    """Run ``cablerobot retime``; returns the exit code (1: no admissible motion)."""
    settings = _settings(args)
    if not np.isfinite(args.payload) or args.payload < 0:
        raise UsageError(f"--payload must be a finite number >= 0 kg, got {args.payload}")
    check_output_directory(args.out, "cablerobot retime")
    robot = load_robot(args.robot)
    path = circle_path(middle=args.middle)
    res = retime(robot, path, float(args.payload), settings)
    summary = _summary(res)
    if res.trajectory is not None and args.closed_loop:
        run = simulate(robot, res.trajectory, "sdre", payload=float(args.payload))
        checks = check_constraints(run, robot)
        summary["closed_loop"] = {
            name: {"satisfied": c.satisfied, "excess": c.excess, "value": c.value}
            for name, c in checks.items()
        }
        summary["closed_loop"]["max_position_error_m"] = float(np.max(run.position_error))
    os.makedirs(args.out, exist_ok=True)
    with atomic_text(os.path.join(args.out, "retime.json"), "cablerobot retime") as fh:
        json.dump(summary, fh, indent=2, allow_nan=False)
    if res.feasible:
        with atomic_text(os.path.join(args.out, "retime.csv"), "cablerobot retime") as fh:
            fh.write("s,speed,acceleration,time,binding,slack,controllable_lo,controllable_hi\n")
            for i, lab in enumerate(res.labels()):
                fh.write(
                    f"{res.s[i]:.9g},{res.speed[i]:.9g},{res.acceleration[i]:.9g},"
                    f"{res.times[i]:.9g},{lab},{res.binding_slack[i]:.6g},"
                    f"{res.controllable_lo[i]:.9g},{res.controllable_hi[i]:.9g}\n"
                )
    if args.json:
        print(json.dumps(summary, indent=2, allow_nan=False))
    else:
        print(f"{robot.name}, middle {args.middle}: {res.describe()}")
    return 0 if res.feasible else 1


def front_command(args: argparse.Namespace) -> int:
    """Run ``cablerobot front``: the payload-versus-time table and figure; the exit code."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import ScalarFormatter

    settings = _settings(args)
    check_output_directory(args.out, "cablerobot front")
    robot = load_robot(args.robot)
    front = payload_time_front(
        robot,
        circle_path(middle=args.middle),
        args.payloads,
        settings,
        closed_loop=args.closed_loop,
    )
    os.makedirs(args.out, exist_ok=True)
    rows = front.rows()
    with atomic_text(os.path.join(args.out, "front.csv"), "cablerobot front") as fh:
        fh.write("payload_kg,duration_s,check_excess,closed_loop_ok,closed_loop_worst,binding\n")
        for r in rows:
            cl_ok = r.get("closed_loop_ok")
            cl = (
                ""
                if cl_ok is None
                else f"{cl_ok},{r['closed_loop_worst']} {r['closed_loop_excess']:.3g}"
            )
            fh.write(
                f"{r['payload_kg']:.6g},{r['duration_s']:.6g},{r['check_excess']:.3g},"
                f'{cl if cl else ","},"{r["binding"]}"\n'
            )
    with atomic_text(os.path.join(args.out, "front.json"), "cablerobot front") as fh:
        json.dump(
            [
                {
                    **r,
                    "duration_s": r["duration_s"] if np.isfinite(r["duration_s"]) else None,
                    "check_excess": r["check_excess"] if np.isfinite(r["check_excess"]) else None,
                }
                for r in rows
            ],
            fh,
            indent=2,
            allow_nan=False,
        )
    # the paper's timing (20 s, rest to rest, constant angular acceleration): its capacity
    paper = path_capacity(robot, paper_path(middle=args.middle)).payload_kg
    fig = Figure(figsize=(6.0, 4.0), layout="constrained")
    ax = fig.subplots()
    ok = np.isfinite(front.durations)
    ax.plot(front.durations[ok], front.payloads[ok], "-", color="C0")
    verified = np.array([r.get("closed_loop_ok") is True for r in rows])
    label = "time-optimal (retime)"
    if front.closed_loop is not None:
        ax.plot(
            front.durations[ok & verified],
            front.payloads[ok & verified],
            "o",
            color="C0",
            label=label + ", closed loop keeps every constraint",
        )
        label += ", closed loop breaks one"
    if np.any(ok & ~verified):
        ax.plot(
            front.durations[ok & ~verified],
            front.payloads[ok & ~verified],
            "o",
            color="C0",
            markerfacecolor="none",
            label=label,
        )
    ax.plot(
        [20.0],
        [paper],
        "r*",
        markersize=10,
        label=f"paper's timing, 20 s: {paper:.3f} kg (DLCC, no margin)",
    )
    ax.set_xlabel("traversal time of the circle [s]")
    ax.set_ylabel("payload [kg]")
    ax.set_title(
        f"{robot.name}, middle {args.middle}, torque margin {settings.torque_margin:g}",
        fontsize=10,
    )
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.grid(True, alpha=0.3)
    ax.legend()
    save_figure(fig, os.path.join(args.out, "front.png"))
    for r in rows:
        loop_ok = r.get("closed_loop_ok")
        loop = (
            ""
            if loop_ok is None
            else f"  closed loop {'ok' if loop_ok else 'BREAKS ' + r['closed_loop_worst']}"
        )
        print(f"{r['payload_kg']:8.3f} kg  {r['duration_s']:9.4f} s{loop}  {r['binding']}")
    print(f"paper's timing (20 s): capacity {paper:.4f} kg (closed form along the path)")
    return 0


def run(args: argparse.Namespace) -> int:
    """Runs ``cablerobot retime`` or ``cablerobot front``; returns the exit code."""
    return retime_command(args) if args.command == "retime" else front_command(args)
