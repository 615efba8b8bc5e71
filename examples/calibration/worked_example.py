"""The worked example of docs/calibration.md, end to end (its output is pasted there):

    python examples/calibration/worked_example.py [--robot dual_stage] [--out DIR]

1. an "as built" robot: the nominal robot with the chosen point coordinates moved by a seeded
   2 mm (standard deviation) and the encoders zeroed with a 2 mm homing error per cable;
2. ``cablerobot calibrate plan``: the poses to measure;
3. ``cablerobot calibrate simulate``: noisy encoder (and tracker) readings of the as-built
   robot at those poses;
4. ``cablerobot calibrate``: the calibrated robot file;
5. the end-effector error along the paper's path of the as-built robot driven by the nominal
   and by the calibrated model (forward kinematics of the as-built robot), against what the
   calibration predicts.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import pathlib
import sys
import tempfile

import cablerobot
import numpy as np
from cablerobot import calibration as cal
from cablerobot.cli import main

HERE = pathlib.Path(__file__).resolve().parent


def _run(*args: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(list(args))
    if code != 0:
        sys.exit(f"cablerobot {' '.join(args)} failed with exit code {code}")
    print(f"$ cablerobot {' '.join(args)}")
    print(out.getvalue().rstrip())
    print()
    return out.getvalue()


def example(robot_name: str, out: pathlib.Path, poses: int, seed: int) -> None:
    robot = cablerobot.load_robot(robot_name)
    params = os.path.relpath(HERE / f"{robot_name}.toml")
    spec = cal.read_spec(params, robot)
    rng = np.random.default_rng(seed)
    values = dict(zip(cal.parameter_names(robot), cal.parameter_values(robot), strict=True))
    moved = {
        p: values[p] + float(rng.normal(0.0, 0.002)) for p in spec.parameters if "points." in p
    }
    true_file = out / "as_built.toml"
    true_file.write_text(cal._robot_toml_with(robot, moved, name=f"{robot_name}_as_built"))
    poses_csv, data_csv = str(out / "poses.csv"), str(out / "data.csv")
    calibrated = str(out / "calibrated.toml")
    print("```")
    _run(
        "calibrate",
        "plan",
        robot_name,
        "--params",
        params,
        "--poses",
        str(poses),
        "--out",
        poses_csv,
    )
    _run(
        "calibrate", "simulate", str(true_file), "--nominal", robot_name, "--poses", poses_csv,
        "--params", params, "--seed", str(seed), "--homing-offset", "0.002", "--out", data_csv,
    )  # fmt: skip
    _run("calibrate", robot_name, data_csv, "--params", params, "--out", calibrated)
    print("```")
    # The truth behind the data (what a real calibration never knows).
    true_robot = cablerobot.load_robot(str(true_file))
    offsets = np.random.default_rng([seed, 1]).normal(0.0, 0.002, robot.num_cables)
    sim = cal.simulate_measurements(
        true_robot, cal.read_poses(poses_csv, robot), spec.noise, seed=seed,
        tracker=spec.tracker, homing_offsets=offsets, nominal=robot,
    )  # fmt: skip
    truth = dict(zip(cal.parameter_names(robot), sim.true_parameters, strict=True))
    result = cal.calibrate(robot, cal.read_measurements(data_csv, robot), spec)
    estimate = dict(zip(result.parameters, result.estimate, strict=True))
    _, path = cal.default_path_poses(robot)
    before = cal.drive_errors(robot, {}, truth, path)
    after = cal.drive_errors(robot, estimate, truth, path)
    predicted = cal.path_accuracy(robot, result, spec)
    error = np.array([estimate[p] - truth[p] for p in result.parameters])
    print()
    print(f"End-effector position error of the as-built {robot_name} along the paper's path")
    print(f"({path.shape[0]} samples), by forward kinematics of the as-built robot:")
    print()
    print("| driven by | max [mm] | mean [mm] |")
    print("|---|---|---|")
    print(f"| the nominal model | {before.max() * 1e3:.3f} | {before.mean() * 1e3:.3f} |")
    print(f"| the calibrated model | {after.max() * 1e3:.4f} | {after.mean() * 1e3:.4f} |")
    print(
        f"| predicted after calibration (1 sigma) | {predicted.after.max() * 1e3:.4f} | "
        f"{predicted.after.mean() * 1e3:.4f} |"
    )
    print()
    print(
        f"Parameter errors after calibration: largest {np.abs(error).max() * 1e3:.4f} mm, "
        f"largest reported standard deviation {result.std.max() * 1e3:.4f} mm; "
        f"(p_hat - p)^T C^-1 (p_hat - p) = "
        f"{float(error @ np.linalg.solve(result.covariance, error)):.1f} for "
        f"{len(result.parameters)} parameters."
    )


def cli() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="dual_stage", choices=("dual_stage", "cogiro"))
    parser.add_argument("--poses", type=int, default=30)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--out", default=None, help="directory for the files (default: temporary)")
    args = parser.parse_args()
    if args.out:
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        example(args.robot, out, args.poses, args.seed)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            example(args.robot, pathlib.Path(tmp), args.poses, args.seed)


if __name__ == "__main__":
    cli()
