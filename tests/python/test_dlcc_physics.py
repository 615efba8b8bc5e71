"""The DLCC search with the real closed-loop simulator.

- On a slow path (dynamics negligible) the DLCC equals the payload at which the static
  tensions first need more than the motors' torque-speed envelope, computed here
  independently from ``robot.static_tensions``, the motor data and the path.
- Tightening the accuracy bound never raises the DLCC.
- Each constraint, made the tightest on purpose, is the one reported as binding.
- Every search ends with a bracket no wider than its tolerance.

Runs are kept short (part of a slow path, coarse output) so that the file takes a minute or two.
"""

from __future__ import annotations

import math

import cablerobot
import numpy as np
import pytest
from cablerobot.dlcc import ConstraintSet, DLCCSettings, RunOptions, find_dlcc

pytestmark = pytest.mark.slow

# A slow path: the paper's circle stretched to 100 s (5 x slower, accelerations 25 x
# smaller); its first quarter (25 s, C turning 45 degrees) is simulated.
SLOW = dict(duration=100.0)
SIM_TIME = 25.0
OPTIONS = RunOptions(duration=SIM_TIME, output_dt=0.05)


def static_torque_capacity(robot, trajectory, times):
    """The payload at which, somewhere on the path, a motor holding the static tensions
    reaches its torque-speed envelope: r T_i(m) = tau_s (1 - |beta_i'| / omega_0), with
    T(m) = T(0) + m (T(1) - T(0)) (statics are affine in the payload). Independent of the
    simulator and of cablerobot.dlcc."""
    X, Xd, _ = trajectory.evaluate(times, robot)
    best = math.inf
    where = None
    for k, (x, xd) in enumerate(zip(X, Xd, strict=True)):
        t0 = robot.static_tensions(x, payload=0.0)
        t1 = robot.static_tensions(x, payload=1.0) - t0
        # motor speed from the cable rates: beta' = -(L X') / r
        rate = robot.cable_jacobian(x) @ xd
        for i, motor in enumerate(robot.motors):
            speed = abs(rate[i]) / motor["drum_radius"]
            available = motor["stall_torque"] * (1 - speed / motor["free_speed"])
            if t1[i] > 0:
                m = (available / motor["drum_radius"] - t0[i]) / t1[i]
                if m < best:
                    best, where = m, (i, times[k])
    return best, where


def static_tension_capacity(robot, trajectory, times, t_min=0.0):
    """The payload at which a static tension that falls with the payload reaches T_min."""
    X, _, _ = trajectory.evaluate(times, robot)
    best, where = math.inf, None
    for k, x in enumerate(X):
        t0 = robot.static_tensions(x, payload=0.0)
        t1 = robot.static_tensions(x, payload=1.0) - t0
        for i in np.flatnonzero(t1 < 0):
            m = (t0[i] - t_min) / -t1[i]
            if m < best:
                best, where = m, (int(i), times[k])
    return best, where


@pytest.mark.parametrize("robot_name", ["single_stage", "dual_stage"])
def test_slow_path_dlcc_is_the_static_torque_limit(robot_name):
    robot = cablerobot.load_robot(robot_name)
    path = cablerobot.paper_path(**SLOW)
    res = find_dlcc(robot, path, "sdre", DLCCSettings(tolerance=0.01, simulation=OPTIONS))
    times = np.asarray(res.feasible_run.t)
    expected, (motor, _) = static_torque_capacity(robot, path, times)
    assert res.status == "converged"
    assert res.payload_kg == pytest.approx(expected, rel=0.02)
    assert res.upper_kg - res.payload_kg <= 0.01
    assert res.binding.constraint == "torque"
    # the binding motor is one that carries the largest static load
    t0 = robot.static_tensions(robot.home, payload=expected)
    assert t0[res.binding.index[0]] == pytest.approx(t0.max(), rel=0.05)
    assert res.load_factor == pytest.approx(1.0, abs=0.1)
    assert res.feasible_run.t[-1] == pytest.approx(SIM_TIME)


def test_tightening_accuracy_never_raises_dlcc():
    # SDRE with the payload unknown to the controller: the end-effector sags in proportion to
    # the weight it does not know, so the accuracy bound decides; with a loose bound the torque.
    robot = cablerobot.load_robot("single_stage")
    path = cablerobot.paper_path()
    opts = RunOptions(duration=2.0, output_dt=0.01)
    caps = []
    for e_w in (0.05, 4e-3, 2e-3, 1e-3, 5e-4):
        res = find_dlcc(
            robot,
            path,
            "sdre",
            DLCCSettings(
                constraints=ConstraintSet(max_tracking_error=e_w),
                model_payload=0.0,
                tolerance=0.01,
                probe_payload=0.1,
                simulation=opts,
            ),
        )
        assert res.status == "converged"
        assert res.upper_kg - res.payload_kg <= 0.01
        caps.append((e_w, res.payload_kg, res.binding.constraint))
    values = [c[1] for c in caps]
    assert all(b <= a for a, b in zip(values, values[1:], strict=False)), caps
    assert caps[0][2] == "torque" and caps[-1][2] == "accuracy", caps
    # with the accuracy binding, the sag is about proportional to the unknown payload
    assert values[-1] == pytest.approx(values[-2] / 2, rel=0.15), caps


