"""Trajectories: the paper's equations literally, derivatives by finite differences, the
spline against SciPy's CubicSpline, the middle-platform options, pickling and bad input."""

from __future__ import annotations

import pickle

import cablerobot
import numpy as np
import pytest
from scipy.interpolate import CubicSpline


def paper_equations(t):
    """Eqs. 29-30 of the paper, written out."""
    t = np.asarray(t, dtype=float)
    first = t <= 10
    theta = np.where(first, np.pi * t**2 / 100, np.pi * (t - 20) ** 2 / 100)
    x = 0.05 * np.cos(theta)
    y = np.where(first, 0.05 * np.sin(theta), -0.05 * np.sin(theta))
    psi = 0.03 * np.sin(np.pi * t / 2)
    return x, y, psi


def test_paper_path_is_equations_29_and_30(dual, single):
    t = np.array([0.0, 0.5, 3.3, 9.99, 10.0, 10.01, 14.2, 19.5, 20.0])
    x, y, psi = paper_equations(t)
    for robot, c in ((dual, 6), (single, 0)):
        X, Xd, Xdd = cablerobot.paper_path(rotation=True).evaluate(t, robot)
        assert X.shape == (len(t), robot.num_coordinates)
        np.testing.assert_allclose(X[:, c], x, atol=1e-15)
        np.testing.assert_allclose(X[:, c + 1], y, atol=1e-15)
        np.testing.assert_allclose(X[:, c + 2], -0.45, atol=0)
        np.testing.assert_allclose(X[:, c + 3], psi, atol=1e-15)
        np.testing.assert_array_equal(X[:, c + 4 : c + 6], 0.0)
    # Without rotation psi stays zero; B fixed 0.20 m below A with zero angles.
    X, Xd, Xdd = cablerobot.paper_path().evaluate(t, dual)
    np.testing.assert_array_equal(X[:, 9], 0.0)
    np.testing.assert_array_equal(X[:, :6], np.tile([0, 0, -0.2, 0, 0, 0], (len(t), 1)))
    np.testing.assert_array_equal(Xd[:, :6], 0.0)


@pytest.mark.parametrize("middle", ["fixed", "follow"])
def test_derivatives_match_finite_differences(dual, middle):
    path = cablerobot.paper_path(rotation=True, middle=middle, middle_scale=0.7)
    t = np.array([0.7, 4.1, 8.8, 12.3, 17.9])
    h = 1e-5
    X, Xd, Xdd = path.evaluate(t, dual)
    Xp, Xdp, _ = path.evaluate(t + h, dual)
    Xm, Xdm, _ = path.evaluate(t - h, dual)
    np.testing.assert_allclose((Xp - Xm) / (2 * h), Xd, atol=1e-9)
    np.testing.assert_allclose((Xdp - Xdm) / (2 * h), Xdd, atol=1e-9)


def test_follow_scales_c_horizontal_motion(dual):
    path = cablerobot.paper_path(
        middle="follow", middle_offset=(0.01, -0.02, -0.25), middle_scale=0.5
    )
    X, Xd, Xdd = path.evaluate(np.linspace(0.0, 20.0, 41), dual)
    np.testing.assert_allclose(X[:, 0], 0.5 * X[:, 6] + 0.01, atol=1e-15)
    np.testing.assert_allclose(X[:, 1], 0.5 * X[:, 7] - 0.02, atol=1e-15)
    np.testing.assert_array_equal(X[:, 2], -0.25)
    np.testing.assert_allclose(Xdd[:, :2], 0.5 * Xdd[:, 6:8], atol=1e-15)


def test_user_middle_trajectory(dual):
    t = np.linspace(0.0, 20.0, 21)
    B = np.zeros((21, 6))
    B[:, 2] = -0.2 - 0.01 * np.sin(np.pi * t / 20)
    middle = cablerobot.SampledTrajectory(t, B)
    path = cablerobot.paper_path(middle=middle)
    X, _, _ = path.evaluate(t, dual)
    np.testing.assert_allclose(X[:, 2], B[:, 2], atol=1e-15)
    with pytest.raises(ValueError, match="6 coordinates"):
        cablerobot.paper_path(middle=cablerobot.SampledTrajectory(t, np.zeros((21, 3))))


def test_a_shorter_duration_is_the_same_path_faster(dual):
    slow = cablerobot.paper_path(rotation=True)
    fast = cablerobot.paper_path(rotation=True, duration=5.0)
    X_slow, Xd_slow, _ = slow.evaluate(8.0, dual)
    X_fast, Xd_fast, _ = fast.evaluate(2.0, dual)
    np.testing.assert_allclose(X_fast, X_slow, atol=1e-15)
    np.testing.assert_allclose(Xd_fast, 4.0 * Xd_slow, atol=1e-14)


@pytest.mark.parametrize("boundary", ["natural", "clamped"])
def test_sampled_trajectory_is_scipys_cubic_spline(boundary):
    rng = np.random.default_rng(3)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.3, 30))])
    X = rng.normal(size=(31, 4))
    spline = cablerobot.SampledTrajectory(t, X, boundary=boundary)
    reference = CubicSpline(t, X, bc_type=boundary if boundary == "natural" else "clamped")
    s = np.linspace(0.0, t[-1], 577)
    got, got_d, got_dd = spline.evaluate(s)
    np.testing.assert_allclose(got, reference(s), atol=1e-11)
    np.testing.assert_allclose(got_d, reference(s, 1), atol=1e-10)
    np.testing.assert_allclose(got_dd, reference(s, 2), atol=1e-9)
    assert spline.duration == t[-1]
    assert spline.num_coordinates == 4


def test_trajectories_pickle_and_compare():
    t = np.linspace(0.0, 1.0, 5)
    sampled = cablerobot.SampledTrajectory(t, np.outer(t, [1.0, 2.0]))
    path = cablerobot.paper_path(rotation=True, middle=sampled.__class__(t, np.zeros((5, 6))))
    for item in (sampled, path, cablerobot.paper_path()):
        assert pickle.loads(pickle.dumps(item)) == item
    assert sampled != cablerobot.SampledTrajectory(t, np.outer(t, [1.0, 2.5]))
    assert not sampled.t.flags.writeable


def test_bad_trajectories_are_rejected(dual):
    with pytest.raises(ValueError, match="strictly increasing"):
        cablerobot.SampledTrajectory([0.0, 1.0, 1.0], np.zeros((3, 2)))
    with pytest.raises(ValueError, match="t must start at 0"):
        cablerobot.SampledTrajectory([0.5, 1.0], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="expected \\(3, n\\)"):
        cablerobot.SampledTrajectory([0.0, 1.0, 2.0], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="boundary"):
        cablerobot.SampledTrajectory([0.0, 1.0], np.zeros((2, 2)), boundary="periodic")
    with pytest.raises(ValueError, match="finite"):
        cablerobot.SampledTrajectory([0.0, 1.0], [[0.0], [np.nan]])
    with pytest.raises(ValueError, match="middle must be"):
        cablerobot.paper_path(middle="hover")
    with pytest.raises(ValueError, match="duration"):
        cablerobot.paper_path(duration=0.0)
    with pytest.raises(ValueError, match="middle_offset"):
        cablerobot.paper_path(middle_offset=(0.0, 0.0))
    with pytest.raises(ValueError, match="needs the robot"):
        cablerobot.paper_path().evaluate(1.0)
    with pytest.raises(ValueError, match="coordinates"):
        cablerobot.SampledTrajectory([0.0, 1.0], np.zeros((2, 3))).to_core(dual)
