"""Time-optimal retiming (cablerobot.retime, docs/retime.md): a hand-derived one-coordinate
profile, agreement with the toppra package, the dense re-check, the DLCC on the front, the
closed loop on a retimed path, infeasible requests."""

from __future__ import annotations

import math
import pickle

import cablerobot
import numpy as np
import pytest
from cablerobot.capacity import path_capacity
from cablerobot.retime import (
    CHECK_TOLERANCE,
    RetimedTrajectory,
    RetimeSettings,
    check_trajectory,
    circle_path,
    payload_time_front,
    retime,
)
from scipy.optimize import brentq

# --------------------------------------------------------------------------------------
# A mass on a vertical cable: the time-optimal lift worked out by hand
# --------------------------------------------------------------------------------------
MASS, RADIUS, INERTIA, STALL, FREE, G, LIFT = 1.0, 0.02, 1e-5, 0.5, 100.0, 9.81, 0.5

VERTICAL = f"""
name = "vertical"
gravity = [0.0, 0.0, -{G}]
[[bodies]]
name = "m"
mass = {MASS}
inertia = [1e-4, 1e-4, 1e-4]
dofs = ["z"]
home = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[[points]]
name = "A"
body = "ground"
position = [0.0, 0.0, 2.0]
[[points]]
name = "O"
body = "m"
position = [0.0, 0.0, 0.0]
[motor]
drum_radius = {RADIUS}
rotor_inertia = {INERTIA}
damping = 0.0
stall_torque = {STALL}
free_speed = {FREE}
[[cables]]
name = "c1"
route = ["A", "O"]
[limits]
min_tension = 0.0
max_tension = 1000.0
min_cable_distance = 0.0
max_tracking_error = 0.01
[payload]
body = "m"
"""


def _lift_path():
    X = np.zeros((2, 6))
    X[1, 2] = LIFT  # z from 0 to LIFT, linear in s in [0, 1]
    return cablerobot.SampledTrajectory(np.array([0.0, 1.0]), X)


def test_vertical_lift_matches_the_hand_derived_time_optimal_profile():
    """tau = r T + j beta'' with T = m (z'' + g), beta' = z'/r: tau = M z'' + r m g, M = r m +
    j / r. Lifting at the envelope tau_s (1 - z'/(r omega_0)): z'' = alpha - beta z'. Braking:
    the cable may not push (T >= 0: z'' >= -g), and the motor's lower envelope allows
    z'' >= -gamma + beta z', which is below -g at every speed reached, so the brake is free
    fall. Phase plane: z(v) = -v/beta - alpha/beta^2 ln(1 - beta v/alpha) while lifting,
    v^2/(2 g) to stop; they meet at v*; t = -ln(1 - beta v*/alpha)/beta + v*/g."""
    robot = cablerobot.Robot.from_toml(VERTICAL)
    M = RADIUS * MASS + INERTIA / RADIUS
    alpha = (STALL - RADIUS * MASS * G) / M
    beta = STALL / (RADIUS * FREE * M)
    gamma = (STALL + RADIUS * MASS * G) / M
    v_top = alpha / beta
    assert -gamma + beta * v_top < -G  # the torque never limits the brake (the derivation)

    def z_acc(v):
        return -v / beta - alpha / beta**2 * math.log(1.0 - beta * v / alpha)

    v_star = brentq(lambda v: z_acc(v) + v * v / (2 * G) - LIFT, 1e-9, v_top * (1 - 1e-12))
    t_exact = -math.log(1.0 - beta * v_star / alpha) / beta + v_star / G

    res = retime(robot, _lift_path(), 0.0, RetimeSettings(grid_points=2000))
    assert res.feasible
    assert res.duration == pytest.approx(t_exact, rel=2e-3)
    # the profile: s' = v(z) / LIFT with v = min(lifting curve, braking curve)
    z = res.s * LIFT
    v_hand = np.empty_like(z)
    for k, zk in enumerate(z):
        if zk <= z_acc(v_star):
            v_hand[k] = (
                brentq(lambda v, zk=zk: z_acc(v) - zk, 0.0, v_top * (1 - 1e-12)) if zk > 0 else 0.0
            )
        else:
            v_hand[k] = math.sqrt(max(0.0, 2 * G * (LIFT - zk)))
    assert np.max(np.abs(res.speed * LIFT - v_hand)) <= 0.01 * v_star
    # the binding constraint: the motor's upper envelope while lifting, T_min after
    switch = z_acc(v_star) / LIFT
    labels = np.array(res.labels())
    early = res.s < switch - 0.02
    late = (res.s > switch + 0.02) & (res.s < 0.99)
    assert set(labels[early][1:]) == {"torque c1 +"}
    assert set(labels[late]) == {"tension c1 -"}
    assert res.check is not None and res.check.passed


