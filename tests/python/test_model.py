"""Model layer through the Python API, each quantity against an independent computation
(numpy geometry, central finite differences, energy conservation)."""

from __future__ import annotations

import pickle

import cablerobot
import numpy as np
import pytest
from cablerobot import Robot, RobotFileError


def rotation(a):
    """R = Rz(phi) Ry(theta) Rx(psi), written out from elementary rotations."""
    psi, theta, phi = a
    rx = np.array([[1, 0, 0], [0, np.cos(psi), -np.sin(psi)], [0, np.sin(psi), np.cos(psi)]])
    ry = np.array(
        [[np.cos(theta), 0, np.sin(theta)], [0, 1, 0], [-np.sin(theta), 0, np.cos(theta)]]
    )
    rz = np.array([[np.cos(phi), -np.sin(phi), 0], [np.sin(phi), np.cos(phi), 0], [0, 0, 1]])
    return rz @ ry @ rx


def omega_matrix(a):
    psi, theta, _ = a
    return np.array(
        [
            [1, 0, -np.sin(theta)],
            [0, np.cos(psi), np.sin(psi) * np.cos(theta)],
            [0, -np.sin(psi), np.cos(psi) * np.cos(theta)],
        ]
    )


def ring(radius, start, step, count):
    angles = np.radians(start + step * np.arange(count))
    return np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(count)], axis=1)


# The paper's geometry, written out here independently of the robot file.
A = ring(0.68, 90, 120, 3)
B = ring(0.05, 90, 60, 6)
C = ring(0.098, 150, 120, 3)
DUAL_ROUTES = [
    [("A", 1), ("B", 2)],
    [("A", 2), ("B", 2)],
    [("A", 2), ("B", 4)],
    [("A", 3), ("B", 4)],
    [("A", 3), ("B", 6)],
    [("A", 1), ("B", 6)],
    [("A", 1), ("C", 1), ("B", 3)],
    [("A", 2), ("C", 1), ("B", 1)],
    [("A", 2), ("C", 2), ("B", 3)],
    [("A", 3), ("C", 2), ("B", 5)],
    [("A", 3), ("C", 3), ("B", 5)],
    [("A", 1), ("C", 3), ("B", 1)],
]
SINGLE_ROUTES = [
    [("A", 1), ("C", 1)],
    [("A", 2), ("C", 1)],
    [("A", 2), ("C", 2)],
    [("A", 3), ("C", 2)],
    [("A", 3), ("C", 3)],
    [("A", 1), ("C", 3)],
]


def geometry(name):
    """(routes, body index of each ring) of a built-in robot."""
    if name == "dual_stage":
        return DUAL_ROUTES, {"B": 0, "C": 1}
    return SINGLE_ROUTES, {"C": 0}


def waypoint(name, X, ring_name, index):
    """World position and (body, body-frame position) of a waypoint."""
    routes, bodies = geometry(name)
    local = {"A": A, "B": B, "C": C}[ring_name][index - 1]
    if ring_name == "A":
        return local, None, local
    b = bodies[ring_name]
    return X[6 * b : 6 * b + 3] + rotation(X[6 * b + 3 : 6 * b + 6]) @ local, b, local


def reference_lengths(name, X):
    routes, _ = geometry(name)
    lengths = []
    for route in routes:
        pts = [waypoint(name, X, *w)[0] for w in route]
        lengths.append(sum(np.linalg.norm(pts[i + 1] - pts[i]) for i in range(len(pts) - 1)))
    return np.array(lengths)


def reference_wrench(name, X, T):
    """Sum over waypoints of cable forces and world moments, mapped by P^T R^T."""
    routes, bodies = geometry(name)
    nb = len(bodies)
    force = np.zeros((nb, 3))
    moment = np.zeros((nb, 3))
    for k, route in enumerate(routes):
        pts = [waypoint(name, X, *w) for w in route]
        for i, (x, b, local) in enumerate(pts):
            if b is None:
                continue
            F = np.zeros(3)
            if i > 0:
                d = pts[i - 1][0] - x
                F += d / np.linalg.norm(d)
            if i + 1 < len(pts):
                d = pts[i + 1][0] - x
                F += d / np.linalg.norm(d)
            F *= T[k]
            force[b] += F
            moment[b] += np.cross(rotation(X[6 * b + 3 : 6 * b + 6]) @ local, F)
    Q = np.zeros(6 * nb)
    for b in range(nb):
        a = X[6 * b + 3 : 6 * b + 6]
        Q[6 * b : 6 * b + 3] = force[b]
        Q[6 * b + 3 : 6 * b + 6] = omega_matrix(a).T @ rotation(a).T @ moment[b]
    return Q


