"""Calibration (docs/calibration.md): derivatives against finite differences of perturbed
robot files, round trips whose errors are tested against the reported covariance (chi-square
over several seeds), unidentifiable parameter sets named and the names checked by applying
them, planned poses against random ones, the command line."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import pathlib

import cablerobot
import numpy as np
import pytest
from cablerobot import calibration as cal
from cablerobot.cli import main
from cablerobot.errors import CalibrationError
from scipy import stats

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "calibration"


def _spec(robot, name):
    return cal.read_spec(EXAMPLES / f"{name}.toml", robot)


def _index(robot):
    return {n: i for i, n in enumerate(cal.parameter_names(robot))}


def _pose(robot):
    X = np.asarray(robot.home, dtype=float).copy()
    for b in range(robot.num_bodies):
        X[6 * b : 6 * b + 3] += [0.03, -0.02, 0.01]
        X[6 * b + 3 : 6 * b + 6] += [0.05, -0.04, 0.07]
    return X


@pytest.mark.parametrize("name", ["cogiro", "dual_stage"])
def test_parameter_derivatives_match_finite_differences(name):
    """d beta / d(point, offset, radius) from the unit vectors along the segments, and
    d beta / dX from the C++ cable Jacobian, against central differences of the angles of
    robots rebuilt from perturbed robot files."""
    robot = cablerobot.load_robot(name)
    X = _pose(robot)
    names = cal.parameter_names(robot)
    values = cal.parameter_values(robot)
    model = cal._Model(robot, values)
    beta, d_x, d_p = model.derivatives(X)
    np.testing.assert_allclose(beta, model.angles(X), rtol=0, atol=1e-12)
    for j, parameter in enumerate(names):
        h = 1e-6 if not parameter.endswith("drum_radius") else 1e-7
        up, down = values.copy(), values.copy()
        up[j] += h
        down[j] -= h
        fd = (
            cal.predict_angles(robot, {parameter: up[j]}, X)[0]
            - cal.predict_angles(robot, {parameter: down[j]}, X)[0]
        ) / (2 * h)
        scale = max(1.0, float(np.abs(fd).max()))
        assert np.abs(fd - d_p[:, j]).max() < 1e-6 * scale, parameter
    for k in range(robot.num_coordinates):
        e = np.zeros(robot.num_coordinates)
        e[k] = 1e-7
        fd = (model.angles(X + e) - model.angles(X - e)) / 2e-7
        assert np.abs(fd - d_x[:, k]).max() < 1e-5 * max(1.0, float(np.abs(fd).max()))


def _round_trip_statistic(robot, spec, poses, seed):
    """(p_hat - p_true)^T C^-1 (p_hat - p_true) of one calibration of a robot perturbed by a
    few millimetres (seeded), from noisy simulated data at `poses`."""
    rng = np.random.default_rng(1000 + seed)
    index = _index(robot)
    values = cal.parameter_values(robot)
    true_values = {
        p: values[index[p]] + rng.normal(0.0, 0.003) for p in spec.parameters if "points." in p
    }
    true_robot = cal.robot_with(robot, true_values)
    sim = cal.simulate_measurements(
        true_robot,
        poses,
        spec.noise,
        seed=seed,
        tracker=spec.tracker,
        homing_offsets=rng.normal(0.0, 0.003, robot.num_cables),
        nominal=robot,
    )
    result = cal.calibrate(robot, sim.measurements, spec)
    truth = sim.true_parameters[[index[p] for p in spec.parameters]]
    error = result.estimate - truth
    # the geometry did move by millimetres and the estimate found it
    assert np.abs(truth - result.nominal).max() > 1e-3
    assert np.abs(error).max() < 0.1 * np.abs(truth - result.nominal).max()
    return float(error @ np.linalg.solve(result.covariance, error)), result


@pytest.mark.parametrize("name", ["cogiro", "dual_stage"])
def test_round_trip_recovers_parameters_within_the_reported_covariance(name):
    robot = cablerobot.load_robot(name)
    spec = _spec(robot, name)
    plan = cal.plan_poses(robot, spec, 30)
    seeds = 4
    total = 0.0
    for seed in range(seeds):
        statistic, result = _round_trip_statistic(robot, spec, plan.poses, seed)
        total += statistic
        assert 0.5 < result.variance_factor < 1.6  # residuals consistent with the noise
    dof = seeds * len(spec.parameters)
    low, high = stats.chi2.ppf([0.001, 0.999], dof)
    assert low < total < high, (total, low, high)


def test_every_ground_anchor_shifted_together_is_reported_and_named():
    robot = cablerobot.load_robot("cogiro")
    spec = cal.parse_spec(
        '[parameters]\nground_anchors = "all"\nlength_offsets = "all"\n[noise]\nencoder = 2e-5\n',
        robot,
    )
    poses = cal.candidate_poses(robot, cal.PlanSettings(grid=3, angle=0.2))[::4]
    ident = cal.identifiability(robot, spec, poses)
    assert not ident.identifiable
    names = [c.name for c in ident.combinations]
    for axis in "xyz":
        assert any(f"world frame shifted along {axis}" in n for n in names), names
        assert any(f"world frame rotated about {axis}" in n for n in names), names
    assert len(ident.combinations) == 6
    # The names are true: shifting every anchor and every pose along x, or rotating them
    # together about z, leaves every predicted motor angle unchanged.
    values = dict(zip(cal.parameter_names(robot), cal.parameter_values(robot), strict=True))
    anchors = [p for p in spec.parameters if p.startswith("points.A")]
    moved = {p: values[p] + (0.01 if p.endswith(".x") else 0.0) for p in anchors}
    shifted = poses.copy()
    shifted[:, 0] += 0.01
    np.testing.assert_allclose(
        cal.predict_angles(robot, moved, shifted), cal.predict_angles(robot, {}, poses), atol=1e-9
    )
    a = 0.01
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    rotated_values = {}
    for label in {p.split(".")[1] for p in anchors}:
        x = np.array([values[f"points.{label}.{c}"] for c in "xyz"])
        for c, v in zip("xyz", Rz @ x, strict=True):
            rotated_values[f"points.{label}.{c}"] = v
    rotated = poses.copy()
    rotated[:, :3] = poses[:, :3] @ Rz.T
    rotated[:, 5] += a  # R' = Rz R: the yaw grows by a (zero roll and pitch ... in general)
    flat = np.abs(poses[:, 3:5]).max(axis=1) == 0  # exactly true for untilted poses
    np.testing.assert_allclose(
        cal.predict_angles(robot, rotated_values, rotated[flat]),
        cal.predict_angles(robot, {}, poses[flat]),
        atol=1e-9,
    )
    # The calibration refuses, naming the combination, and suggests six coordinates to hold.
    sim = cal.simulate_measurements(robot, poses, spec.noise, seed=1)
    with pytest.raises(CalibrationError, match="world frame shifted along x"):
        cal.calibrate(robot, sim.measurements, spec)
    assert len(ident.hold_suggestion) == 6
    held = cal.parse_spec(
        '[parameters]\nground_anchors = "all"\nlength_offsets = "all"\nhold = '
        + json.dumps(list(ident.hold_suggestion))
        + "\n",
        robot,
    )
    assert cal.identifiability(robot, held, poses).identifiable


def test_the_common_scale_is_named_when_radii_and_every_point_are_free():
    robot = cablerobot.load_robot("cogiro")
    text = (
        '[parameters]\nground_anchors = "all"\nbody_points = "all"\nlength_offsets = "all"\n'
        'drum_radii = "all"\n'
    )
    spec = cal.parse_spec(text, robot)
    poses = cal.candidate_poses(robot, cal.PlanSettings(grid=3, angle=0.2))[::3]
    ident = cal.identifiability(robot, spec, poses)
    names = [c.name for c in ident.combinations]
    assert any("common scale" in n for n in names), names
    assert any("body P's frame rotated about its z" in n for n in names), names
    assert len(names) == 13  # world frame 6, platform frame 6, scale 1
    # True: scaling every point, pose, encoder-zero length and drum radius by 1 % leaves the
    # motor angles unchanged.
    s = 1.01
    values = dict(zip(cal.parameter_names(robot), cal.parameter_values(robot), strict=True))
    home = robot.cable_lengths(robot.home)
    scaled = {p: v * s for p, v in values.items() if not p.endswith("length_offset")}
    for c, l0 in zip(robot.cable_names, home, strict=True):
        scaled[f"cables.{c}.length_offset"] = (s - 1.0) * l0
    big = poses.copy()
    big[:, :3] *= s
    np.testing.assert_allclose(
        cal.predict_angles(robot, scaled, big), cal.predict_angles(robot, {}, poses), atol=1e-9
    )


def test_dual_stage_without_a_tracker_is_reported():
    robot = cablerobot.load_robot("dual_stage")
    spec = cal.parse_spec('[parameters]\nground_anchors = "all"\n', robot)
    ident = cal.identifiability(robot, spec, np.array([robot.home, _pose(robot)]))
    assert not ident.identifiable and ident.min_poses is None
    assert "12 equations for 12 unknown coordinates" in ident.combinations[0].name


@pytest.mark.parametrize("name", ["cogiro", "dual_stage"])
def test_planned_poses_are_better_conditioned_than_random_ones(name):
    robot = cablerobot.load_robot(name)
    spec = _spec(robot, name)
    candidates = cal.candidate_poses(robot, spec.plan)
    count = 25
    plan = cal.plan_poses(robot, spec, count, candidates)
    rng = np.random.default_rng(7)
    random_sigma = [
        cal.identifiability(
            robot, spec, candidates[rng.choice(len(candidates), count, replace=False)]
        ).singular_values[-1]
        for _ in range(8)
    ]
    assert plan.identifiability.identifiable
    # independent of the planner's bookkeeping: recomputed from the poses it returned
    planned = cal.identifiability(robot, spec, plan.poses).singular_values[-1]
    assert planned == pytest.approx(plan.sigma_min, rel=1e-9)
    assert planned > max(random_sigma), (planned, random_sigma)
    # every planned pose is statically feasible (tensions within limits)
    for X in plan.poses:
        T = robot.static_tensions(X)
        assert T.min() >= robot.core.limits.min_tension - 1e-9
    assert plan.first_full_rank is not None and plan.first_full_rank >= (
        plan.identifiability.min_poses or 0
    )


def test_path_accuracy_before_matches_the_truth():
    """The nominal model's error along the path computed from the calibrated robot agrees
    with the same error computed from the true robot within the predicted uncertainty."""
    robot = cablerobot.load_robot("dual_stage")
    spec = _spec(robot, "dual_stage")
    plan = cal.plan_poses(robot, spec, 20)
    _, result = _round_trip_statistic(robot, spec, plan.poses, 11)
    accuracy = cal.path_accuracy(robot, result, spec, samples=21)
    rng = np.random.default_rng(1000 + 11)
    index = _index(robot)
    values = cal.parameter_values(robot)
    truth = {
        p: values[index[p]] + rng.normal(0.0, 0.003) for p in spec.parameters if "points." in p
    }
    offsets = rng.normal(0.0, 0.003, robot.num_cables)
    true_robot = cal.robot_with(robot, truth)
    l0 = np.asarray(true_robot.cable_lengths(true_robot.home)) + offsets
    truth.update(
        {
            f"cables.{c}.length_offset": v
            for c, v in zip(robot.cable_names, l0 - robot.cable_lengths(robot.home), strict=True)
        }
    )
    true_result = dataclasses.replace(
        result, estimate=np.array([truth[p] for p in result.parameters])
    )
    true_accuracy = cal.path_accuracy(robot, true_result, spec, samples=21)
    assert accuracy.before.max() > 1e-3  # millimetres of error before calibration
    assert np.abs(accuracy.before - true_accuracy.before).max() < 5 * accuracy.after.max() + 1e-6


def _cli(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def test_cli_plan_simulate_calibrate(tmp_path):
    params = str(EXAMPLES / "dual_stage.toml")
    poses = str(tmp_path / "poses.csv")
    code, out, err = _cli(
        "calibrate", "plan", "dual_stage", "--params", params, "--poses", "20", "--out", poses
    )
    assert code == 0, err
    assert "smallest singular value: planned" in out
    robot = cablerobot.load_robot("dual_stage")
    values = dict(zip(cal.parameter_names(robot), cal.parameter_values(robot), strict=True))
    moved = {"points.A1.x": values["points.A1.x"] + 0.003, "points.C2.z": 0.002}
    true_file = tmp_path / "true.toml"
    true_file.write_text(cal._robot_toml_with(robot, moved))
    data = str(tmp_path / "data.csv")
    code, _, err = _cli(
        "calibrate", "simulate", str(true_file), "--nominal", "dual_stage", "--poses", poses,
        "--params", params, "--seed", "2", "--out", data,
    )  # fmt: skip
    assert code == 0, err
    out_file = str(tmp_path / "calibrated.toml")
    report = str(tmp_path / "report.json")
    code, out, err = _cli(
        "calibrate", "dual_stage", data, "--params", params, "--out", out_file, "--report", report
    )
    assert code == 0, err
    calibrated = cablerobot.load_robot(out_file)
    got = dict(zip(cal.parameter_names(calibrated), cal.parameter_values(calibrated), strict=True))
    assert abs(got["points.A1.x"] - moved["points.A1.x"]) < 2e-4
    assert abs(got["points.C2.z"] - 0.002) < 2e-4
    rep = json.loads(pathlib.Path(report).read_text())
    assert len(rep["angle_residuals"]) == 20 and len(rep["angle_residuals"][0]) == 12
    assert "along the paper's path" in out


def test_inputs_and_results_pickle():
    import pickle

    robot = cablerobot.load_robot("dual_stage")
    spec = _spec(robot, "dual_stage")
    plan = cal.plan_poses(robot, spec, 8)
    sim = cal.simulate_measurements(robot, plan.poses, spec.noise, seed=4, tracker=spec.tracker)
    result = cal.calibrate(robot, sim.measurements, spec)
    for value in (spec, sim.measurements, result, plan):
        again = pickle.loads(pickle.dumps(value))
        assert type(again) is type(value)
    assert pickle.loads(pickle.dumps(spec)) == spec
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(result)).estimate, result.estimate)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.chi2 = 0.0  # type: ignore[misc]
