"""Pulleys through the Python API (docs/pulleys.md): the robot file's [[pulleys]] reach the
model (lengths against a geometric construction made here, the Jacobian against finite
differences), a pose without a solution raises cablerobot.PulleyPoseError, pickling keeps the
pulleys, and a robot without pulleys is the built-in one. The C++ tests
(tests/cpp/model/test_robot_pulley.cpp) hold the exhaustive checks."""

from __future__ import annotations

import pickle

import cablerobot
import numpy as np
import pytest

DUAL = cablerobot.builtin_robot_toml("dual_stage")
RADIUS = 0.025


def _with_pulleys(radius: float = RADIUS) -> cablerobot.Robot:
    names = cablerobot.load_robot("dual_stage").cable_names
    text = DUAL + "".join(
        f'\n[[pulleys]]\ncable = "{name}"\nradius = {radius}\naxis = [0, 0, {1 if k % 2 else -1}]\n'
        for k, name in enumerate(names)
    )
    return cablerobot.Robot.from_toml(text, "pulleys.toml")


def _tangent_length(A: np.ndarray, axis: np.ndarray, r: float, p: np.ndarray) -> float:
    """Arc plus free length by the tangent construction in the pulley's plane (x along u, away
    from the axis towards p; y along the axis): the centre is at (r, 0), A at its angle pi, and
    the cable, running along +y at A, wraps clockwise to the angle t of the tangent point T
    (relative to the centre) from which it runs straight to p, T x (p - T) < 0 (clockwise)."""
    q = p - A
    y = q @ axis
    rho = np.linalg.norm(q - y * axis)
    P = np.array([rho - r, y])  # p relative to the centre
    d = np.linalg.norm(P)
    base, half = np.arctan2(P[1], P[0]), np.arccos(r / d)
    lengths = []
    for t in (base + half, base - half):
        T = r * np.array([np.cos(t), np.sin(t)])
        D = P - T
        if T[0] * D[1] - T[1] * D[0] < 0:
            lengths.append(r * np.mod(np.pi - t, 2 * np.pi) + np.linalg.norm(D))
    assert len(lengths) == 1
    return float(lengths[0])


def test_pulleys_reach_the_model():
    robot = _with_pulleys()
    point = cablerobot.load_robot("dual_stage")
    pulleys = robot.cable_pulleys
    assert len(pulleys) == robot.num_cables
    assert all(p is not None and p["radius"] == RADIUS for p in pulleys)
    np.testing.assert_array_equal(pulleys[0]["axis"], [0.0, 0.0, -1.0])
    assert point.cable_pulleys == [None] * point.num_cables
    X = robot.home + 0.01 * np.sin(np.arange(robot.num_coordinates))
    lengths = robot.cable_lengths(X)
    routes = robot.cable_points(X)
    for k, route in enumerate(routes):
        axis = pulleys[k]["axis"]
        expected = _tangent_length(route[0], axis, RADIUS, route[1]) + sum(
            np.linalg.norm(route[i + 1] - route[i]) for i in range(1, len(route) - 1)
        )
        assert lengths[k] == pytest.approx(expected, abs=1e-12)
    assert np.abs(lengths - point.cable_lengths(X)).max() > 0.1 * RADIUS
    L = robot.cable_jacobian(X)
    eps = 1e-6
    fd = np.column_stack(
        [
            (robot.cable_lengths(X + eps * e) - robot.cable_lengths(X - eps * e)) / (2 * eps)
            for e in np.eye(robot.num_coordinates)
        ]
    )
    np.testing.assert_allclose(L, fd, atol=1e-8)


def test_pose_without_solution_raises_pulley_pose_error():
    text = DUAL + '\n[[pulleys]]\ncable = "{}"\nradius = 5\naxis = [0, 0, 1]\n'.format(
        cablerobot.load_robot("dual_stage").cable_names[0]
    )
    robot = cablerobot.Robot.from_toml(text)
    with pytest.raises(cablerobot.PulleyPoseError, match=r"pulley circle"):
        robot.static_tensions(robot.home)
    assert issubclass(cablerobot.PulleyPoseError, RuntimeError)
    assert cablerobot.errors.PulleyPoseError is cablerobot.PulleyPoseError


