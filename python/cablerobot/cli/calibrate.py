"""``cablerobot calibrate`` (docs/calibration.md)::

    cablerobot calibrate ROBOT DATA.csv --params FILE --out calibrated.toml [--report R.json]
    cablerobot calibrate plan ROBOT --params FILE --poses N --out poses.csv
    cablerobot calibrate simulate TRUE_ROBOT --poses poses.csv --params FILE --seed S
                         --out data.csv [--nominal ROBOT] [--homing-offset M]

Everything computed is in :mod:`cablerobot.calibration`; this module reads the arguments,
prints the report and writes the outputs atomically.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any, Dict, List

import numpy as np

from cablerobot import calibration as cal
from cablerobot._outputs import check_output_path, jsonable, write_file
from cablerobot.cli._common import COMMAND_HELP, UsageError
from cablerobot.errors import CalibrationError
from cablerobot.model import load_robot

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Register ``calibrate`` (and its words ``plan``, ``simulate``) on the ``cablerobot`` parser."""
    p = sub.add_parser(
        "calibrate",
        help=COMMAND_HELP["calibrate"],
        description="calibrate ROBOT DATA.csv: estimate the parameters chosen in --params "
        "(ground anchors, body points, length offsets at homing, drum radii) from motor "
        "angles (and tracker measurements) and write the calibrated robot file. "
        "calibrate plan ROBOT: choose --poses N poses that make the problem best "
        "conditioned. calibrate simulate TRUE_ROBOT: simulated measurements at --poses "
        "poses.csv with the noise of --params.",
    )
    p.add_argument(
        "items",
        nargs="+",
        metavar="ARG",
        help="ROBOT DATA.csv | plan ROBOT | simulate TRUE_ROBOT",
    )
    p.add_argument("--params", required=True, metavar="FILE", help="calibration file (TOML)")
    p.add_argument("--out", required=True, metavar="FILE", help="output file")
    p.add_argument(
        "--poses",
        default=None,
        metavar="N|CSV",
        help="plan: the number of poses; simulate: the poses CSV (from calibrate plan)",
    )
    p.add_argument("--seed", default="1", help="simulate: the noise seed (default 1)")
    p.add_argument(
        "--nominal",
        default=None,
        metavar="ROBOT",
        help="simulate: the nominal robot the length offsets refer to (default: TRUE_ROBOT)",
    )
    p.add_argument(
        "--homing-offset",
        default="0",
        metavar="M",
        help="simulate: standard deviation of the random homing errors of the cable lengths "
        "[m] (default 0)",
    )
    p.add_argument("--report", default=None, metavar="FILE.json", help="calibrate: full report")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _usage(message: str) -> Exception:
    return UsageError(message)


