"""Robot files through the Python API: the one C++ parser, every bad-file case raising
RobotFileError (a ValueError) whose message names the file, line, field, expectation and
what came."""

from __future__ import annotations

from pathlib import Path

import cablerobot
import numpy as np
import pytest
from cablerobot import Robot, RobotFileError

# A small valid robot using every feature of the format, shared with the C++ suite.
BASE = (Path(__file__).parents[1] / "cpp" / "data" / "demo_robot.toml").read_text()

MOTOR = (
    "[motor]\ndrum_radius = 0.02\nrotor_inertia = 0.001\ndamping = 0.02\n"
    "stall_torque = 0.5\nfree_speed = 40.0\n"
)


def replaced(old, new, text=BASE):
    assert old in text, old
    return text.replace(old, new, 1)


def test_valid_file_round_trip(tmp_path):
    path = tmp_path / "demo.toml"
    path.write_text(BASE)
    robot = cablerobot.load_robot(path)
    assert robot.name == "demo" and robot.source == str(path)
    assert robot.description == "two bodies"
    assert robot.toml == BASE
    assert robot.body_names == ["B", "C"]
    assert robot.cable_names == ["one", "two", "three"]
    assert robot.cable_routes[1] == ["A2", "Ctop", "B2"]
    assert [m["drum_radius"] for m in robot.motors] == [0.02, 0.01, 0.02]
    assert robot.motors[1]["rotor_inertia"] == 0.001
    assert robot.limits == {
        "min_tension": 1.5,
        "min_cable_distance": 0.002,
        "max_tracking_error": 0.002,
    }
    assert robot.end_effector == 1
    np.testing.assert_allclose(robot.gravity, [0, 0, -9.8])
    np.testing.assert_allclose(robot.home[6:], [0.01, 0.0, -0.5, 0.0, 0.1, 0.0])
    np.testing.assert_allclose(robot.body_inertias[1][0, 1], 0.0005)
    np.testing.assert_allclose(robot.core.payload_inertia_per_kg, np.diag([0.01, 0.01, 0.02]))
    # ring geometry: A2 at 120 deg on the unit circle, B2 at 150 deg on r = 0.1, z = 0.01
    points = robot.cable_points(np.zeros(12))
    np.testing.assert_allclose(
        points[1][0], [np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3), 0], atol=1e-15
    )
    np.testing.assert_allclose(
        points[1][2],
        [0.1 * np.cos(np.radians(150)), 0.1 * np.sin(np.radians(150)), 0.01],
        atol=1e-15,
    )


def test_builtin_toml_is_a_valid_starting_point():
    text = cablerobot.builtin_robot_toml("dual_stage")
    robot = Robot.from_toml(text, "copy")
    np.testing.assert_array_equal(
        robot.static_tensions(robot.home),
        cablerobot.load_robot("dual_stage").static_tensions(robot.home),
    )
    with pytest.raises(ValueError, match="no built-in robot 'triple'"):
        cablerobot.builtin_robot_toml("triple")


def test_file_not_found_and_directory(tmp_path):
    with pytest.raises(RobotFileError, match="'missing.toml' is neither a built-in robot"):
        cablerobot.load_robot("missing.toml")
    with pytest.raises(RobotFileError, match="cannot read the robot file \\(it is a directory\\)"):
        cablerobot.load_robot(tmp_path)


def test_syntax_error_names_file_and_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text(replaced("mass = 0.5", "mass = = 0.5"))
    with pytest.raises(RobotFileError, match=r"broken\.toml:7:\d+: TOML syntax error"):
        cablerobot.load_robot(path)