def test_accuracy_made_tightest_is_binding():
    robot = cablerobot.load_robot("single_stage")
    res = find_dlcc(
        robot,
        cablerobot.paper_path(),
        "sdre",
        DLCCSettings(
            model_payload=0.0,
            tolerance=0.01,
            probe_payload=0.1,
            simulation=RunOptions(duration=2.0, output_dt=0.01),
        ),
    )
    assert res.binding.constraint == "accuracy"
    assert res.binding.index == ()
    assert 0 < res.binding.excess < 1e-4  # just above e_w at the infeasible end
    assert res.margins["accuracy"].excess <= 0
    assert res.accuracy_factor == pytest.approx(1.0, abs=0.05)
    assert res.upper_kg - res.payload_kg <= 0.01
    # the open loop, without feedback, leaves the band with a far smaller unknown payload;
    # accuracy only: one closed-loop run per payload (none repeated), early stops kept
    calls = []

    def counting(*args, **kwargs):
        calls.append(kwargs)
        return cablerobot.simulate(*args, **kwargs)

    ol = find_dlcc(
        robot,
        cablerobot.paper_path(),
        "open_loop",
        DLCCSettings(
            constraints=ConstraintSet.only("accuracy"),
            model_payload=0.0,
            tolerance=1e-4,
            probe_payload=0.01,
            simulation=RunOptions(duration=2.0, output_dt=0.01),
        ),
        simulator=counting,
    )
    assert ol.binding.constraint == "accuracy"
    assert 0 < ol.payload_kg < res.payload_kg / 5
    assert len(calls) == ol.num_runs
    assert all(c["constraints"] == ConstraintSet.only("accuracy") for c in calls)
    assert all(c["stop_on_violation"] for c in calls[1:])
    assert any(s.stopped_early for s in ol.history)
    assert all(not s.feasible for s in ol.history if s.stopped_early)


def test_tension_made_tightest_is_binding():
    # B held off to the side of C: the end-effector's cables pull B sideways, and one q cable
    # unloads as the payload grows (its static tension falls to zero at a known payload).
    # (Near C's start only: further round the circle that q cable slackens without payload.)
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path(middle="fixed", middle_offset=(0.10, 0.0, -0.34), duration=400.0)
    res = find_dlcc(
        robot,
        path,
        "sdre",
        DLCCSettings(tolerance=0.01, simulation=RunOptions(duration=4.0, output_dt=0.01)),
    )
    times = np.asarray(res.feasible_run.t)
    expected, (cable, _) = static_tension_capacity(robot, path, times)
    torque_cap, _ = static_torque_capacity(robot, path, times)
    assert expected < torque_cap / 2
    assert res.binding.constraint == "tension"
    assert res.binding.index == (cable,)
    assert res.binding.names == (robot.cable_names[cable],)
    assert res.payload_kg == pytest.approx(expected, rel=0.02)
    assert res.upper_kg - res.payload_kg <= 0.01


def test_interference_made_tightest_is_binding():
    # Open loop with the payload unknown: the platforms sink and the closest pair of cables
    # (q6 and v6w5) comes closer. d_min is set between the closest distance without payload
    # and with 0.5 kg, so interference must bind in between (accuracy switched off).
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path(**SLOW)

    def closest(m):
        run = cablerobot.simulate(
            robot,
            path,
            "open_loop",
            payload=m,
            model_payload=0.0,
            duration=SIM_TIME,
            output_dt=0.05,
        )
        return float(run.min_cable_distance.min())

    d0, d1 = closest(0.0), closest(0.5)
    assert d1 < d0 - 5e-4, (d0, d1)
    d_min = 0.5 * (d0 + d1)
    res = find_dlcc(
        robot,
        path,
        "open_loop",
        DLCCSettings(
            constraints=ConstraintSet(accuracy=False, min_cable_distance=d_min),
            model_payload=0.0,
            tolerance=0.01,
            probe_payload=0.1,
            simulation=OPTIONS,
        ),
    )
    assert res.binding.constraint == "interference"
    assert res.binding.value < d_min <= res.margins["interference"].value
    pair = set(res.binding.names)
    assert pair == {"q6", "v6w5"}, res.binding.describe()
    assert 0.05 < res.payload_kg < 0.5
    assert res.upper_kg - res.payload_kg <= 0.01