# --------------------------------------------------------------------------------------
# Speed and acceleration limits, nonzero start and end speeds: the trapezoid by hand
# --------------------------------------------------------------------------------------
def test_speed_and_acceleration_limits_give_the_hand_worked_trapezoid(dual):
    """Slow enough that no torque or tension binds: with |s''| <= a, s' <= v and s' = v0 at
    the start, v1 at the end, the time-optimal profile is s'^2 = min(v0^2 + 2 a s, v^2,
    v1^2 + 2 a (S - s)), and the traversal takes (v - v0)/a + (v - v1)/a + (S - (v^2 -
    v0^2)/(2a) - (v^2 - v1^2)/(2a))/v."""
    v, a, v0, v1, S = 0.25, 0.4, 0.1, 0.05, 1.0
    st = RetimeSettings(
        grid_points=400, max_speed=v, max_acceleration=a, start_speed=v0, end_speed=v1
    )
    res = retime(dual, circle_path(), 0.0, st)
    assert res.feasible
    accel_s = (v * v - v0 * v0) / (2 * a)
    brake_s = (v * v - v1 * v1) / (2 * a)
    t_hand = (v - v0) / a + (v - v1) / a + (S - accel_s - brake_s) / v
    assert res.duration == pytest.approx(t_hand, rel=2e-3)
    x_hand = np.minimum.reduce(
        [v0**2 + 2 * a * res.s, np.full_like(res.s, v**2), v1**2 + 2 * a * (S - res.s)]
    )
    assert np.max(np.abs(res.speed - np.sqrt(x_hand))) <= 0.01 * v
    assert res.speed[0] == pytest.approx(v0) and res.speed[-1] == pytest.approx(v1)
    labels = np.array(res.labels())
    assert set(labels[(res.s > 0.01) & (res.s < accel_s - 0.01)]) == {"acceleration +"}
    assert set(labels[(res.s > accel_s + 0.01) & (res.s < S - brake_s - 0.01)]) == {"speed +"}
    assert set(labels[(res.s > S - brake_s + 0.01) & (res.s < S - 0.01)]) == {"acceleration -"}
    c = res.check
    assert c is not None and c.passed
    assert c.speed_excess <= TOL and c.acceleration_excess <= TOL
    assert c.torque_excess < -0.1  # the torques are far from their envelopes (nothing else binds)


def test_start_speed_beyond_the_limit_is_infeasible_and_named(dual):
    st = RetimeSettings(grid_points=100, max_speed=0.25, start_speed=0.3)
    res = retime(dual, circle_path(), 0.0, st)
    assert not res.feasible and res.infeasibility.reason == "start_speed"
    assert "start speed s' = 0.3" in res.infeasibility.message
    st = RetimeSettings(grid_points=100, max_speed=0.25, end_speed=0.3)
    res = retime(dual, circle_path(), 0.0, st)
    assert not res.feasible and res.infeasibility.reason == "end_speed"


# --------------------------------------------------------------------------------------
# toppra, where both express the problem
# --------------------------------------------------------------------------------------
def _no_damping(name):
    text = cablerobot.builtin_robot_toml(name)
    lines = [
        "damping = 0.0" if line.strip().startswith("damping") else line
        for line in text.splitlines()
    ]
    return cablerobot.Robot.from_toml("\n".join(lines))