def test_pickling_keeps_the_pulleys():
    robot = _with_pulleys()
    again = pickle.loads(pickle.dumps(robot))
    assert again.cable_pulleys[3]["radius"] == RADIUS
    np.testing.assert_array_equal(again.cable_lengths(again.home), robot.cable_lengths(robot.home))


def test_variants_and_the_point_models_length_error():
    from cablerobot.pulleys import length_error_table, length_errors, pulley_variant

    for name in ("dual_stage", "cogiro"):
        robot = pulley_variant(name, 0.01)
        assert all(p["radius"] == 0.01 for p in robot.cable_pulleys)
        for pulley, route in zip(robot.cable_pulleys, robot.cable_points(robot.home), strict=True):
            assert abs(pulley["axis"][2]) < 1e-15  # horizontal, towards the frame's centre
            assert pulley["axis"] @ route[0] < -0.99 * np.hypot(route[0][0], route[0][1])
    small = length_errors("dual_stage", 0.01, samples=41)
    large = length_errors("dual_stage", 0.025, samples=41)
    # independent of the model: the difference is positive, below the arc r pi, and an offset
    # can only reduce it; larger pulleys, larger errors
    assert 0 < small.offset <= small.raw < 0.01 * np.pi
    assert large.raw > small.raw and large.offset > small.offset
    table = length_error_table(robots=("dual_stage",), radii=(0.01,))
    assert table.splitlines()[2].startswith("| dual_stage | 10 mm |")


def test_pulley_errors_command_updates_only_its_block(tmp_path, capsys):
    from cablerobot.cli import main

    doc = tmp_path / "doc.md"
    doc.write_text(
        "before\n<!-- pulley-errors: begin (written by `cablerobot pulley-errors --update`) -->\n"
        "old\n<!-- pulley-errors: end -->\nafter\n",
        encoding="utf-8",
    )
    assert main(["pulley-errors", "--update", str(doc)]) == 0
    text = doc.read_text(encoding="utf-8")
    assert text.startswith("before\n") and text.endswith("<!-- pulley-errors: end -->\nafter\n")
    assert "old" not in text and "| cogiro | 25 mm |" in text
    assert "| dual_stage | 10 mm |" in capsys.readouterr().out
    bad = tmp_path / "bad.md"
    bad.write_text("no markers\n", encoding="utf-8")
    assert main(["pulley-errors", "--update", str(bad)]) == 2
    assert bad.read_text(encoding="utf-8") == "no markers\n"


def _route_length(P: np.ndarray, C: np.ndarray, N: np.ndarray, r: float) -> float:
    """P -> around the pulley (C, r) -> N, made here: in the plane of the three points the
    tangent points are at angle acos(r/d) from each neighbour's direction, on the side away
    from the other; the wrap is the rest of the full turn."""
    a, b = P - C, N - C
    d1, d2 = np.linalg.norm(a), np.linalg.norm(b)
    phi = np.arccos(np.clip(a @ b / (d1 * d2), -1, 1))
    wrap = 2 * np.pi - phi - np.arccos(r / d1) - np.arccos(r / d2)
    return float(np.sqrt(d1**2 - r**2) + np.sqrt(d2**2 - r**2) + r * wrap)