CASES = [
    # (description, old, new, expected message fragment)
    (
        "unknown top-level key",
        "[limits]",
        "[limitz]",
        "limitz: unknown key; did you mean 'limits'?",
    ),
    (
        "unknown body key",
        "mass = 0.5",
        "mas = 0.5",
        "my.toml:7: bodies 'B'.mas: unknown key; did you mean 'mass'? (allowed here: name, mass, inertia, home, com, dofs)",
    ),
    ("unknown motor key", "damping = 0.02", "dampling = 0.02", "motor.dampling: unknown key"),
    (
        "missing field",
        "mass = 0.5\n",
        "",
        "my.toml:5: bodies 'B'.mass: missing (expected a positive number (kg))",
    ),
    ("missing name", 'name = "demo"\n', "", "name: missing"),
    (
        "wrong type",
        "mass = 0.5",
        'mass = "heavy"',
        "bodies 'B'.mass: expected a positive number (kg), got the string \"heavy\"",
    ),
    (
        "wrong type route",
        'route = ["A3", "B3"]',
        'route = "A3 B3"',
        "cables 'three'.route: expected an array of at least two point names, got the string \"A3 B3\"",
    ),
    (
        "negative mass",
        "mass = 0.5",
        "mass = -0.5",
        "my.toml:7: bodies 'B'.mass: expected a positive number (kg), got -0.5",
    ),
    (
        "zero mass",
        "mass = 2",
        "mass = 0",
        "bodies 'C'.mass: expected a positive number (kg), got 0",
    ),
    (
        "nan",
        "mass = 0.5",
        "mass = nan",
        "bodies 'B'.mass: expected a finite number, got the number nan",
    ),
    (
        "inf",
        "radius = 0.1",
        "radius = inf",
        "rings[1].radius: expected a finite number, got the number inf",
    ),
    (
        "nan in vector",
        "position = [0.0, 0.0, 0.05]",
        "position = [0.0, nan, 0.05]",
        "points 'Ctop'.position[1]: expected a finite number",
    ),
    (
        "inertia not symmetric",
        "inertia = [0.001, 0.001, 0.0015]",
        "inertia = [[0.001, 0.0002, 0.0], [0.0, 0.001, 0.0], [0.0, 0.0, 0.0015]]",
        "bodies 'B'.inertia: expected a symmetric matrix",
    ),
    (
        "inertia not positive definite",
        "inertia = [0.001, 0.001, 0.0015]",
        "inertia = [[0.001, 0.002, 0.0], [0.002, 0.001, 0.0], [0.0, 0.0, 0.0015]]",
        "bodies 'B'.inertia: expected a symmetric positive definite inertia, got principal moments -0.001",
    ),
    (
        "inertia negative moment",
        "inertia = [0.001, 0.001, 0.0015]",
        "inertia = [0.001, -0.001, 0.0015]",
        "bodies 'B'.inertia[1]: expected a positive number (kg m^2), got -0.001",
    ),
    (
        "inertia not physical",
        "inertia = [0.001, 0.001, 0.0015]",
        "inertia = [0.001, 0.001, 0.003]",
        "expected principal moments obeying the triangle inequality",
    ),
    (
        "inertia shape",
        "inertia = [0.001, 0.001, 0.0015]",
        "inertia = [0.001, 0.001]",
        "bodies 'B'.inertia: expected 3 numbers (the diagonal) or a 3x3 array",
    ),
    (
        "unknown body",
        'body = "B"\nprefix',
        'body = "D"\nprefix',
        "rings[1].body: unknown body 'D' (known bodies: ground, B, C)",
    ),
    (
        "unknown payload body",
        'body = "C"\ninertia_per_kg',
        'body = "E"\ninertia_per_kg',
        "payload.body: unknown body 'E'",
    ),
    (
        "unknown point",
        'route = ["A3", "B3"]',
        'route = ["A3", "B7"]',
        "cables 'three'.route[1]: unknown point 'B7'; did you mean",
    ),
    (
        "one waypoint",
        'route = ["A3", "B3"]',
        'route = ["A3"]',
        "cables 'three'.route: expected at least two waypoints",
    ),
    (
        "not starting on the ground",
        'route = ["A3", "B3"]',
        'route = ["B3", "A3"]',
        "cables 'three'.route[0]: expected the first waypoint on the ground (the winch), got 'B3' on body 'B'",
    ),
    (
        "zero-length segment",
        'route = ["A3", "B3"]',
        'route = ["A3", "B3", "B3"]',
        "cables 'three'.route[2]: expected a point other than the previous waypoint",
    ),
    (
        "touches no body",
        'route = ["A3", "B3"]',
        'route = ["A3", "A1"]',
        "expected a route through at least one point on a moving body",
    ),
    (
        "duplicate cable",
        'name = "three"',
        'name = "one"',
        "cables 'one'.name: cable 'one' is defined twice",
    ),
    (
        "duplicate point",
        'name = "Ctop"',
        'name = "A2"',
        "point 'A2' is defined twice (first at line",
    ),
    (
        "home size",
        "home = [0.0, 0.0, -0.2, 0.0, 0.0, 0.0]",
        "home = [0.0, 0.0, -0.2]",
        "bodies 'B'.home: expected an array of 6 numbers",
    ),
    (
        "gimbal lock home",
        "home = [0.0, 0.0, -0.2, 0.0, 0.0, 0.0]",
        "home = [0.0, 0.0, -0.2, 0.0, 1.5707963267948966, 0.0]",
        "bodies 'B'.home[4]: expected a pitch theta away from +-pi/2",
    ),
    (
        "bad motor",
        "drum_radius = 0.02",
        "drum_radius = 0.0",
        "motor.drum_radius: expected a positive number (m), got 0",
    ),
    (
        "bad motor override",
        "[cables.motor]\ndrum_radius = 0.01",
        "[cables.motor]\ndrum_radius = -0.01",
        "cables 'two'.motor.drum_radius: expected a positive number (m), got -0.01",
    ),
    (
        "no motor at all",
        MOTOR,
        "",
        "cables 'one'.motor: missing (expected a [cables.motor] table or a default [motor] table)",
    ),
    (
        "negative limit",
        "min_tension = 1.5",
        "min_tension = -1.5",
        "limits.min_tension: expected a number >= 0 (N), got -1.5",
    ),
    (
        "payload on the ground",
        'body = "C"\ninertia_per_kg',
        'body = "ground"\ninertia_per_kg',
        "payload.body: expected a moving body",
    ),
    (
        "ring count",
        "count = 3\nradius = 1.0",
        "count = 0\nradius = 1.0",
        "rings[0].count: expected an integer from 1 to 1024, got the integer 0",
    ),
]