def _int(text: str, name: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except (TypeError, ValueError):
        raise _usage(f"argument {name}: expected an integer, got {text!r}") from None
    if not low <= value <= high:
        raise _usage(f"argument {name}: expected an integer from {low} to {high}, got {text!r}")
    return value


def _float(text: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _usage(f"argument {name}: expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise _usage(f"argument {name}: expected a finite number >= 0, got {text!r}")
    return value


def _print(args: argparse.Namespace, obj: Dict[str, Any], lines: List[str]) -> None:
    if args.json:
        print(json.dumps(jsonable(obj)))
    else:
        print("\n".join(lines))


def run(args: argparse.Namespace) -> int:
    """Run ``cablerobot calibrate``, ``calibrate plan`` or ``calibrate simulate``; the exit code."""
    items = list(args.items)
    if items[0] == "plan":
        if len(items) != 2:
            raise _usage("calibrate plan expects one robot: calibrate plan ROBOT --poses N ...")
        return _plan(args, items[1])
    if items[0] == "simulate":
        if len(items) != 2:
            raise _usage("calibrate simulate expects one robot: calibrate simulate TRUE_ROBOT ...")
        return _simulate(args, items[1])
    if len(items) != 2:
        raise _usage(
            f"calibrate expects ROBOT DATA.csv (or plan ROBOT, simulate TRUE_ROBOT), got "
            f"{len(items)} argument(s)"
        )
    return _calibrate(args, items[0], items[1])


def _identifiability_lines(ident: Any) -> List[str]:
    return ["identifiability: " + line for line in ident.describe().splitlines()]


def _plan(args: argparse.Namespace, robot_name: str) -> int:
    if args.poses is None:
        raise _usage("calibrate plan: --poses N is required")
    count = _int(args.poses, "--poses", 1, 10000)
    robot = load_robot(robot_name)
    spec = cal.read_spec(args.params, robot)
    check_output_path(args.out, "cablerobot calibrate plan --out")
    candidates = cal.candidate_poses(robot, spec.plan)
    if candidates.shape[0] == 0:
        raise CalibrationError(
            "calibrate plan fails: no candidate pose is statically feasible (see [plan] box, "
            "grid, angle, payload)"
        )
    everything = cal.identifiability(robot, spec, candidates)
    if not everything.identifiable:
        raise CalibrationError(
            "calibrate plan fails: even all "
            f"{candidates.shape[0]} candidate poses cannot identify the parameters: "
            + "; ".join(c.name for c in everything.combinations)
            + (
                f". Hold for example {', '.join(everything.hold_suggestion)}"
                if everything.hold_suggestion
                else ""
            )
        )
    plan = cal.plan_poses(robot, spec, count, candidates)
    write_file(args.out, cal.poses_csv(robot, plan.poses), "cablerobot calibrate plan --out")
    rng = np.random.default_rng(1)
    random_sigma = [
        float(
            cal.identifiability(
                robot, spec, candidates[rng.choice(len(candidates), count, replace=False)]
            ).singular_values[-1]
        )
        for _ in range(5)
    ]
    ident = plan.identifiability
    lines = [
        f"{count} poses from {plan.candidates} statically feasible candidates -> {args.out}",
        f"smallest singular value: planned {plan.sigma_min:.4g}, random poses of the same "
        f"number (5 draws) median {float(np.median(random_sigma)):.4g}, best "
        f"{max(random_sigma):.4g}",
        "first full rank after "
        + (f"{plan.first_full_rank} planned poses" if plan.first_full_rank else "- (never)"),
        *_identifiability_lines(ident),
    ]
    _print(
        args,
        {
            "poses": count,
            "candidates": plan.candidates,
            "sigma_min": plan.sigma_min,
            "random_sigma_min": random_sigma,
            "first_full_rank": plan.first_full_rank,
            "min_poses": ident.min_poses,
            "singular_values": ident.singular_values,
            "identifiable": ident.identifiable,
            "out": args.out,
        },
        lines,
    )
    return 0 if ident.identifiable else 1


def _simulate(args: argparse.Namespace, robot_name: str) -> int:
    if args.poses is None:
        raise _usage("calibrate simulate: --poses poses.csv is required")
    seed = _int(args.seed, "--seed", 0, 2**63 - 1)
    sigma = _float(args.homing_offset, "--homing-offset")
    true_robot = load_robot(robot_name)
    nominal = load_robot(args.nominal) if args.nominal else true_robot
    spec = cal.read_spec(args.params, nominal)
    poses = cal.read_poses(args.poses, true_robot)
    check_output_path(args.out, "cablerobot calibrate simulate --out")
    offsets = np.random.default_rng([seed, 1]).normal(0.0, sigma, true_robot.num_cables)
    sim = cal.simulate_measurements(
        true_robot,
        poses,
        spec.noise,
        seed=seed,
        tracker=spec.tracker,
        homing_offsets=offsets,
        nominal=nominal,
    )
    write_file(
        args.out,
        cal.measurements_csv(true_robot, sim.measurements),
        "cablerobot calibrate simulate --out",
    )
    _print(
        args,
        {"poses": int(poses.shape[0]), "tracker": list(spec.tracker), "out": args.out},
        [
            f"{poses.shape[0]} poses of {true_robot.name}: motor angles"
            + (f" and tracker {', '.join(spec.tracker)}" if spec.tracker else "")
            + f" -> {args.out}"
        ],
    )
    return 0


def _calibrate(args: argparse.Namespace, robot_name: str, data_path: str) -> int:
    robot = load_robot(robot_name)
    spec = cal.read_spec(args.params, robot)
    data = cal.read_measurements(data_path, robot)
    check_output_path(args.out, "cablerobot calibrate --out")
    if args.report:
        check_output_path(args.report, "cablerobot calibrate --report")
    result = cal.calibrate(robot, data, spec)
    text = cal.calibrated_robot_file(result, robot, data_path)
    accuracy = cal.path_accuracy(robot, result, spec)
    write_file(args.out, text, "cablerobot calibrate --out")
    rms = np.sqrt(np.mean(result.angle_residuals**2, axis=0))
    report: Dict[str, Any] = {
        "robot": robot.name,
        "data": data_path,
        "poses": data.num_poses,
        "parameters": {
            name: {"nominal": float(n), "estimate": float(e), "std": float(s)}
            for name, n, e, s in zip(
                result.parameters, result.nominal, result.estimate, result.std, strict=True
            )
        },
        "chi2": result.chi2,
        "dof": result.dof,
        "variance_factor": result.variance_factor,
        "home_lengths": dict(zip(robot.cable_names, result.home_lengths.tolist(), strict=True)),
        "angle_residual_rms": dict(zip(robot.cable_names, rms.tolist(), strict=True)),
        "path_before_max_mm": float(accuracy.before.max() * 1e3),
        "path_after_max_mm": float(accuracy.after.max() * 1e3),
        "singular_values": result.identifiability.singular_values,
        "out": args.out,
    }
    if args.report:
        full = dict(report)
        full["covariance"] = result.covariance
        full["poses_estimated"] = result.poses
        full["angle_residuals"] = result.angle_residuals
        full["tracker_residuals"] = result.tracker_residuals
        full["path"] = {"t": accuracy.t, "before": accuracy.before, "after": accuracy.after}

        write_file(
            args.report, json.dumps(jsonable(full), indent=1), "cablerobot calibrate --report"
        )
    lines = [
        f"{robot.name}: {len(result.parameters)} parameters from {data.num_poses} poses "
        f"({data_path}); chi^2 = {result.chi2:.4g} for {result.dof} degrees of freedom "
        f"(chi^2/dof = {result.variance_factor:.3f}), {result.iterations} evaluations",
        f"{'parameter':32s} {'nominal':>12s} {'estimate':>12s} {'change':>10s} {'std':>10s}",
    ]
    for name, n, e, s in zip(
        result.parameters, result.nominal, result.estimate, result.std, strict=True
    ):
        unit = 1e3 if not name.endswith("drum_radius") else 1e6
        u = "mm" if unit == 1e3 else "um"
        lines.append(
            f"{name:32s} {round(n, 9) + 0.0:12.6f} {round(e, 9) + 0.0:12.6f} {(e - n) * unit:7.3f} {u} {s * unit:7.3f} {u}"
        )
    lines.append(
        "residual rms per cable [rad]: "
        + ", ".join(f"{c} {v:.3g}" for c, v in zip(robot.cable_names, rms, strict=True))
    )
    worst = np.abs(result.angle_residuals).max(axis=1)
    lines.append(
        f"largest residual of a pose: {worst.max():.3g} rad (pose {int(np.argmax(worst))})"
    )
    lines.append(
        "along the paper's path: end-effector position error with the nominal model "
        f"max {accuracy.before.max() * 1e3:.3f} mm (mean {accuracy.before.mean() * 1e3:.3f}); "
        f"after calibration (1 sigma, predicted) max {accuracy.after.max() * 1e3:.4f} mm"
    )
    lines.append(f"calibrated robot file -> {args.out}")
    _print(args, report, lines)
    return 0