def random_pose(robot, rng, pos=0.02, ang=0.3):
    X = robot.home.copy()
    for b in range(robot.num_bodies):
        X[6 * b : 6 * b + 3] += rng.uniform(-pos, pos, 3)
        X[6 * b + 3 : 6 * b + 6] += rng.uniform(-ang, ang, 3)
    return X


ROBOTS = ["dual_stage", "single_stage"]


@pytest.fixture(params=ROBOTS)
def name(request):
    return request.param


def test_builtin_robots():
    assert cablerobot.builtin_robot_names() == [
        "camera4",
        "cogiro",
        "dual_stage",
        "planar4",
        "single_stage",
    ]
    dual = cablerobot.load_robot("dual_stage")
    assert (dual.num_bodies, dual.num_coordinates, dual.num_cables) == (2, 12, 12)
    assert dual.body_names == ["B", "C"]
    assert dual.cable_names[:2] == ["q1", "q2"] and dual.cable_names[7] == "v2w6"
    assert dual.cable_routes[7] == ["A2", "C1", "B1"]
    assert dual.end_effector == 1 and dual.payload_body == 1
    np.testing.assert_allclose(dual.home, [0, 0, -0.2, 0, 0, 0, 0, 0, -0.45, 0, 0, 0])
    assert dual.limits == {
        "min_tension": 0.0,
        "min_cable_distance": 0.002,
        "max_tracking_error": 0.001,
    }
    assert dual.motors[0] == {
        "drum_radius": 0.015,
        "rotor_inertia": 0.0008,
        "damping": 0.01,
        "stall_torque": 0.3,
        "free_speed": 30.0,
    }
    assert dual.body_masses == [0.1, 1.09]
    np.testing.assert_allclose(dual.body_inertias[1], np.diag([0.0018, 0.0018, 0.0036]))
    single = cablerobot.load_robot("single_stage")
    assert (single.num_bodies, single.num_coordinates, single.num_cables) == (1, 6, 6)


def test_lengths_and_points(name):
    robot = cablerobot.load_robot(name)
    rng = np.random.default_rng(1)
    routes, _ = geometry(name)
    for _ in range(5):
        X = random_pose(robot, rng)
        np.testing.assert_allclose(robot.cable_lengths(X), reference_lengths(name, X), atol=1e-13)
        points = robot.cable_points(X)
        assert len(points) == robot.num_cables
        for k, route in enumerate(routes):
            assert points[k].shape == (len(route), 3)
            expected = np.array([waypoint(name, X, *w)[0] for w in route])
            np.testing.assert_allclose(points[k], expected, atol=1e-14)