def test_agrees_with_toppra_on_stall_torque_limits_of_a_square_robot():
    ta = pytest.importorskip(
        "toppra", reason="toppra (the test-only reference, scripts/setup.sh) is not installed"
    )
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    robot = _no_damping("single_stage")  # 6 cables, 6 coordinates; no speed-linear term
    path = circle_path(length=1.0)
    core_path = path.to_core(robot)
    payload, N = 1.0, 400
    core = robot.core
    tau_s = np.array([m.stall_torque for m in core.motors])

    class Path(ta.interpolator.AbstractGeometricPath):
        @property
        def dof(self):
            return 6

        @property
        def path_interval(self):
            return np.array([0.0, 1.0])

        def __call__(self, ss, order=0):
            X, P1, P2 = core_path.evaluate(np.atleast_1d(np.asarray(ss, float)))
            out = (X, P1, P2)[order]
            return out[0] if np.ndim(ss) == 0 else out

    def inv_dyn(q, qd, qdd):
        return np.asarray(core.inverse_dynamics(q, qd, qdd, payload).torques)

    F = np.vstack((np.eye(6), -np.eye(6)))
    g = np.concatenate((tau_s, tau_s))
    torque = constraint.SecondOrderConstraint(
        inv_dyn,
        lambda q: F,
        lambda q: g,
        dof=6,
        discretization_scheme=constraint.DiscretizationType.Collocation,
    )
    grid = np.linspace(0.0, 1.0, N + 1)
    instance = algo.TOPPRA([torque], Path(), gridpoints=grid)
    sdd, sd, _, _ = instance.compute_parameterization(0.0, 0.0, return_data=True)
    t_toppra = float(np.sum(2.0 * np.diff(grid) / (sd[:-1] + sd[1:])))
    res = retime(
        robot,
        path,
        payload,
        # TOPP-RA's collocation, as toppra is asked to use, and the passes alone (the dense
        # re-check's rounds would slow the collocation where it breaks a limit in between)
        RetimeSettings(grid_points=N, envelope="stall", tension=False, end_tolerance=math.inf),
        check=False,
    )
    assert res.feasible
    assert res.duration == pytest.approx(t_toppra, rel=0.01)
    assert np.max(np.abs(res.speed - sd)) <= 0.01 * np.max(sd)


# --------------------------------------------------------------------------------------
# An LP with the tensions as variables: the admissible s'' at a grid point
# --------------------------------------------------------------------------------------
def _lp_interval(robot, path, payload, s_point, x, margin=0.0):
    """[min, max] of s'' at (s, s'^2 = x) over every tension distribution the cables can
    hold: variables (u, T); L^T T equals the wrench the motion needs (from the model's
    inverse dynamics, the same for every distribution), T_min <= T <= T_max, and the motor
    torques r T + (j beta'' + c beta') within (1 - margin) of the envelope. scipy's HiGHS."""
    from scipy.optimize import linprog

    core = robot.core
    X, P1, P2 = (a[0] for a in path.to_core(robot).evaluate(np.array([s_point])))
    v = math.sqrt(x)
    L = np.asarray(core.cable_jacobian(X))
    r = np.array([m.drum_radius for m in core.motors])
    lower, upper = (np.asarray(b, float) for b in cablerobot._core.tension_bounds(core))

    def parts(u):
        res = robot.inverse_dynamics(X, P1 * v, P1 * u + P2 * x, payload)
        T = np.asarray(res.tensions)
        return L.T @ T, np.asarray(res.torques) - r * T  # wrench, motor part

    w0, m0 = parts(0.0)
    w1, m1 = parts(1.0)
    wa, ma = w1 - w0, m1 - m0  # both affine in u
    env = (1.0 - margin) * np.asarray(core.torque_limits(np.asarray(core.motor_speeds(X, P1 * v))))
    m = len(r)
    A_eq = np.hstack((-wa[:, None], L.T))
    b_eq = w0
    D = np.hstack((ma[:, None], np.diag(r)))
    A_ub = np.vstack((D, -D))
    b_ub = np.concatenate((env - m0, env + m0))
    bounds = [(None, None)] + [
        (lo, None if not np.isfinite(hi) else hi) for lo, hi in zip(lower, upper, strict=True)
    ]
    out = []
    for sign in (1.0, -1.0):
        c = np.zeros(1 + m)
        c[0] = sign
        sol = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
        assert sol.status == 0, sol.message
        out.append(float(sol.x[0]))
    return out[0], out[1]


