"""Tension distribution within bounds against SciPy: the QP against ``minimize`` (SLSQP), the
feasibility of the default (QP) distribution against an LP (``linprog``, HiGHS) on a few
hundred random poses of the 8-cable CoGiRo, the closed form within bounds and equal to the QP
where it clamps nothing, the equality to 1e-9 everywhere, the typed infeasibility report."""

from __future__ import annotations

import cablerobot
import numpy as np
import pytest
from cablerobot import tensions
from scipy.optimize import linprog, minimize


@pytest.fixture(scope="module")
def cogiro():
    return cablerobot.load_robot("cogiro")


def _random_problem(robot, rng):
    X = np.asarray(robot.home, dtype=float).copy()
    X[:3] += rng.uniform([-5.0, -3.5, -1.0], [5.0, 3.5, 2.0])
    X[3:] += rng.uniform(-0.15, 0.15, 3)
    L = np.asarray(robot.cable_jacobian(X))
    D = np.asarray(robot.evaluate(X, np.zeros(6), payload=float(rng.uniform(0, 300)))["D"])
    w = -D + rng.normal(0.0, 1000.0, 6) * np.array([1, 1, 1, 0.3, 0.3, 0.3])
    return X, L, w


def _lp_margin(L, w, lo, hi):
    """Largest t with lo + t <= T <= hi - t and L^T T = w (negative: infeasible), by linprog."""
    m = L.shape[0]
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.block([[-np.eye(m), np.ones((m, 1))], [np.eye(m), np.ones((m, 1))]])
    b_ub = np.concatenate([-lo, hi])
    A_eq = np.hstack([L.T, np.zeros((L.shape[1], 1))])
    res = linprog(
        c,
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=A_eq,
        b_eq=w,
        bounds=[(None, None)] * m + [(None, 1e4)],
        method="highs",
    )
    assert res.status == 0, res.message
    return res.x[-1]


def _slsqp(L, w, lo, hi, ref, W, x0):
    # in kN, so that SLSQP's tolerances fit the problem's scale
    s = 1e-3
    res = minimize(
        lambda y: 0.5 * np.sum(W * (y - s * ref) ** 2),
        x0=s * x0,
        jac=lambda y: W * (y - s * ref),
        constraints=[{"type": "eq", "fun": lambda y: L.T @ y - s * w, "jac": lambda y: L.T}],
        bounds=list(zip(s * lo, s * hi)),
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 2000},
    )
    res.x = res.x / s
    return res


def test_feasibility_agrees_with_an_lp_on_random_poses(cogiro):
    rng = np.random.default_rng(7)
    lo, hi = tensions.tension_bounds(cogiro)
    assert np.allclose(lo, 100.0) and np.allclose(hi, 5000.0)
    counts = {True: 0, False: 0}
    for _ in range(300):
        X, L, w = _random_problem(cogiro, rng)
        d = tensions.distribute_tensions(cogiro, X, w)
        assert d.method == "qp"
        np.testing.assert_allclose(L.T @ d.tensions, w, atol=1e-9 * (1 + np.abs(w).max()))
        margin = _lp_margin(L, w, lo, hi)
        if abs(margin) < 1e-6 * hi.max():
            continue  # on the boundary to the LP's tolerance
        assert d.feasible == (margin > 0), (margin, d.message)
        counts[d.feasible] += 1
        if d.feasible:
            assert np.all(d.tensions >= lo - 1e-9) and np.all(d.tensions <= hi + 1e-9)
        else:
            assert d.proven and d.cable is not None
            assert "no tension distribution within the bounds exists" in d.message
            assert d.bound == (hi[d.cable] if d.upper else lo[d.cable])
    assert counts[True] > 50 and counts[False] > 50, counts