def test_pulleys_on_a_moving_body_reach_the_model():
    from cablerobot.pulleys import pulley_variant

    robot = pulley_variant("dual_stage", RADIUS, on_bodies=True)
    point = cablerobot.load_robot("dual_stage")
    routes = robot.cable_route_pulleys
    assert [len(r) for r in routes] == [0] * 6 + [1] * 6
    assert routes[6] == [{"waypoint": 1, "radius": RADIUS}]
    assert robot.cable_pulleys[6] is None and robot.cable_pulleys[0] is not None
    X = point.home + np.r_[0.01, -0.02, 0.01, 0.1, -0.05, 0.2, 0.02, 0.01, -0.01, -0.1, 0.1, 0.3]
    lengths = robot.cable_lengths(X)
    pts = point.cable_points(X)
    for k in range(6, 12):
        assert abs(lengths[k] - _route_length(*pts[k], RADIUS)) < 1e-12
    L = robot.cable_jacobian(X)
    fd = np.column_stack(
        [
            (robot.cable_lengths(X + 1e-6 * e) - robot.cable_lengths(X - 1e-6 * e)) / 2e-6
            for e in np.eye(12)
        ]
    )
    np.testing.assert_allclose(L, fd, atol=1e-7)
    # the free segments end on the pulley circles, and the states name the pulleys
    segments = robot.free_segments(X)
    assert segments[7].shape == (2, 2, 3)
    centre = pts[7][1]
    for T in (segments[7][0][1], segments[7][1][0]):
        assert abs(np.linalg.norm(T - centre) - RADIUS) < 1e-14
    states = robot.pulley_states(X, np.zeros(12))
    inner = [s for s in states if s["waypoint"] == 1]
    assert len(inner) == 6 and all(np.isnan(s["swivel"]) for s in inner)
    np.testing.assert_allclose(inner[1]["in_point"], segments[7][0][1], atol=1e-15)
    assert pickle.loads(pickle.dumps(robot)).cable_route_pulleys == routes


def test_study_table_reads_its_rows():
    from cablerobot.pulleys import StudyRow, pulley_study_table

    row = StudyRow("dual_stage", True, 0.01, 1e-3, 2e-4, 2.5, 2.4, 1e-5, 3e-5, 1.5e-5)
    table = pulley_study_table([row])
    assert "| dual_stage | on C (cables 7-12), winches (1-6) | 10 mm |" in table
    assert "1.000 / 0.200 mm" in table and "2.500 -> 2.400 kg (-0.100)" in table
    assert "10.0 / 30.0 / 15.0 um" in table


def test_pulley_study_command_writes_its_block(tmp_path, capsys, monkeypatch):
    from cablerobot import pulleys
    from cablerobot.cli import main

    row = pulleys.StudyRow("cogiro", False, 0.025, 1e-3, 2e-4, 100.0, 100.0, 1e-6, 2e-4, 3e-5)
    row = pulleys.StudyRow(**{**row.__dict__, "dlcc_point_status": "feasible_at_max"})
    monkeypatch.setattr(pulleys, "pulley_study", lambda progress=None: [row])
    doc = tmp_path / "doc.md"
    doc.write_text(f"a\n{pulleys.STUDY_BEGIN}\nold\n{pulleys.STUDY_END}\nb\n", encoding="utf-8")
    assert main(["pulley-study", "--update", str(doc)]) == 0
    text = doc.read_text(encoding="utf-8")
    assert "old" not in text and text.endswith(f"{pulleys.STUDY_END}\nb\n")
    assert "| cogiro | at the winches | 25 mm |" in text and ">= 100.000 -> 100.000 kg" in text
    bad = tmp_path / "bad.md"
    bad.write_text("no markers\n", encoding="utf-8")
    assert main(["pulley-study", "--update", str(bad)]) == 2
    capsys.readouterr()


def test_a_point_model_controller_on_a_pulley_plant_tracks_worse():
    # The study's tracking measure on one case: the SDRE with the plant's own (pulley) model
    # tracks the paper's path far better than with the point model, and integral action
    # recovers most of the difference.
    from cablerobot.controllers import SDRE, IntegralAction
    from cablerobot.pulleys import _max_position_error, pulley_variant, variant_path

    plant = pulley_variant("dual_stage", 0.025, on_bodies=True)
    point = cablerobot.load_robot("dual_stage")
    path = variant_path("dual_stage")
    matched = _max_position_error(plant, plant, path, SDRE())
    with_point = _max_position_error(plant, point, path, SDRE())
    with_integral = _max_position_error(plant, point, path, SDRE(integral=IntegralAction()))
    assert with_point > 10 * matched
    assert with_integral < 0.5 * with_point