@pytest.mark.parametrize("name", ["single_stage", "cogiro"])
def test_rows_interval_against_an_lp_with_tensions_as_variables(name):
    """Square robot (single stage): one distribution, so the LP's interval of s'' is the
    rows' interval. Redundant robot (cogiro, 8 cables, 6 coordinates): the rows use the
    robot's own distribution (the QP, affine where no bound is active), so their interval
    lies inside the LP's (conservative: what an LP projection would add is not used)."""
    from cablerobot.retime import _Point, path_rows

    robot = cablerobot.load_robot(name)
    path = circle_path()
    st = RetimeSettings(grid_points=20)
    s = np.linspace(0.0, 1.0, 21)
    rows = path_rows(robot, path, 0.5, s, st)
    res = retime(robot, path, 0.5, st)
    assert res.feasible
    for i in (3, 11):
        x = 0.5 * float(res.controllable_hi[i])
        umin, umax, ok = _Point(rows, i).bounds(np.array([x]))
        assert ok[0] and umin[0] <= umax[0]
        lo, hi = _lp_interval(robot, path, 0.5, float(s[i]), x)
        scale = 1.0 + abs(hi) + abs(lo)
        if name == "single_stage":
            assert umin[0] == pytest.approx(lo, abs=1e-6 * scale)
            assert umax[0] == pytest.approx(hi, abs=1e-6 * scale)
        else:
            assert lo <= umin[0] + 1e-6 * scale and umax[0] <= hi + 1e-6 * scale


# --------------------------------------------------------------------------------------
# The dense re-check
# --------------------------------------------------------------------------------------
TOL = CHECK_TOLERANCE  # relative excess (of tau_s) the dense re-check accepts (docs/retime.md)


def _independent_check(robot, res, factor):
    """The handed-out trajectory's torques and tensions at `factor` samples per interval,
    uniform in time and independent of the retimer's check: Robot.inverse_dynamics along
    the trajectory evaluated by the C++ object the closed loop follows."""
    traj = res.trajectory
    core_traj = traj.to_core(robot)
    tg = traj.times
    t = (tg[:-1, None] + (np.arange(factor) / factor)[None, :] * np.diff(tg)[:, None]).ravel()
    X, Xd, Xdd = core_traj.evaluate(t)
    worst = -np.inf
    tau_s = np.array([m.stall_torque for m in robot.motors])
    for k in range(len(t)):
        r = robot.inverse_dynamics(X[k], Xd[k], Xdd[k], res.payload)
        env = np.asarray(robot.torque_limits(np.asarray(robot.motor_speeds(X[k], Xd[k]))))
        worst = max(worst, float(np.max((np.abs(np.asarray(r.torques)) - env) / tau_s)))
    return worst


@pytest.mark.parametrize(
    "name,middle,payload",
    [("dual_stage", "fixed", 1.0), ("dual_stage", "follow", 2.0), ("single_stage", "fixed", 1.0)],
)
def test_dense_recheck_of_the_paper_circle(name, middle, payload):
    robot = cablerobot.load_robot(name)
    res = retime(robot, circle_path(middle=middle), payload, RetimeSettings(grid_points=300))
    assert res.feasible and res.check is not None
    assert res.check.samples == 300 * 11  # 10 per interval and its end
    assert res.check.passed and res.check.worst_excess <= TOL, res.describe()
    # the check is of the trajectory handed out: checking it again gives the same
    again = check_trajectory(robot, res.trajectory, payload, res.settings)
    assert again == res.check
    # and an independent evaluation at other times (7 per interval) agrees within 2 TOL
    assert _independent_check(robot, res, 7) <= 2 * TOL