def test_jacobian_against_central_differences(name):
    robot = cablerobot.load_robot(name)
    rng = np.random.default_rng(2)
    eps = 1e-6
    n = robot.num_coordinates
    for _ in range(5):
        X = random_pose(robot, rng)
        fd = np.empty((robot.num_cables, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = eps
            fd[:, j] = (reference_lengths(name, X + e) - reference_lengths(name, X - e)) / (2 * eps)
        np.testing.assert_allclose(robot.cable_jacobian(X), fd, atol=1e-8)


def test_jacobian_rate_against_central_differences(name):
    robot = cablerobot.load_robot(name)
    rng = np.random.default_rng(3)
    eps = 1e-6
    for _ in range(5):
        X = random_pose(robot, rng)
        Xd = rng.uniform(-0.8, 0.8, robot.num_coordinates)
        fd = (robot.cable_jacobian(X + eps * Xd) - robot.cable_jacobian(X - eps * Xd)) / (2 * eps)
        Ldot = robot.cable_jacobian_rate(X, Xd)
        np.testing.assert_allclose(Ldot, fd, atol=1e-7)
        # L' X' is the second derivative of the lengths along the motion.
        h = 1e-4
        second = (
            reference_lengths(name, X + h * Xd)
            - 2 * reference_lengths(name, X)
            + reference_lengths(name, X - h * Xd)
        ) / h**2
        np.testing.assert_allclose(Ldot @ Xd, second, atol=1e-5)
        # motor speeds: beta' = -l'/r
        rate = (reference_lengths(name, X + eps * Xd) - reference_lengths(name, X - eps * Xd)) / (
            2 * eps
        )
        np.testing.assert_allclose(robot.motor_speeds(X, Xd), -rate / 0.015, atol=1e-6)


def test_cable_wrench_equals_sum_of_point_forces(name):
    robot = cablerobot.load_robot(name)
    rng = np.random.default_rng(4)
    for _ in range(5):
        X = random_pose(robot, rng)
        T = rng.uniform(1.0, 6.0, robot.num_cables)
        np.testing.assert_allclose(
            -robot.cable_jacobian(X).T @ T, reference_wrench(name, X, T), atol=1e-12
        )


def test_forward_of_inverse_dynamics(name):
    robot = cablerobot.load_robot(name)
    rng = np.random.default_rng(5)
    n = robot.num_coordinates
    for payload in (0.0, 1.5):
        for _ in range(5):
            X = random_pose(robot, rng, 0.02, 0.1)
            Xd = rng.uniform(-0.5, 0.5, n)
            Xdd = rng.uniform(-2, 2, n)
            torques, tensions, _ = robot.inverse_dynamics(X, Xd, Xdd, payload=payload)
            np.testing.assert_allclose(
                robot.forward_dynamics(X, Xd, torques, payload=payload), Xdd, atol=1e-9
            )
            np.testing.assert_allclose(
                robot.forward_dynamics_tensions(X, Xd, tensions, payload=payload), Xdd, atol=1e-9
            )
            np.testing.assert_allclose(
                robot.tensions_from_torques(X, Xd, Xdd, torques), tensions, atol=1e-9
            )


def test_rigid_body_equation_and_coriolis_factorisation(name):
    robot = cablerobot.load_robot(name)
    rng = np.random.default_rng(6)
    X = random_pose(robot, rng)
    Xd = rng.uniform(-1, 1, robot.num_coordinates)
    ev = robot.evaluate(X, Xd, payload=0.3)
    np.testing.assert_allclose(ev["coriolis"] @ Xd, ev["h"], atol=1e-14)
    np.testing.assert_allclose(ev["M"], robot.mass_matrix(X, payload=0.3), atol=0)
    T = rng.uniform(1, 5, robot.num_cables)
    Xdd = robot.forward_dynamics_tensions(X, Xd, T, payload=0.3)
    np.testing.assert_allclose(ev["M"] @ Xdd + ev["h"] + ev["D"], -ev["L"].T @ T, atol=1e-10)
    # gravity term: D_b = [-m g; 0], payload on the last body
    masses = np.array(robot.body_masses)
    masses[robot.payload_body] += 0.3
    for b, m in enumerate(masses):
        np.testing.assert_allclose(ev["D"][6 * b : 6 * b + 3], [0, 0, 9.81 * m])


def test_free_spinning_body_conserves_energy_and_momentum():
    text = """
name = "free"
gravity = [0.0, 0.0, 0.0]
[[bodies]]
name = "F"
mass = 2.0
inertia = [[0.011, 0.001, 0.0], [0.001, 0.017, 0.0], [0.0, 0.0, 0.023]]
home = [0.0, 0.0, 0.0, 0.05, -0.03, 0.2]
"""
    robot = Robot.from_toml(text, "free body")
    assert robot.num_cables == 0
    inertia = robot.body_inertias[0]
    X = robot.home.copy()
    Xd = np.array([0.1, -0.2, 0.05, 0.4, -0.3, 10.0])
    none = np.zeros(0)

    def invariants(x, v):
        w = omega_matrix(x[3:]) @ v[3:]
        energy = 0.5 * 2.0 * v[:3] @ v[:3] + 0.5 * w @ inertia @ w
        return energy, rotation(x[3:]) @ inertia @ w

    def f(x, v):
        return robot.forward_dynamics_tensions(x, v, none)

    e0, h0 = invariants(X, Xd)
    dt = 1e-3
    for _ in range(8000):  # 8 s, about 13 turns
        k1x, k1v = Xd, f(X, Xd)
        k2x, k2v = Xd + 0.5 * dt * k1v, f(X + 0.5 * dt * k1x, Xd + 0.5 * dt * k1v)
        k3x, k3v = Xd + 0.5 * dt * k2v, f(X + 0.5 * dt * k2x, Xd + 0.5 * dt * k2v)
        k4x, k4v = Xd + dt * k3v, f(X + dt * k3x, Xd + dt * k3v)
        X = X + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        Xd = Xd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    e1, h1 = invariants(X, Xd)
    assert X[5] > 2 * np.pi * 12
    assert abs(X[4]) < 0.6
    assert abs(e1 - e0) < 1e-8 * e0
    assert np.linalg.norm(h1 - h0) < 1e-8 * np.linalg.norm(h0)


def independent_wrench_matrix(name, X):
    """Columns: the wrench of one newton per cable, from unit vectors and moments."""
    m = len(geometry(name)[0])
    return np.stack([reference_wrench(name, X, np.eye(m)[k]) for k in range(m)], axis=1)


def test_dual_stage_static_tensions_at_home():
    robot = cablerobot.load_robot("dual_stage")
    X = robot.home
    W = independent_wrench_matrix("dual_stage", X)
    weight = np.zeros(12)
    weight[2] = 0.1 * 9.81
    weight[8] = 1.09 * 9.81
    T_ref = np.linalg.solve(W, weight)
    T = robot.static_tensions(X)
    np.testing.assert_allclose(T, T_ref, atol=1e-12)
    assert np.all(T > 0)
    np.testing.assert_allclose(T[:6], 4.36, atol=0.01)
    np.testing.assert_allclose(T[6:], 1.169, atol=0.001)
    cond = np.linalg.cond(W)
    assert robot.wrench_condition_number(X) == pytest.approx(cond, rel=1e-9)
    assert 150 < cond < 300
    # payload adds to C's weight only
    weight[8] += 3.4 * 9.81
    np.testing.assert_allclose(
        robot.static_tensions(X, payload=3.4), np.linalg.solve(W, weight), atol=1e-11
    )


def test_single_stage_static_tensions_at_home():
    robot = cablerobot.load_robot("single_stage")
    W = independent_wrench_matrix("single_stage", robot.home)
    weight = np.array([0, 0, 1.09 * 9.81, 0, 0, 0])
    T = robot.static_tensions(robot.home)
    np.testing.assert_allclose(T, np.linalg.solve(W, weight), atol=1e-12)
    assert np.all(T > 0)


def test_middle_platform_just_above_end_effector():
    robot = cablerobot.load_robot("dual_stage")
    X = robot.home.copy()
    X[2] = X[8] + 0.001
    T = robot.static_tensions(X)
    assert np.all(np.isfinite(T)) and np.all(T > 0)
    assert robot.wrench_condition_number(X) < 1e4
    rng = np.random.default_rng(7)
    Xd, Xdd = rng.uniform(-0.1, 0.1, 12), rng.uniform(-1, 1, 12)
    torques = robot.inverse_dynamics(X, Xd, Xdd, payload=0.5).torques
    np.testing.assert_allclose(robot.forward_dynamics(X, Xd, torques, payload=0.5), Xdd, atol=1e-9)


def test_pickle_round_trip(tmp_path):
    robot = cablerobot.load_robot("dual_stage")
    clone = pickle.loads(pickle.dumps(robot))
    assert clone.name == robot.name and clone.source == robot.source
    np.testing.assert_array_equal(
        clone.static_tensions(clone.home), robot.static_tensions(robot.home)
    )
    path = tmp_path / "mine.toml"
    path.write_text(
        cablerobot.builtin_robot_toml("single_stage").replace('"single_stage"', '"mine"')
    )
    mine = cablerobot.load_robot(path)
    assert mine.name == "mine" and mine.source == str(path)
    path.unlink()  # the pickle carries the text, not the path
    again = pickle.loads(pickle.dumps(mine))
    assert again.name == "mine"
    np.testing.assert_array_equal(again.cable_jacobian(again.home), mine.cable_jacobian(mine.home))


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda r: r.cable_lengths(np.zeros(11)),
            r"cable_lengths fails: X has shape \(11,\), expected \(12,\)",
        ),
        (lambda r: r.cable_jacobian(np.zeros((12, 1))), r"X has shape \(12, 1\), expected \(12,\)"),
        (
            lambda r: r.forward_dynamics(r.home, np.zeros(12), np.zeros(6)),
            r"tau has shape \(6,\), expected \(12,\)",
        ),
        (
            lambda r: r.inverse_dynamics(r.home, np.zeros(12), ["a"] * 12),
            r"Xdd must be an array of 12 numbers",
        ),
        (
            lambda r: r.static_tensions(np.full(12, np.nan)),
            r"static_tensions fails: X\[0\] is not finite \(nan\)",
        ),
        (
            lambda r: r.static_tensions(r.home, payload=-1.0),
            r"payload must be a finite mass >= 0 kg",
        ),
        (lambda r: r.mass_matrix(r.home, payload="heavy"), r"payload must be a number"),
        (
            lambda r: r.cable_jacobian_rate(r.home, np.zeros(3)),
            r"Xd has shape \(3,\), expected \(12,\)",
        ),
    ],
)
def test_bad_arguments_raise_value_error(call, message):
    robot = cablerobot.load_robot("dual_stage")
    with pytest.raises(ValueError, match=message):
        call(robot)


