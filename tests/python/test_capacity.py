"""The closed-form path capacity (cablerobot.capacity) against an independent brute-force
bisection with the model's inverse dynamics, and against the closed-loop DLCC of the SDRE that
knows the payload (the capacity of a perfectly tracking controller should be within 1 % of it,
with the same binding motor)."""

from __future__ import annotations

import math

import cablerobot
import numpy as np
import pytest
from cablerobot.capacity import path_capacity
from cablerobot.dlcc import DLCCSettings, find_dlcc


def _feasible(robot, X, Xd, Xdd, m: float) -> bool:
    t_min = robot.limits["min_tension"]
    for x, xd, xdd in zip(X, Xd, Xdd):
        tau, T, _ = robot.inverse_dynamics(x, xd, xdd, payload=m)
        env = robot.torque_limits(robot.motor_speeds(x, xd))
        if np.any(np.abs(tau) > env) or np.any(T < t_min):
            return False
    return True


def _bisect(robot, path, dt: float) -> float:
    times = np.arange(0.0, path.duration + 1e-9, dt)
    X, Xd, Xdd = path.evaluate(times, robot)
    lo, hi = 0.0, 1.0
    while _feasible(robot, X, Xd, Xdd, hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1e-12 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _feasible(robot, X, Xd, Xdd, mid) else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize(
    "name, middle",
    [("single_stage", "fixed"), ("dual_stage", "fixed"), ("dual_stage", "follow")],
)
def test_equals_bisection_with_the_same_inverse_dynamics(name, middle):
    robot = cablerobot.load_robot(name)
    path = cablerobot.paper_path(
        middle=middle, middle_offset=(0.0, 0.0, -0.40 if middle == "follow" else -0.20)
    )
    fast = path_capacity(robot, path, sample_dt=0.25, stride=1)
    assert fast.status == "bounded"
    reference = _bisect(robot, path, 0.25)
    assert fast.payload_kg == pytest.approx(reference, rel=1e-9)


def _dlcc(robot, path):
    return find_dlcc(robot, path, "sdre", DLCCSettings())


@pytest.mark.parametrize(
    "name, middle, z",
    [
        ("single_stage", "fixed", -0.20),
        ("dual_stage", "fixed", -0.20),
        ("dual_stage", "follow", -0.40),
    ],
)
def test_within_one_percent_of_the_closed_loop_dlcc_same_binding(name, middle, z):
    robot = cablerobot.load_robot(name)
    path = cablerobot.paper_path(middle=middle, middle_offset=(0.0, 0.0, z))
    fast = path_capacity(robot, path)
    res = _dlcc(robot, path)
    assert res.status == "converged"
    assert fast.payload_kg == pytest.approx(res.payload_kg, rel=0.01)
    # the closed loop's bracket contains the fast capacity (to the tolerance)
    assert res.payload_kg - 0.01 <= fast.payload_kg <= res.upper_kg + 0.01
    assert res.binding.constraint == fast.binding.constraint == "torque"
    assert res.binding.index == (fast.binding.index,)
    # the first sample the fast capacity predicts to break at the closed loop's infeasible
    # payload is where that run broke first (within two output samples)
    at_upper = path_capacity(
        robot, path, stride=1, binding_tolerance=max(res.upper_kg - fast.payload_kg, 0.0)
    )
    assert at_upper.binding.index == fast.binding.index
    assert abs(res.binding.first_violation_time - at_upper.binding.time) <= 0.002 + 1e-9
    # the fast capacity is the search's first guess: no probe run, and the bracket closes
    # around it in two runs after the no-load run
    phases = [s.phase for s in res.history]
    assert "probe" not in phases
    assert res.num_runs == 3, phases


def test_margins_and_feasibility_report():
    robot = cablerobot.load_robot("dual_stage")
    cap = path_capacity(robot, cablerobot.paper_path(), sample_dt=0.01, margins=True)
    mg = cap.margins
    assert mg is not None and mg.torque_margin.shape == (2001, 12)
    assert mg.torque_margin.min() == pytest.approx(0.0, abs=1e-12)
    assert np.all(mg.torque_margin_at(0.0) > mg.torque_margin_at(cap.payload_kg) - 1e-12)
    assert cap.path_feasible and cap.interference_ok
    assert cap.min_cable_distance == pytest.approx(mg.cable_distance.min())
    assert cap.binding.name == robot.cable_names[cap.binding.index]
    assert "motor" in cap.describe()
    # the closed loop's own interference monitor sees the same clearance along the path
    run = cablerobot.simulate(robot, cablerobot.paper_path(), "sdre", payload=0.0, output_dt=0.01)
    assert float(np.min(run.min_cable_distance)) == pytest.approx(cap.min_cable_distance, rel=1e-6)


def test_unknown_payload_gives_no_first_guess():
    from cablerobot.capacity import dlcc_first_guess

    robot = cablerobot.load_robot("single_stage")
    path = cablerobot.paper_path()
    assert dlcc_first_guess(robot, path, DLCCSettings(model_payload=0.0)) is None
    guess = dlcc_first_guess(robot, path, DLCCSettings())
    assert guess is not None and math.isfinite(guess)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"sample_dt": 0.0}, "sample_dt"),
        ({"sample_dt": "x"}, "sample_dt"),
        ({"stride": 0}, "stride"),
        ({"duration": 50.0}, "duration"),
        ({"min_cable_distance": -1.0}, "min_cable_distance"),
        ({"torque": "yes"}, "torque"),
    ],
)
def test_bad_arguments_are_named(kwargs, match):
    robot = cablerobot.load_robot("dual_stage")
    with pytest.raises(ValueError, match=match):
        path_capacity(robot, cablerobot.paper_path(), **kwargs)