def test_dense_recheck_on_random_paths(dual):
    rng = np.random.default_rng(7)
    rounds = []
    for k in range(4):
        knots = np.tile(np.asarray(dual.home, float), (5, 1))
        knots[:, 6:9] += rng.uniform(-0.04, 0.04, size=(5, 3))  # C
        knots[:, 0:3] += rng.uniform(-0.02, 0.02, size=(5, 3))  # B
        path = cablerobot.SampledTrajectory(np.linspace(0.0, 1.0, 5), knots)
        res = retime(dual, path, 0.5, RetimeSettings(grid_points=(200, 350)[k % 2]))
        assert res.feasible
        assert res.check is not None and res.check.passed, res.describe()
        assert res.check.worst_excess <= TOL
        assert _independent_check(dual, res, 7) <= 2 * TOL
        rounds.append(res.check_rounds)


def test_recheck_rounds_remove_what_collocation_leaves(dual):
    """TOPP-RA's collocation (no end-of-interval rows, end_tolerance=inf) alone breaks the
    envelope between grid points on this path; the re-check's rounds (lower the speeds at
    the failing intervals, solve again) remove it."""
    rng = np.random.default_rng(7)
    knots = np.tile(np.asarray(dual.home, float), (5, 1))
    knots[:, 6:9] += rng.uniform(-0.04, 0.04, size=(5, 3))
    knots[:, 0:3] += rng.uniform(-0.02, 0.02, size=(5, 3))
    path = cablerobot.SampledTrajectory(np.linspace(0.0, 1.0, 5), knots)
    st = RetimeSettings(grid_points=200, end_tolerance=math.inf)
    raw = retime(dual, path, 0.5, st, check=False)
    assert raw.check is None and raw.check_rounds == 0
    raw_check = check_trajectory(dual, raw.trajectory, 0.5, st)
    fixed = retime(dual, path, 0.5, st)
    assert raw_check.worst_excess > 5 * TOL
    assert fixed.check.passed and fixed.check.worst_excess <= TOL and fixed.check_rounds >= 1
    assert raw.duration <= fixed.duration


# --------------------------------------------------------------------------------------
# The front contains the DLCC of the paper's path
# --------------------------------------------------------------------------------------
def test_the_paper_timing_sits_on_the_feasible_side_of_the_front(dual):
    """The paper's timing of the circle is s'' = +-4/T^2 (x = s'^2 linear in s on each half),
    exactly a RetimedTrajectory on a grid through s = 1/2. Checked by the retimer's dense
    check it carries the DLCC (closed form along the path, 2.574 kg closed loop) and not
    0.01 kg more, and the time-optimal retiming at that payload is faster than 20 s."""
    T = 20.0
    path = circle_path()
    s = np.linspace(0.0, 1.0, 401)
    speed = np.sqrt(8.0 * np.minimum(s, 1.0 - s) / T**2)
    paper = RetimedTrajectory(path, s, speed)
    assert paper.duration == pytest.approx(T, rel=1e-12)
    pc = path_capacity(dual, cablerobot.paper_path())
    cap = pc.payload_kg
    assert cap == pytest.approx(2.574, abs=0.01)
    at = check_trajectory(dual, paper, cap, RetimeSettings(tension=False))
    above = check_trajectory(dual, paper, cap + 0.01, RetimeSettings(tension=False))
    # two independent evaluations of one timing: the dense check at the DLCC is at the
    # envelope (path_capacity's 1 ms grid and the check's samples agree to 1e-6 of tau_s),
    # and 0.01 kg more breaks it by what path_capacity's binding slope predicts
    b = pc.binding
    tau_s = dual.motors[b.index].stall_torque
    assert abs(at.torque_excess) <= 1e-6
    predicted = b.slope * 0.01 / tau_s
    assert predicted - 1e-9 <= above.torque_excess <= predicted + 1e-5
    res = retime(dual, path, 2.574, RetimeSettings(grid_points=400))
    assert res.feasible and res.duration < T
    assert res.check is not None and res.check.passed


def test_front_is_monotone_and_ends_infeasible(dual):
    front = payload_time_front(
        dual, circle_path(), [0.0, 1.0, 2.5, 40.0], RetimeSettings(grid_points=150)
    )
    d = front.durations
    assert np.all(np.isfinite(d[:3])) and np.all(np.diff(d[:3]) > 0)
    assert math.isinf(d[3]) and front.binding[3].startswith("infeasible")
    assert pickle.loads(pickle.dumps(front)).durations.tolist() == d.tolist()