@pytest.mark.parametrize("label, old, new, message", CASES, ids=[c[0] for c in CASES])
def test_bad_file(label, old, new, message, tmp_path):
    text = replaced(old, new)
    with pytest.raises(RobotFileError) as info:
        Robot.from_toml(text, "my.toml")
    assert message in str(info.value)
    assert str(info.value).startswith("my.toml")
    # the same through a file on disk, named by its path
    path = tmp_path / "my.toml"
    path.write_text(text)
    with pytest.raises(ValueError) as again:
        cablerobot.load_robot(path)
    assert str(again.value).startswith(str(path))
    assert message.replace("my.toml", str(path)) in str(again.value)


def test_no_bodies():
    with pytest.raises(
        RobotFileError,
        match=r"<string>:1: bodies: missing \(expected at least one \[\[bodies\]\] table\)",
    ):
        Robot.from_toml('name = "x"\n')


def test_robot_without_cables_is_allowed():
    robot = Robot.from_toml(
        'name = "free"\n[[bodies]]\nname = "F"\nmass = 1.0\ninertia = [1.0, 1.0, 1.0]\n', "free"
    )
    assert robot.num_cables == 0 and robot.num_coordinates == 6
    np.testing.assert_allclose(
        robot.forward_dynamics_tensions(np.zeros(6), np.zeros(6), []), [0, 0, -9.81, 0, 0, 0]
    )
    assert robot.wrench_condition_number(np.zeros(6)) == np.inf