def test_numerical_failures_raise_runtime_error():
    robot = cablerobot.load_robot("single_stage")
    X = robot.home.copy()
    X[4] = np.pi / 2
    with pytest.raises(RuntimeError, match="gimbal lock"):
        robot.forward_dynamics(X, np.zeros(6), np.zeros(6))
    text = cablerobot.builtin_robot_toml("single_stage")
    centre = text.replace('route = ["A1", "C1"]', 'route = ["A1", "O"]')
    for pair in ('["A2", "C1"]', '["A2", "C2"]', '["A3", "C2"]', '["A3", "C3"]', '["A1", "C3"]'):
        centre = centre.replace(pair, pair.split(",")[0] + ', "O"]')
    centre += '\n[[points]]\nname = "O"\nbody = "C"\nposition = [0.0, 0.0, 0.0]\n'
    singular = Robot.from_toml(centre, "centre")
    with pytest.raises(RuntimeError, match="cable Jacobian L is singular.*condition number"):
        singular.static_tensions(singular.home)


def test_robot_requires_core_object():
    with pytest.raises(TypeError):
        Robot("dual_stage")  # type: ignore[arg-type]


def test_robot_file_error_is_value_error():
    assert issubclass(RobotFileError, ValueError)
    with pytest.raises(RobotFileError, match="'nope' is neither a built-in robot"):
        cablerobot.load_robot("nope")