# --------------------------------------------------------------------------------------
# Closed loop
# --------------------------------------------------------------------------------------
def test_front_closed_loop_points_need_a_torque_margin():
    """The time-optimal timing rides the envelope, so the closed loop's feedback breaks it;
    with 10 % of the envelope in reserve every constraint is kept (single stage)."""
    robot = cablerobot.load_robot("single_stage")
    path = circle_path()
    tight = payload_time_front(
        robot, path, [1.0], RetimeSettings(grid_points=150), closed_loop=True
    )
    kept = payload_time_front(
        robot,
        path,
        [1.0, 40.0],
        RetimeSettings(grid_points=150, torque_margin=0.1),
        closed_loop=True,
    )
    assert tight.closed_loop is not None and kept.closed_loop is not None
    ok, worst, excess = tight.closed_loop[0]
    assert not ok and worst == "torque" and excess > 0
    ok, worst, excess = kept.closed_loop[0]
    assert ok and excess <= 0
    assert kept.closed_loop[1] is None and math.isinf(kept.durations[1])
    assert kept.durations[0] > tight.durations[0]
    assert kept.rows()[0]["closed_loop_ok"] is True


def test_closed_loop_on_a_retimed_path_keeps_every_constraint(dual):
    payload = 2.0
    res = retime(dual, circle_path(), payload, RetimeSettings(grid_points=300, torque_margin=0.1))
    assert res.feasible and res.trajectory is not None
    traj = pickle.loads(pickle.dumps(res.trajectory))
    run = cablerobot.simulate(dual, traj, "sdre", payload=payload)
    assert not run.stopped_early and run.t[-1] == pytest.approx(res.duration, abs=1e-3)
    checks = cablerobot.check_constraints(run, dual)
    assert all(c.satisfied for c in checks.values()), {k: c.excess for k, c in checks.items()}
    # the closed loop tracks the retimed motion: error well inside the 1 mm bound
    assert float(np.max(run.position_error)) < 1e-5


# --------------------------------------------------------------------------------------
# Infeasible requests and bad input
# --------------------------------------------------------------------------------------
def test_infeasible_payload_names_the_first_point_and_the_constraint(dual):
    res = retime(dual, circle_path(), 40.0, RetimeSettings(grid_points=100))
    assert not res.feasible and res.trajectory is None and math.isinf(res.duration)
    inf = res.infeasibility
    assert inf is not None and inf.reason == "no_admissible_speed" and inf.index == 0
    assert inf.constraint == "torque"
    # independently: at rest at s = 0 the static torque of that motor is beyond its stall
    X = circle_path().to_core(dual).evaluate(np.array([0.0]))[0][0]
    tau = dual.inverse_dynamics(X, np.zeros(12), np.zeros(12), 40.0).torques
    assert abs(tau[inf.constraint_index]) > dual.motors[inf.constraint_index].stall_torque


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="grid_points"):
        RetimeSettings(grid_points=1)
    with pytest.raises(ValueError, match="torque_margin"):
        RetimeSettings(torque_margin=1.0)
    with pytest.raises(ValueError, match="envelope"):
        RetimeSettings(envelope="none")


def test_cli_retime_writes_its_files_and_exits_1_when_infeasible(tmp_path):
    import json

    from cablerobot import cli

    out = tmp_path / "ok"
    assert (
        cli.main(["retime", "single_stage", "--payload", "0.5", "--grid", "100", "--out", str(out)])
        == 0
    )
    summary = json.loads((out / "retime.json").read_text())
    assert summary["feasible"] and summary["duration_s"] > 0
    rows = (out / "retime.csv").read_text().splitlines()
    assert rows[0].startswith("s,speed,acceleration,time,binding") and len(rows) == 102
    bad = tmp_path / "bad"
    assert (
        cli.main(["retime", "dual_stage", "--payload", "40", "--grid", "50", "--out", str(bad)])
        == 1
    )
    summary = json.loads((bad / "retime.json").read_text())
    assert summary["infeasibility"]["grid_point"] == 0
    assert summary["infeasibility"]["constraint"] == "torque"
    assert (
        cli.main(["retime", "dual_stage", "--payload", "1", "--grid", "1", "--out", str(bad)]) == 2
    )