def test_qp_matches_scipy_minimize(cogiro):
    rng = np.random.default_rng(8)
    lo, hi = tensions.tension_bounds(cogiro)
    compared = active = 0
    for _ in range(60):
        X, L, w = _random_problem(cogiro, rng)
        ref = lo + rng.uniform(0, 2000, 8)
        W = rng.uniform(0.5, 2.0, 8)
        d = tensions.solve_distribution(L, w, lo, hi, reference=ref, weights=W)
        if not d.feasible:
            continue
        res = _slsqp(L, w, lo, hi, ref, W, np.clip(d.tensions + rng.normal(0, 50, 8), lo, hi))
        assert res.success, res.message
        # SLSQP's answer to its own tolerance, then polished on SLSQP's active set: the exact
        # equality-constrained minimum with the bounds SLSQP found active held fixed.
        np.testing.assert_allclose(d.tensions, res.x, rtol=0, atol=1e-6 * np.abs(res.x).max())
        at_lo = np.isclose(res.x, lo, rtol=0, atol=1e-5)
        at_hi = np.isclose(res.x, hi, rtol=0, atol=1e-5)
        fixed = at_lo | at_hi
        T = np.where(at_lo, lo, np.where(at_hi, hi, 0.0))
        F = ~fixed
        A = L.T[:, F]
        rhs = w - L.T[:, fixed] @ T[fixed]
        # min 1/2 sum_F W (T - ref)^2, A T_F = rhs: T_F = ref_F + W^-1 A^T y
        Winv = 1.0 / W[F]
        y = np.linalg.solve(A @ np.diag(Winv) @ A.T, rhs - A @ ref[F])
        T[F] = ref[F] + Winv * (A.T @ y)
        np.testing.assert_allclose(d.tensions, T, rtol=0, atol=1e-6)
        np.testing.assert_allclose(L.T @ d.tensions, w, atol=1e-9 * (1 + np.abs(w).max()))
        compared += 1
        active += int(
            np.any(np.isclose(d.tensions, lo, atol=1e-7) | np.isclose(d.tensions, hi, atol=1e-7))
        )
    assert compared > 30 and active > 5, (compared, active)


def test_closed_form_within_bounds_and_equal_to_the_qp_where_unclamped(cogiro):
    rng = np.random.default_rng(9)
    lo, hi = tensions.tension_bounds(cogiro)
    mid = 0.5 * (lo + hi)
    unclamped = clamped = 0
    for _ in range(200):
        X, L, w = _random_problem(cogiro, rng)
        cf = tensions.distribute_tensions(cogiro, X, w, method="closed_form")
        np.testing.assert_allclose(L.T @ cf.tensions, w, atol=1e-9 * (1 + np.abs(w).max()))
        if not cf.feasible:
            assert not cf.proven
            continue
        assert np.all(cf.tensions >= lo - 1e-9) and np.all(cf.tensions <= hi + 1e-9)
        at_bound = np.isclose(cf.tensions, lo, rtol=0, atol=1e-9) | np.isclose(
            cf.tensions, hi, rtol=0, atol=1e-9
        )
        if not at_bound.any():
            # nearest distribution around the middle, by SciPy's least squares
            T = mid + np.linalg.lstsq(L.T, w - L.T @ mid, rcond=None)[0]
            np.testing.assert_allclose(cf.tensions, T, atol=1e-6)
            unclamped += 1
        else:
            clamped += 1
    assert unclamped > 20 and clamped > 5, (unclamped, clamped)


def test_square_robot_keeps_the_unique_solution_and_reports_negative_tensions():
    dual = cablerobot.load_robot("dual_stage")
    Xdd = np.zeros(12)
    Xdd[8] = -15.0
    result = tensions.inverse_dynamics(dual, dual.home, np.zeros(12), Xdd)
    torques, T, _ = dual.inverse_dynamics(dual.home, np.zeros(12), Xdd)
    np.testing.assert_array_equal(result.distribution.tensions, T)
    assert not result.distribution.feasible and result.distribution.proven
    assert T.min() < 0
    assert "cable '" in result.distribution.message


def test_bad_method_is_a_value_error(cogiro):
    with pytest.raises(ValueError, match="method"):
        tensions.distribute_tensions(cogiro, cogiro.home, np.zeros(6), method="lp")