def test_motor_augmented_dynamics_agree_with_rigid_bodies_and_motors(name):
    """Forward dynamics from torques, then the motor equation j beta'' + c beta' = tau - r T
    (l = l0 - r beta) gives T, and the rigid bodies must satisfy M X'' + h + D = -L^T T."""
    robot = cablerobot.load_robot(name)
    rng = np.random.default_rng(8)
    X = random_pose(robot, rng)
    Xd = rng.uniform(-0.5, 0.5, robot.num_coordinates)
    tau = rng.uniform(-0.05, 0.05, robot.num_cables)
    Xdd = robot.forward_dynamics(X, Xd, tau, payload=1.0)
    ev = robot.evaluate(X, Xd, payload=1.0)
    r = np.array([m["drum_radius"] for m in robot.motors])
    j = np.array([m["rotor_inertia"] for m in robot.motors])
    c = np.array([m["damping"] for m in robot.motors])
    beta_d = -(ev["L"] @ Xd) / r
    beta_dd = -(ev["L"] @ Xdd + ev["Ldot"] @ Xd) / r
    T = (tau - j * beta_dd - c * beta_d) / r
    np.testing.assert_allclose(ev["M"] @ Xdd + ev["h"] + ev["D"], -ev["L"].T @ T, atol=1e-10)
    np.testing.assert_allclose(robot.tensions_from_torques(X, Xd, Xdd, tau), T, atol=1e-10)
    # Mt = M + L^T diag(j/r^2) L: the rotor inertia adds (the sign of docs/model.md)
    np.testing.assert_allclose(
        ev["Mt"], ev["M"] + ev["L"].T @ np.diag(j / r**2) @ ev["L"], atol=1e-12
    )
    assert np.all(np.linalg.eigvalsh(ev["Mt"]) > 0)


def test_torque_limits_is_the_motor_envelope_at_any_speed_and_sign():
    # Independent evaluation of tau_s (1 - |beta'| / omega_0) from the robot file's motors,
    # at speeds where the speed term dominates (up to 1.5 times the free speed, both signs).
    robot = cablerobot.load_robot("dual_stage")
    tau_s = np.array([m["stall_torque"] for m in robot.motors])
    omega_0 = np.array([m["free_speed"] for m in robot.motors])
    rng = np.random.default_rng(7)
    for _ in range(20):
        speeds = rng.uniform(-1.5, 1.5, robot.num_cables) * omega_0
        expected = tau_s * (1.0 - np.abs(speeds) / omega_0)
        np.testing.assert_allclose(robot.torque_limits(speeds), expected, rtol=1e-15, atol=0)
    with pytest.raises(ValueError, match="torque_limits.*speeds"):
        robot.torque_limits(np.zeros(3))
