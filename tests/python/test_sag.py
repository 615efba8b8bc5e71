"""Cables with weight (docs/sag.md): the bound catenary against scipy's integration of the
cable's equilibrium ODE, the sagging statics of CoGiRo against the inextensible catenary's
tension difference and the straight cables, the static capacity and the workspace as mu -> 0,
and the ``cablerobot sag`` command."""

from __future__ import annotations

import json
import math

import cablerobot
import numpy as np
import pytest
from cablerobot import _core, sag
from cablerobot.cli import main
from cablerobot.paper import studies
from cablerobot.workspace import analyse_poses
from scipy.integrate import solve_ivp

G = np.array([0.0, 0.0, -9.81])


def _shoot(H: float, Va: float, L0: float, EA: float, w: float) -> np.ndarray:
    """The end of the cable integrated along its unstrained length (RK45, tight tolerances)."""

    def rhs(_s: float, y: np.ndarray) -> np.ndarray:
        T = math.hypot(y[2], y[3])
        return np.array([y[2] / EA + y[2] / T, y[3] / EA + y[3] / T, 0.0, w])

    sol = solve_ivp(rhs, (0.0, L0), [0.0, 0.0, H, Va], rtol=1e-12, atol=1e-13)
    return np.asarray(sol.y[:2, -1])


@pytest.mark.parametrize(
    "start, end, tension, ea, w",
    [
        ((0, 0, 5), (6, 2, 1), 300.0, 1.5e6, 0.6),
        ((-7, -5, 5.4), (0.5, -0.5, 2.0), 120.0, 1.5e6, 0.6),
        ((0, 0, 0), (10, 0, 0), 100.0, 1.5e6, 0.6),
        ((0, 0, 0), (8, 0, 3), 40.0, math.inf, 2.0),  # inextensible, deep sag
    ],
)
def test_catenary_matches_the_integrated_equilibrium_ode(start, end, tension, ea, w):
    c = _core.sagging_cable(np.array(start, float), np.array(end, float), G, tension, ea, w)
    d = np.subtract(end, start, dtype=float)
    span, h = math.hypot(d[0], d[1]), d[2]
    assert c.T_start == pytest.approx(tension, rel=1e-12)
    reached = _shoot(c.H, c.V_start, c.unstrained_length, ea, w)
    assert np.allclose(reached, [span, h], atol=1e-8 * (span + abs(h)))
    # The vertical forces differ by the cable's weight; the end tangent carries T_end.
    assert c.V_end - c.V_start == pytest.approx(w * c.unstrained_length, rel=1e-12)
    horizontal = np.array([d[0], d[1], 0.0]) / span
    assert np.allclose(
        c.T_end * np.asarray(c.end_tangent), c.H * horizontal + c.V_end * np.array([0, 0, 1.0])
    )


def _cogiro(mu: float, ea: float | None = 1e6) -> cablerobot.Robot:
    return sag.with_cable_weight(cablerobot.load_robot("cogiro"), mu=mu, ea=ea)


def test_rigid_cogiro_tension_difference_is_the_weight_times_the_height():
    """Inextensible catenary: T_b - T_a = w (z_B - z_A) exactly (T = H cosh)."""
    robot = _cogiro(0.061, ea=None)
    X = robot.home.copy()
    X[:3] = [3.0, -2.0, 1.0]
    r = sag.report(robot, X)
    assert r.status.feasible and r.iterations >= 1
    points = robot.cable_points(X)
    for k, p in enumerate(points):
        p = np.asarray(p)
        dz = p[-1, 2] - p[-2, 2]
        assert r.end_tensions[k] - r.tensions[k] == pytest.approx(
            0.061 * 9.81 * dz, rel=1e-8, abs=1e-8
        )
    assert np.all(r.sag_ratio > 0) and np.all(r.end_angle > 0)


def test_vanishing_weight_gives_the_straight_tensions_and_capacities():
    straight = cablerobot.load_robot("cogiro")
    nearly = _cogiro(1e-8)
    X = straight.home.copy()
    X[:3] = [2.0, 1.0, 2.5]
    T0 = straight.static_tensions(X, payload=50.0)
    T1 = nearly.static_tensions(X, payload=50.0)
    assert np.allclose(T1, T0, rtol=1e-6)
    # The static capacity: bisection (sagging) against the closed form (straight).
    zero = np.zeros(6)
    t_min = straight.limits["min_tension"]
    c0, _ = studies.static_capacity_at(straight, X, zero, t_min)
    c1, _ = studies.static_capacity_at(nearly, X, zero, t_min)
    assert c1 == pytest.approx(c0, abs=2e-3)
    # The workspace's capacity goes through the same statics.
    poses = np.tile(X, (3, 1))
    poses[1, :3] = [-4.0, 3.0, 1.0]
    poses[2, :3] = [5.0, -4.0, 3.0]
    w0 = analyse_poses(straight, poses, capacity_max=3000.0, threads=1)
    w1 = analyse_poses(nearly, poses, capacity_max=3000.0, threads=1)
    assert np.allclose(w1.capacity, w0.capacity, atol=2e-3)
    assert np.array_equal(w1.wrench_feasible, w0.wrench_feasible)


def test_heavy_cables_change_the_statics_and_lower_the_capacity():
    straight = cablerobot.load_robot("cogiro")
    heavy = _cogiro(0.5)  # a 9 mm steel rope: about 0.4 kg/m
    X = straight.home.copy()
    X[:3] = [5.0, -4.0, 3.0]
    r = sag.report(heavy, X)
    assert np.max(np.abs(r.tensions - r.straight_tensions)) > 1.0
    w0 = analyse_poses(straight, X[None, :], capacity_max=3000.0, threads=1)
    w1 = analyse_poses(heavy, X[None, :], capacity_max=3000.0, threads=1)
    assert w1.capacity[0] < w0.capacity[0]
    X[:3] = [2.0, 1.0, 2.5]
    zero = np.zeros(6)
    t_min = heavy.limits["min_tension"]
    c0, _ = studies.static_capacity_at(straight, X, zero, t_min)
    c1, what = studies.static_capacity_at(heavy, X, zero, t_min)
    assert 0 < c1 < c0 and what != "none"


def test_cli_prints_a_row_per_cable(capsys):
    assert main(["sag", "cogiro", "--mu", "0.061", "--ea", "1e6", "--pose", "P=4,-3,1"]) == 0
    out = capsys.readouterr().out
    assert "cables with weight" in out and len(out.strip().splitlines()) == 2 + 8
    assert main(["sag", "cogiro", "--mu", "0.061", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["cables"]) == 8 and data["iterations"] >= 1
    assert all(0 < c["sag_ratio"] < 0.01 for c in data["cables"])


def test_with_cable_weight_keeps_the_robot_file_and_pickles():
    import pickle

    robot = _cogiro(0.061)
    again = pickle.loads(pickle.dumps(robot))
    X = robot.home
    assert np.array_equal(again.static_tensions(X), robot.static_tensions(X))
    assert sag.has_cable_weight(robot) and not sag.has_cable_weight(cablerobot.load_robot("cogiro"))
