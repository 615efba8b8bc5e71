"""The motor torque-speed envelope where its speed term matters.

Every reference here is written in the test from the robot file's motor data
(``stall_torque``, ``free_speed``, ``drum_radius``) and the model's kinematics and inverse
dynamics -- never from ``Robot.torque_limits``, the simulator's margins or ``cablerobot.dlcc``:

- the recorded ``torque_margin`` of a fast closed-loop run (the motors turn at up to ~0.8 of
  their free speed, both ways) is ``tau_s (1 - |beta'| / omega_0) - |tau|`` sample by sample;
- the DLCC of a fast path is the closed-form capacity: along the path the torques and tensions
  that produce the motion are affine in the payload, the envelope does not depend on it, so the
  capacity is the smallest payload at which one of them reaches its limit.
"""

from __future__ import annotations

import math

import cablerobot
import numpy as np
import pytest
from cablerobot.dlcc import DLCCSettings, RunOptions, find_dlcc


def envelope(robot, speeds):
    tau_s = np.array([m["stall_torque"] for m in robot.motors])
    omega_0 = np.array([m["free_speed"] for m in robot.motors])
    return tau_s * (1.0 - np.abs(speeds) / omega_0)


def test_torque_margin_of_a_fast_closed_loop_run_is_the_envelope_sample_by_sample():
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path(radius=0.10, duration=3.0)  # 2x the radius, 1/7 of the time
    run = cablerobot.simulate(
        robot, path, "computed_torque", payload=0.3, model_payload=0.3, output_dt=0.005
    )
    assert len(run.t) == 601
    r = np.array([m["drum_radius"] for m in robot.motors])
    omega_0 = np.array([m["free_speed"] for m in robot.motors])
    speeds = np.array([-(robot.cable_jacobian(x) @ v) / r for x, v in zip(run.X, run.Xd)])
    np.testing.assert_allclose(run.motor_speeds, speeds, rtol=0, atol=1e-9 * omega_0.max())
    # the speed term matters: a large fraction of the free speed, both ways
    assert (speeds / omega_0).max() > 0.5 and (speeds / omega_0).min() < -0.5
    expected = envelope(robot, speeds) - np.abs(run.torques)
    np.testing.assert_allclose(run.torque_margin, expected, rtol=0, atol=1e-12)
    assert run.summary["min_torque_margin"]["value"] == pytest.approx(expected.min(), abs=1e-12)
    # at standstill the envelope is the stall torque
    np.testing.assert_allclose(
        robot.torque_limits(np.zeros(robot.num_cables)),
        [m["stall_torque"] for m in robot.motors],
        rtol=1e-15,
    )


def test_tracking_error_is_the_three_dimensional_distance_and_z_counts():
    # open loop holding still with a payload the model does not know: C sags in z only
    robot = cablerobot.load_robot("single_stage")
    t = np.linspace(0.0, 0.3, 31)
    hold = cablerobot.SampledTrajectory(t, np.tile(robot.home, (len(t), 1)))
    run = cablerobot.simulate(robot, hold, "open_loop", payload=0.2, model_payload=0.0)
    ee = 6 * robot.end_effector
    d = run.X[:, ee : ee + 3] - run.X_desired[:, ee : ee + 3]
    np.testing.assert_allclose(run.position_error, np.linalg.norm(d, axis=1), atol=1e-15)
    e_w = robot.limits["max_tracking_error"]
    assert np.abs(d[:, 2]).max() > 2 * e_w
    assert np.linalg.norm(d[:, :2], axis=1).max() < 0.1 * e_w
    assert run.violation["limit"] == "max_tracking_error"
    first = int(np.argmax(np.linalg.norm(d, axis=1) > e_w))
    assert run.violation["time"] == run.t[first]


def closed_form_capacity(robot, path, times):
    """Smallest payload at which |tau_k(m)| = tau_s (1 - |beta_k'| / omega_0) or
    T_k(m) = T_min somewhere on the path, with tau(m) = tau(0) + m (tau(1) - tau(0)) and
    T(m) likewise from the model's inverse dynamics of the desired motion."""
    X, Xd, Xdd = path.evaluate(times, robot)
    r = np.array([m["drum_radius"] for m in robot.motors])
    t_min = robot.limits["min_tension"]
    best, binding = math.inf, None
    for x, v, a in zip(X, Xd, Xdd):
        tau0, T0, _ = robot.inverse_dynamics(x, v, a, payload=0.0)
        tau1, T1, _ = robot.inverse_dynamics(x, v, a, payload=1.0)
        tauh = robot.inverse_dynamics(x, v, a, payload=0.5).torques
        np.testing.assert_allclose(tauh, 0.5 * (tau0 + tau1), atol=1e-12)  # affine in m
        dtau, dT = tau1 - tau0, T1 - T0
        available = envelope(robot, -(robot.cable_jacobian(x) @ v) / r)
        for k in range(robot.num_cables):
            # |tau0 + m dtau| = available: the root with m > 0 on the side dtau points to
            if dtau[k] != 0:
                m = (math.copysign(available[k], dtau[k]) - tau0[k]) / dtau[k]
                if 0 <= m < best:
                    best, binding = m, "torque"
            if dT[k] < 0:
                m = (t_min - T0[k]) / dT[k]
                if 0 <= m < best:
                    best, binding = m, "tension"
    return best, binding


def test_dlcc_of_a_fast_path_is_the_closed_form_capacity():
    robot = cablerobot.load_robot("single_stage")
    path = cablerobot.paper_path(radius=0.10, duration=5.0)
    options = RunOptions(duration=5.0, output_dt=0.005)
    res = find_dlcc(
        robot, path, "computed_torque", DLCCSettings(tolerance=0.002, simulation=options)
    )
    times = np.asarray(res.feasible_run.t)
    expected, binding = closed_form_capacity(robot, path, times)
    assert res.status == "converged"
    assert binding == "torque" and res.binding.constraint == "torque"
    # the bracket [payload_kg, upper_kg] holds the closed-form capacity (computed torque with
    # the exact model tracks to ~1e-8 m, so the run's torques are the inverse dynamics')
    assert res.payload_kg - 1e-4 <= expected <= res.upper_kg + 1e-4
    assert res.upper_kg - res.payload_kg <= 0.002
    # here the speed term matters: the binding motor turns at a large fraction of its free speed
    run = res.feasible_run
    omega_0 = np.array([m["free_speed"] for m in robot.motors])
    assert np.abs(np.asarray(run.motor_speeds) / omega_0).max() > 0.4
    # without the speed term the capacity would be far larger
    assert expected < 0.8 * closed_form_static_envelope(robot, path, times)


def closed_form_static_envelope(robot, path, times):
    """The same capacity with the stall torque as the limit at every speed."""
    X, Xd, Xdd = path.evaluate(times, robot)
    tau_s = np.array([m["stall_torque"] for m in robot.motors])
    best = math.inf
    for x, v, a in zip(X, Xd, Xdd):
        tau0 = robot.inverse_dynamics(x, v, a, payload=0.0).torques
        dtau = robot.inverse_dynamics(x, v, a, payload=1.0).torques - tau0
        for k in range(robot.num_cables):
            if dtau[k] != 0:
                m = (math.copysign(tau_s[k], dtau[k]) - tau0[k]) / dtau[k]
                if m >= 0:
                    best = min(best, m)
    return best
