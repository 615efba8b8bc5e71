"""Tests of cablerobot.solve_care / CareSolver: SciPy agreement (random systems, the CAREX
collection, the generalised form), closed forms, indefinite Q, accuracy estimates, properties,
warm starts, threads, errors."""

from __future__ import annotations

import ast
import pathlib
import pickle
import threading
import warnings

import cablerobot
import numpy as np
import pytest
import scipy.linalg as sla
from cablerobot import CareError, CareOptions, CareSolver, solve_care
from scipy.sparse.linalg import LinearOperator, onenormest


def gain_matrix(B, R):
    return B @ np.linalg.solve(R, B.T)


def relative_residual(A, B, Q, R, X):
    G = gain_matrix(B, R)
    P = X @ A
    XGX = X @ G @ X
    res = P + P.T - XGX + Q
    return np.linalg.norm(res) / (np.linalg.norm(Q) + 2 * np.linalg.norm(P) + np.linalg.norm(XGX))


def care_condition(A, B, Q, R, X):
    """Relative condition estimate of the CARE (Byers' bound form).

    kappa = ||Omega^-1||_1 (||Q|| + 2 ||A|| ||X|| + ||G|| ||X||^2) / ||X||, Omega the closed-loop
    Lyapunov operator D -> Acl^T D + D Acl; ||Omega^-1||_1 by Higham's 1-norm estimator.
    """
    n = A.shape[0]
    G = gain_matrix(B, R)
    Acl = A - G @ X

    def inverse(v):
        V = np.asarray(v).reshape(n, n)
        return sla.solve_continuous_lyapunov(Acl.T, V).ravel()

    def inverse_adjoint(v):
        V = np.asarray(v).reshape(n, n)
        return sla.solve_continuous_lyapunov(Acl, V).ravel()

    op = LinearOperator((n * n, n * n), matvec=inverse, rmatvec=inverse_adjoint, dtype=float)
    omega_inv = onenormest(op) if n > 1 else 1.0 / abs(2 * Acl[0, 0])
    norm = lambda M: np.linalg.norm(M, 1)  # noqa: E731
    xn = norm(X)
    return omega_inv * (norm(Q) + 2 * norm(A) * xn + norm(G) * xn**2) / xn


def random_problem(rng, n, m):
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((n, n))
    Q = C.T @ C + 0.1 * np.eye(n)
    D = rng.standard_normal((m, m))
    R = D.T @ D + np.eye(m)
    return A, B, Q, R


def is_hurwitz(M):
    return np.linalg.eigvals(M).real.max() < 0


SIZES = [
    (n, m)
    for n in (1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 30, 40, 50, 60)
    for m in sorted({1, max(1, n // 4), max(1, n // 2), n})
]


def test_agrees_with_scipy_on_random_systems():
    rng = np.random.default_rng(2024)
    compared = 0
    total = 0
    for n, m in SIZES + SIZES:
        A, B, Q, R = random_problem(rng, n, m)
        try:
            X_ref = sla.solve_continuous_are(A, B, Q, R)
        except (np.linalg.LinAlgError, ValueError):
            continue  # SciPy itself cannot solve it (single-input, large n)
        total += 1
        kappa = care_condition(A, B, Q, R, X_ref)
        try:
            X, info = solve_care(A, B, Q, R, return_info=True)
        except CareError:
            assert kappa > 1e8, (n, m, kappa)  # only hopeless problems may be rejected
            continue
        # Always: residual small (no worse than SciPy's on ill-conditioned ones), properties hold.
        scipy_residual = relative_residual(A, B, Q, R, X_ref)
        assert info.relative_residual <= max(1e-12, 10 * scipy_residual), (n, m, kappa)
        assert np.array_equal(X, X.T)
        assert is_hurwitz(A - B @ np.linalg.solve(R, B.T @ X)), (n, m)
        # Well conditioned: the first-order error bound kappa * eps is below 1e-9.
        if kappa * np.finfo(float).eps <= 1e-9:
            compared += 1
            diff = np.linalg.norm(X - X_ref) / np.linalg.norm(X_ref)
            assert diff <= 1e-9, (n, m, kappa, diff)
    # The comparison must not be vacuous.
    assert compared >= 0.6 * total and compared >= 60, (compared, total)


@pytest.mark.parametrize("a", [-3.0, -0.5, 0.0, 0.7, 4.0])
@pytest.mark.parametrize("b", [0.3, 1.0, -2.0])
def test_scalar_closed_form(a, b):
    q, r = 2.5, 0.4
    expected = (a + np.sqrt(a**2 + b**2 * q / r)) * r / b**2
    X, info = solve_care([[a]], [[b]], [[q]], [[r]], return_info=True)
    assert X[0, 0] == pytest.approx(expected, rel=1e-13)
    assert info.closed_loop_abscissa == pytest.approx(-np.sqrt(a**2 + b**2 * q / r), rel=1e-12)
    assert info.schur_method and not info.warm_start


def test_scalar_inputs_are_accepted():
    assert solve_care(0.0, 1.0, 1.0, 1.0)[0, 0] == pytest.approx(1.0)


def test_double_integrator_closed_form():
    q1, q2, r = 3.0, 0.5, 0.2
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    x2 = np.sqrt(q1 * r)
    x3 = np.sqrt(r * (2 * x2 + q2))
    expected = np.array([[x2 * x3 / r, x2], [x2, x3]])
    X = solve_care(A, B, np.diag([q1, q2]), [[r]])
    np.testing.assert_allclose(X, expected, rtol=1e-13)
    solver = CareSolver()
    solver.solve(A, B, np.diag([q1, q2]), [[r]])
    np.testing.assert_allclose(solver.gain, [[x2 / r, x3 / r]], rtol=1e-13)


def test_diagonal_system_closed_form():
    a = np.array([-2.0, 0.0, 1.0, 3.0, -0.1])
    b = np.array([1.0, 0.5, -2.0, 1e-2, 4.0])
    q = np.array([1.0, 2.0, 0.5, 10.0, 1e-3])
    r = np.array([0.1, 1.0, 3.0, 1e-3, 2.0])
    expected = (a + np.sqrt(a**2 + b**2 * q / r)) * r / b**2
    X = solve_care(np.diag(a), np.diag(b), np.diag(q), np.diag(r))
    np.testing.assert_allclose(X, np.diag(expected), rtol=1e-12, atol=1e-12 * expected.max())


@pytest.mark.parametrize("n,m", [(3, 1), (12, 4), (24, 12), (45, 20)])
def test_properties(n, m):
    rng = np.random.default_rng(n)
    A, B, Q, R = random_problem(rng, n, m)
    X, info = solve_care(A, B, Q, R, return_info=True)
    assert relative_residual(A, B, Q, R, X) < 1e-12
    assert info.relative_residual == pytest.approx(relative_residual(A, B, Q, R, X), abs=1e-13)
    assert np.array_equal(X, X.T)
    assert np.linalg.eigvalsh(X).min() > 0  # Q > 0: X > 0
    K = np.linalg.solve(R, B.T @ X)
    abscissa = np.linalg.eigvals(A - B @ K).real.max()
    assert abscissa < 0
    assert info.closed_loop_abscissa == pytest.approx(abscissa, rel=1e-6)


@pytest.mark.parametrize("n", [2, 8, 24])
def test_warm_start_from_perturbed_solution(n):
    rng = np.random.default_rng(100 + n)
    A, B, Q, R = random_problem(rng, n, max(1, n // 2))
    X = solve_care(A, B, Q, R)
    E = rng.standard_normal((n, n))
    X0 = X + 1e-3 * np.linalg.norm(X) * (E + E.T) / np.linalg.norm(E + E.T)
    Xw, info = solve_care(A, B, Q, R, X0=X0, return_info=True)
    np.testing.assert_allclose(Xw, X, rtol=0, atol=1e-10 * np.linalg.norm(X))
    assert info.warm_start and not info.fallback and info.iterations >= 1
    assert info.relative_residual <= 1e-12


def test_non_stabilising_warm_start_falls_back():
    # 2x - x^2 + 1 = 0: x = 1 - sqrt(2) solves the CARE but is not stabilising.
    X, info = solve_care(
        [[1.0]], [[1.0]], [[1.0]], [[1.0]], X0=[[1 - np.sqrt(2)]], return_info=True
    )
    assert X[0, 0] == pytest.approx(1 + np.sqrt(2), rel=1e-14)
    assert info.fallback and info.fallback_reason == cablerobot.CareFallback.not_stabilising


def dual_stage_like(s, h=6):
    rng = np.random.default_rng(21)
    A21, A22, B2, dA, dB = (rng.standard_normal((h, h)) for _ in range(5))
    A = np.block([[np.zeros((h, h)), np.eye(h)], [10 * A21 + s * dA, A22]])
    B = np.vstack([np.zeros((h, h)), 100 * (B2 + s * dB)])
    return A, B, 100 * np.eye(2 * h), 0.1 * np.eye(h)


def test_solver_sequence_matches_scipy():
    solver = CareSolver()
    predicted = 0
    for k in range(30):
        A, B, Q, R = dual_stage_like(1e-3 * k)
        X = solver.solve(A, B, Q, R)
        info = solver.info
        assert info.warm_start == (k > 0)
        if k > 0:
            assert not info.fallback
        X_ref = sla.solve_continuous_are(A, B, Q, R)
        np.testing.assert_allclose(X, X_ref, rtol=0, atol=1e-9 * np.linalg.norm(X_ref))
        assert info.relative_residual <= 1e-12
        if k > 0:
            assert info.initial_residual >= info.relative_residual
        predicted += int(info.predicted)
        np.testing.assert_allclose(
            solver.gain,
            np.linalg.solve(R, B.T @ X),
            rtol=1e-10,
            atol=1e-10 * np.abs(solver.gain).max(),
        )
    assert solver.closed_loop_abscissa() < 0
    assert predicted >= 20  # the linear predictor is used along a smooth sequence


def test_predictor_and_schur_reuse_do_not_change_the_solution():
    plain = CareSolver(CareOptions(extrapolate=False, reuse_schur=False))
    fast = CareSolver()
    for k in range(10):
        A, B, Q, R = dual_stage_like(1e-3 * k)
        X1 = plain.solve(A, B, Q, R)
        X2 = fast.solve(A, B, Q, R)
        np.testing.assert_allclose(X1, X2, rtol=0, atol=1e-10 * np.linalg.norm(X1))
        assert not plain.info.predicted
        if k > 0:
            assert plain.info.closed_loop_factorizations == plain.info.iterations


def test_solver_pickles_and_resumes_warm():
    A, B, Q, R = dual_stage_like(0.0)
    solver = CareSolver(CareOptions(tolerance=1e-13))
    solver.solve(A, B, Q, R)
    clone = pickle.loads(pickle.dumps(solver))
    assert clone.options.tolerance == 1e-13
    np.testing.assert_array_equal(clone.solution, solver.solution)
    A1, B1, Q1, R1 = dual_stage_like(1e-3)
    X = clone.solve(A1, B1, Q1, R1)
    assert clone.info.warm_start and not clone.info.fallback
    np.testing.assert_allclose(X, solve_care(A1, B1, Q1, R1), rtol=0, atol=1e-9 * np.linalg.norm(X))
    info = pickle.loads(pickle.dumps(clone.info))
    assert info.iterations == clone.info.iterations
    assert info.relative_residual == clone.info.relative_residual
    solver.reset()
    assert solver.solution is None and solver.gain is None
    with pytest.raises(ValueError, match="no solution yet"):
        solver.closed_loop_abscissa()


# ---- Errors -----------------------------------------------------------------------------------

I2 = np.eye(2)
B21 = np.ones((2, 1))
I1 = np.eye(1)


@pytest.mark.parametrize(
    "args,message",
    [
        ((np.ones((2, 3)), B21, I2, I1), "A must be square and non-empty, got 2x3"),
        ((I2, np.ones((3, 1)), I2, I1), "B must have 2 rows"),
        ((I2, B21, I1, I1), r"Q must be 2x2 \(as A\), got 1x1"),
        ((I2, B21, I2, I2), r"R must be 1x1 \(B has 1 columns\), got 2x2"),
        ((np.ones(3), B21, I2, I1), "A must be a 2-D array"),
        ((np.array([[1.0, np.nan], [0, 1]]), B21, I2, I1), "A must be finite, got nan"),
        ((I2, np.array([[np.inf], [0]]), I2, I1), "B must be finite, got inf"),
        ((I2, B21, np.array([[1.0, 0.5], [0, 1]]), I1), "Q must be symmetric"),
        ((I2, B21, I2, [[-np.inf]]), "R must be finite"),
        ((I2, np.ones((2, 2)), I2, np.array([[1.0, 0.2], [0.3, 1.0]])), "R must be symmetric"),
        ((I2, np.ones((2, 2)), I2, np.diag([1.0, 0.0])), "R must be positive definite"),
    ],
)
def test_bad_input_raises_value_error(args, message):
    with pytest.raises(ValueError, match=message):
        solve_care(*args)


def test_bad_warm_start_raises_value_error():
    with pytest.raises(ValueError, match=r"X0 must be 2x2 \(as A\), got 1x1"):
        solve_care(-I2, B21, I2, I1, X0=I1)
    with pytest.raises(ValueError, match="X0 must be finite"):
        CareSolver().solve(-I2, B21, I2, I1, X0=np.full((2, 2), np.nan))


def random_orthogonal(n, seed):
    return np.linalg.qr(np.random.default_rng(seed).standard_normal((n, n)))[0]


@pytest.mark.parametrize("rotate", [False, True])
def test_uncontrollable_oscillator_raises_care_error(rotate):
    A = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[0.0], [0.0], [1.0]])
    S = random_orthogonal(3, 1) if rotate else np.eye(3)
    with pytest.raises(CareError, match="no stabilising solution: the Hamiltonian has the eigen"):
        solve_care(S.T @ A @ S, S.T @ B, np.eye(3), I1)


def test_unobservable_integrator_raises_care_error():
    with pytest.raises(CareError, match="imaginary axis"):
        solve_care([[0.0]], [[1.0]], [[0.0]], [[1.0]])


@pytest.mark.parametrize("rotate", [False, True])
def test_not_stabilisable_raises_care_error(rotate):
    A = np.diag([1.0, -1.0, -2.0])
    B = np.array([[0.0], [1.0], [1.0]])
    S = random_orthogonal(3, 2) if rotate else np.eye(3)
    with pytest.raises(CareError, match="not stabilisable"):
        solve_care(S.T @ A @ S, S.T @ B, np.eye(3), I1)
    with pytest.raises(RuntimeError, match="CareSolver::solve fails: no stabilising solution"):
        CareSolver().solve(S.T @ A @ S, S.T @ B, np.eye(3), I1, X0=np.eye(3))


def test_care_error_classes():
    assert issubclass(CareError, RuntimeError)
    assert cablerobot.errors.CareError is CareError
    assert not issubclass(CareError, ValueError)


def test_undetectable_unstable_mode_is_not_an_error():
    # Unobservable (Q = 0) unstable but controllable mode: the stabilising solution exists.
    X = solve_care([[1.5]], [[2.0]], [[0.0]], [[0.3]])
    assert X[0, 0] == pytest.approx(2 * 1.5 * 0.3 / 4.0, rel=1e-14)


def test_options_are_validated_and_pickle():
    with pytest.raises(ValueError, match="tolerance must be positive"):
        CareOptions(tolerance=0.0)
    with pytest.raises(ValueError, match="max_iterations must be >= 0"):
        CareOptions(max_iterations=-1)
    options = CareOptions(tolerance=1e-11, max_iterations=3, balance=False)
    clone = pickle.loads(pickle.dumps(options))
    assert (clone.tolerance, clone.max_iterations, clone.balance) == (1e-11, 3, False)
    assert "tolerance=1e-11" in repr(clone)


def test_badly_scaled_error_no_larger_than_scipy():
    """Entries of A, B, Q spanning 1e-6..1e6 (x = T z, T = diag(10^k)); reference: Newton
    with the residual in 50-digit arithmetic."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 50
    rng = np.random.default_rng(5)
    ours, theirs = [], []
    for _ in range(4):
        n, m = 8, 4
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, m))
        C = rng.standard_normal((n, n))
        Q = C.T @ C + 0.1 * np.eye(n)
        R = np.eye(m)
        t = 10.0 ** np.linspace(-3, 3, n)
        A, B, Q = A * t[None, :] / t[:, None], B / t[:, None], Q * t[:, None] * t[None, :]
        X = sla.solve_continuous_are(A, B, Q, R)
        Am, Bm, Qm = (mpmath.matrix(M.tolist()) for M in (A, B, Q))
        Gm = Bm * Bm.T
        G = B @ B.T
        Xm = mpmath.matrix(X.tolist())
        for _ in range(3):
            res = np.array((Am.T * Xm + Xm * Am - Xm * Gm * Xm + Qm).tolist(), dtype=float)
            Xd = np.array(Xm.tolist(), dtype=float)
            D = sla.solve_continuous_lyapunov((A - G @ Xd).T, -res)
            Xm = Xm + mpmath.matrix(((D + D.T) / 2).tolist())
        X_ref = np.array(Xm.tolist(), dtype=float)
        scale = np.sqrt(np.outer(np.diag(X_ref), np.diag(X_ref)))
        ours.append(np.max(np.abs(solve_care(A, B, Q, R) - X_ref) / scale))
        theirs.append(np.max(np.abs(X - X_ref) / scale))
    assert max(ours) <= max(theirs), (ours, theirs)
    assert max(ours) < 1e-13


# ---- The CAREX collection (Benner, Laub, Mehrmann 1995) ----------------------------------------
# Continuous-time examples of P. Benner, A. J. Laub, V. Mehrmann, "A collection of benchmark
# examples for the numerical solution of algebraic Riccati equations I: continuous-time case",
# TU Chemnitz-Zwickau SPC 95_23 (1995), written out here from the collection's definitions with
# its default parameters (numbering of the report). Examples 6 and 20 are defined by data files
# of the collection (carex6, carex20) that are not reproduced here.
# Each entry: (A, B, Q, R, X exact or None).


def carex(index):  # noqa: C901 - one branch per example, as in the collection
    ones = np.ones
    if index == 1:
        A = np.array([[0.0, 1.0], [0.0, 0.0]])
        return (
            A,
            np.array([[0.0], [1.0]]),
            np.diag([1.0, 2.0]),
            np.eye(1),
            np.array([[2.0, 1.0], [1.0, 2.0]]),
        )
    if index == 2:
        A = np.array([[4.0, 3.0], [-4.5, -3.5]])
        Q = np.array([[9.0, 6.0], [6.0, 4.0]])
        return A, np.array([[1.0], [-1.0]]), Q, np.eye(1), (1 + np.sqrt(2)) * Q
    if index == 3:
        A = np.array(
            [
                [0, 1, 0, 0],
                [0, -1.89, 0.39, -5.53],
                [0, -0.034, -2.98, 2.43],
                [0.034, -0.0011, -0.99, -0.21],
            ]
        )
        B = np.array([[0, 0], [0.36, -1.6], [-0.95, -0.032], [0.03, 0]])
        Q = np.array(
            [
                [2.313, 2.727, 0.688, 0.023],
                [2.727, 4.271, 1.148, 0.323],
                [0.688, 1.148, 0.313, 0.102],
                [0.023, 0.323, 0.102, 0.083],
            ]
        )
        return A, B, Q, np.eye(2), None
    if index == 4:
        A = np.zeros((8, 8))
        diag = [-0.991, -1.051, -1.118, -1.548, -1.640, -1.721, -1.823, -1.943]
        upper = [0.529, 0.596, 0.596, 0.718, 0.799, 0.901, 1.021]
        lower = [0.522, 0.522, 0.522, 0.922, 0.922, 0.922, 0.922]
        A[np.arange(8), np.arange(8)] = diag
        A[np.arange(7), np.arange(1, 8)] = upper
        A[np.arange(1, 8), np.arange(7)] = lower
        B = (
            0.001
            * np.array(
                [
                    [3.84, 4.00, 37.60, 3.08, 2.36, 2.88, 3.08, 3.00],
                    [-2.88, -3.04, -2.80, -2.32, -3.32, -3.82, -4.12, -3.96],
                ]
            ).T
        )
        Q12 = np.array([[0.5, 0, 0, 0.1], [0.1, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 0, 0]])
        Q = np.block([[np.eye(4), Q12], [Q12.T, 0.1 * np.eye(4)]])
        return A, B, Q, np.eye(2), None
    if index == 5:
        A = np.array(
            [
                [-4.019, 5.12, 0, 0, -2.082, 0, 0, 0, 0.87],
                [-0.346, 0.986, 0, 0, -2.34, 0, 0, 0, 0.97],
                [-7.909, 15.407, -4.069, 0, -6.45, 0, 0, 0, 2.68],
                [-21.816, 35.606, -0.339, -3.87, -17.8, 0, 0, 0, 7.39],
                [-60.196, 98.188, -7.907, 0.34, -53.008, 0, 0, 0, 20.4],
                [0, 0, 0, 0, 94.0, -147.2, 0, 53.2, 0],
                [0, 0, 0, 0, 0, 94.0, -147.2, 0, 0],
                [0, 0, 0, 0, 0, 12.8, 0, -31.6, 0],
                [0, 0, 0, 0, 12.8, 0, 0, 18.8, -31.6],
            ]
        )
        B = np.array(
            [
                [0.010, 0.003, 0.009, 0.024, 0.068, 0, 0, 0, 0],
                [-0.011, -0.021, -0.059, -0.162, -0.445, 0, 0, 0, 0],
                [-0.151, 0, 0, 0, 0, 0, 0, 0, 0],
            ]
        ).T
        return A, B, np.eye(9), np.eye(3), None
    if index == 7:
        d = 1e-6
        dd = d * d
        s = np.sqrt(1 + dd)
        s2 = 2 + s
        X = np.array([[(1 + s) / dd, 1 / s2], [1 / s2, (1 - dd / s2**2) / 4]])
        return np.diag([1.0, -2.0]), np.array([[d], [0.0]]), ones((2, 2)), np.eye(1), X
    if index == 8:
        d = 1e-8
        A = np.diag([-0.1, -0.02])
        B = np.array([[0.1, 0.0], [0.001, 0.01]])
        R = np.array([[1 + d, 1.0], [1.0, 1.0]])
        return A, B, np.array([[100.0, 1000.0], [1000.0, 10000.0]]), R, None
    if index == 9:
        d = 1e6
        s = np.sqrt(1 + 2 * d)
        A = np.array([[0.0, d], [0.0, 0.0]])
        return A, np.array([[0.0], [1.0]]), np.eye(2), np.eye(1), np.array([[s / d, 1], [1, s]])
    if index == 10:
        d = 1e-7
        d1 = d + 1
        x1 = (2 * d1 + np.sqrt(2 * d1**2 + 2) + np.sqrt(2) * d) / 2
        x2 = x1 / (x1 - d1)
        A = np.array([[d1, 1.0], [1.0, d1]])
        return A, np.eye(2), d**2 * np.eye(2), np.eye(2), np.array([[x1, x2], [x2, x1]])
    if index == 11:  # Q indefinite
        d = 0.0
        A = np.array([[3 - d, 1.0], [4.0, 2 - d]])
        Q = np.array([[4 * d - 11, 2 * d - 5], [2 * d - 5, 2 * d - 2]])
        return A, ones((2, 1)), Q, np.eye(1), np.array([[2.0, 1.0], [1.0, 1.0]])
    if index == 12:
        d = 1e6
        C = np.eye(3) - (2 / 3) * ones((3, 3))
        A = d * (C @ np.diag([1.0, 2.0, 3.0]) @ C)
        Q = C @ np.diag([1 / d, 1.0, d]) @ C
        dd = d * d
        x = [
            dd + np.sqrt(1 + dd**2),
            2 * dd + np.sqrt(d + 4 * dd**2),
            3 * dd + d * np.sqrt(1 + 9 * dd),
        ]
        return A, np.eye(3), (Q + Q.T) / 2, d * np.eye(3), C @ np.diag(x) @ C
    if index == 13:
        d = 1e-6
        A = np.array(
            [
                [0, 0.4, 0, 0],
                [0, 0, 0.345, 0],
                [0, -0.524 / d, -0.465 / d, 0.262 / d],
                [0, 0, 0, -1 / d],
            ]
        )
        B = np.array([[0.0], [0.0], [0.0], [1 / d]])
        return A, B, np.diag([1.0, 0.0, 1.0, 0.0]), np.eye(1), None
    if index == 14:
        d = 1e-6
        A = np.array([[-d, 1, 0, 0], [-1, -d, 0, 0], [0, 0, d, 1], [0, 0, -1, d]])
        return A, ones((4, 1)), ones((4, 4)), np.eye(1), None
    if index == 15:
        l = 20  # noqa: E741 - the collection's name
        n = 2 * l - 1
        A = np.zeros((n, n))
        B = np.zeros((n, l))
        C = np.zeros((l - 1, n))
        for i in range(1, l):
            j = 2 * i
            k = j - 1
            A[k - 1, k - 1] = -1
            A[j - 1, k - 1] = 1
            A[j - 1, j] = -1
            B[k - 1, i - 1] = 1
            C[i - 1, j - 1] = 1
        A[n - 1, n - 1] = -1
        B[n - 1, l - 1] = 1
        return A, B, 10 * C.T @ C, np.eye(l), None
    if index == 16:
        n = 64
        A = np.diag(-2 * ones(n)) + np.diag(ones(n - 1), -1) + np.diag(ones(n - 1), 1)
        A[n - 1, 0] = A[0, n - 1] = 1
        c = np.cos(2 * np.pi * np.arange(n) / n)
        su = -2 + 2 * c + np.sqrt(5 - 8 * c + 4 * c**2)
        X = np.real(sla.toeplitz(np.fft.fft(su) / n))
        return A, np.eye(n), np.eye(n), np.eye(n), X
    if index == 17:
        n = 21
        A = np.diag(ones(n - 1), 1)
        B = np.zeros((n, 1))
        B[n - 1, 0] = 1
        C = np.zeros((1, n))
        C[0, 0] = 1
        return A, B, C.T @ C, np.eye(1), None  # known: X[0, n-1] = X[n-1, 0] = 1
    if index == 18:
        n, alpha, beta, gamma = 100, 0.01, 1.0, 1.0
        b_int = c_int = (0.2, 0.3)
        e = ones(n - 1)
        M = (np.diag(e, -1) + np.diag(4 * ones(n)) + np.diag(e, 1)) / (6 * (n + 1))
        A = np.linalg.solve(
            M, alpha * (n + 1) * (np.diag(e, -1) - np.diag(2 * ones(n)) + np.diag(e, 1))
        )

        def hat_integral(i, interval, weight):  # integral of the i-th hat function over interval
            lo = max((i - 1) / (n + 1), interval[0])
            hi = min((i + 1) / (n + 1), interval[1])
            if lo >= hi:
                return 0.0
            value = hi - lo
            t = min(hi, i / (n + 1))
            if lo < t:
                value += (n + 1) * (t**2 - lo**2) / 2 + i * (lo - t)
            t = max(lo, i / (n + 1))
            if t < hi:
                value -= (n + 1) * (hi**2 - t**2) / 2 + i * (t - hi)
            return weight * value

        b = np.array([hat_integral(i, b_int, beta) for i in range(1, n + 1)])
        C = np.array([[hat_integral(i, c_int, gamma) for i in range(1, n + 1)]])
        B = np.linalg.solve(M, b).reshape(n, 1)
        return A, B, C.T @ C, np.eye(1), None
    if index == 19:
        l, mu, kappa, delta = 30, 4.0, 1.0, 4.0  # noqa: E741
        temp = np.concatenate([[1.0], 2 * ones(l - 2), [1.0]])
        K = np.diag(temp) - np.diag(ones(l - 1), 1) - np.diag(ones(l - 1), -1)
        A = np.block([[np.zeros((l, l)), np.eye(l)], [-kappa * K / mu, -delta / mu * np.eye(l)]])
        B = np.zeros((2 * l, 2))
        B[l, 0] = 1 / mu
        B[2 * l - 1, 1] = -1 / mu
        return A, B, np.eye(2 * l), np.eye(2), None
    raise ValueError(index)


CAREX = [1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
EPS = np.finfo(float).eps


def true_relative_residual(A, B, Q, R, X):
    """relative_residual with G = B R^-1 B^T formed in 40-digit arithmetic when R is
    ill-conditioned (example 8: cond(R) = 4e8, where G formed in double precision is itself off
    by cond(R) eps and would decide the comparison)."""
    if np.linalg.cond(R) < 1e6:
        return relative_residual(A, B, Q, R, X)
    mpmath = pytest.importorskip("mpmath")
    with mpmath.workdps(40):
        Am, Bm, Qm, Rm, Xm = (mpmath.matrix(M.tolist()) for M in (A, B, Q, R, X))
        P = Xm * Am
        XGX = Xm * (Bm * mpmath.inverse(Rm) * Bm.T) * Xm
        res = P + P.T - XGX + Qm
        norm = lambda M: mpmath.mnorm(M, "f")  # noqa: E731
        return float(norm(res) / (norm(Qm) + 2 * norm(P) + norm(XGX)))


@pytest.mark.parametrize(
    "index",
    [
        pytest.param(
            i,
            marks=pytest.mark.xfail(
                strict=True,
                raises=CareError,
                reason="a Hamiltonian eigenvalue pair at 5e-13 ||H||, within rounding of the "
                "axis: refused (SciPy returns a solution); docs/care.md",
            ),
        )
        if i == 14
        else i
        for i in CAREX
    ],
)
def test_carex_residual_no_larger_than_scipy(index):
    A, B, Q, R, X_exact = carex(index)
    n = A.shape[0]
    X, info = solve_care(A, B, Q, R, return_info=True)
    ours = true_relative_residual(A, B, Q, R, X)
    assert np.array_equal(X, X.T)
    assert is_hurwitz(A - B @ np.linalg.solve(R, B.T @ X)), index
    if np.linalg.cond(R) < 1e6:  # the solver's own residual (with its double-precision G)
        assert info.relative_residual == pytest.approx(ours, rel=1e-3, abs=10 * EPS)
    try:
        X_scipy = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError):
        X_scipy = None  # SciPy refuses it: nothing to compare
    if X_scipy is not None:
        theirs = true_relative_residual(A, B, Q, R, X_scipy)
        # At least as small as SciPy's; both at rounding level (n eps) counts as equal.
        assert ours <= max(theirs, n * EPS), (index, ours, theirs)
    if index == 17:  # the only information the collection gives
        assert X[0, n - 1] == pytest.approx(1.0, rel=1e-12)
    if X_exact is not None:
        error = np.abs(X - X_exact).max() / np.abs(X_exact).max()
        # The bound holds for the exact solution; X_exact itself is rounded (a few eps).
        assert error <= info.forward_error_bound + 4 * EPS, (index, error, info.forward_error_bound)
        assert info.forward_error_bound < 1e-4, index  # not vacuous


def test_carex_refusals_of_semidefinite_tests_are_gone():
    """Examples 4 (Q indefinite as given) and 11 (Q indefinite by construction) are solved."""
    for index in (4, 11):
        A, B, Q, R, _ = carex(index)
        assert np.linalg.eigvalsh(Q).min() < -1e-3
        X = solve_care(A, B, Q, R)
        assert relative_residual(A, B, Q, R, X) < 1e-13


# ---- Indefinite Q: manufactured problems with a known stabilising solution -----------------------


@pytest.mark.parametrize("seed", range(6))
def test_indefinite_q_with_known_stabilising_solution(seed):
    """Choose X (symmetric, indefinite) and a Hurwitz closed loop F; then A = F + G X and
    Q = -(A^T X + X A - X G X) make X the stabilising solution (A - G X = F is Hurwitz)."""
    rng = np.random.default_rng(300 + seed)
    n, m = (2, 1) if seed == 0 else (3 + 3 * seed, 1 + seed)
    B = rng.standard_normal((n, m))
    D = rng.standard_normal((m, m))
    R = D.T @ D + np.eye(m)
    G = gain_matrix(B, R)
    V = rng.standard_normal((n, n))
    X_true = (V + V.T) / 2
    F = rng.standard_normal((n, n))
    F -= (np.linalg.eigvals(F).real.max() + 0.5) * np.eye(n)
    A = F + G @ X_true
    Q = -(A.T @ X_true + X_true @ A - X_true @ G @ X_true)
    Q = (Q + Q.T) / 2
    assert np.linalg.eigvalsh(Q).min() < 0 < np.linalg.eigvalsh(Q).max()
    X, info = solve_care(A, B, Q, R, return_info=True)
    error = np.abs(X - X_true).max() / np.abs(X_true).max()
    assert error <= info.forward_error_bound + 4 * EPS, (error, info.forward_error_bound)
    assert error < 1e-8
    X_scipy = sla.solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(X, X_scipy, rtol=0, atol=1e-8 * np.abs(X_true).max())
    # A warm solve from a perturbed start converges to the same (indefinite) solution.
    Xw = CareSolver().solve(A, B, Q, R, X0=X_true + 1e-6 * np.eye(n))
    np.testing.assert_allclose(Xw, X_true, rtol=0, atol=1e-8 * np.abs(X_true).max())


def test_scalar_indefinite_q_closed_form():
    # a = 2, b = 1, q = -3, r = 1: x = a + sqrt(a^2 + q) = 3, closed loop -1.
    X, info = solve_care(2.0, 1.0, -3.0, 1.0, return_info=True)
    assert X[0, 0] == pytest.approx(3.0, rel=1e-14)
    assert info.closed_loop_abscissa == pytest.approx(-1.0, rel=1e-12)
    # a^2 + q < 0: Hamiltonian eigenvalues on the axis, no stabilising solution.
    with pytest.raises(CareError, match="imaginary axis"):
        solve_care(2.0, 1.0, -5.0, 1.0)


# ---- The generalised CARE (E, S) against SciPy ------------------------------------------------


@pytest.mark.parametrize("n,m", [(1, 1), (4, 2), (12, 3), (24, 12)])
@pytest.mark.parametrize("form", ["E", "S", "E and S"])
def test_generalized_care_agrees_with_scipy(n, m, form):
    rng = np.random.default_rng(10 * n + m)
    A, B, Q, R = random_problem(rng, n, m)
    E = np.eye(n) + 0.3 * rng.standard_normal((n, n)) / np.sqrt(n) if "E" in form else None
    S = 0.3 * rng.standard_normal((n, m)) if "S" in form else None
    X, info = solve_care(A, B, Q, R, E, S, return_info=True)
    try:
        X_ref = sla.solve_continuous_are(A, B, Q, R, e=E, s=S)
    except np.linalg.LinAlgError:
        # SciPy's balancing of the pencil refuses some of these well-posed problems (Hamiltonian
        # gap 0.4..0.9) as "eigenvalues too close to the imaginary axis"; unbalanced it solves
        # them.
        X_ref = sla.solve_continuous_are(A, B, Q, R, e=E, s=S, balanced=False)
    np.testing.assert_allclose(X, X_ref, rtol=0, atol=1e-9 * np.abs(X_ref).max())
    # The generalised residual, computed here independently.
    Ee = np.eye(n) if E is None else E
    Se = np.zeros((n, m)) if S is None else S
    P = A.T @ X @ Ee
    N = Ee.T @ X @ B + Se
    quad = N @ np.linalg.solve(R, N.T)
    res = np.linalg.norm(P + P.T - quad + Q) / (
        np.linalg.norm(Q) + 2 * np.linalg.norm(P) + np.linalg.norm(quad)
    )
    assert info.relative_residual == pytest.approx(res, rel=1e-2, abs=1e-15)
    assert res < 1e-12
    # The closed loop (A - B K, E), K = R^-1 (B^T X E + S^T), is stable.
    K = np.linalg.solve(R, B.T @ X @ Ee + Se.T)
    assert np.linalg.eigvals(np.linalg.solve(Ee, A - B @ K)).real.max() < 0
    assert np.abs(X - X_ref).max() / np.abs(X).max() <= info.forward_error_bound + 1e-13


def test_generalized_care_errors():
    with pytest.raises(ValueError, match="E must be 2x2"):
        solve_care(-I2, B21, I2, I1, E=np.eye(3))
    with pytest.raises(ValueError, match="S must be 2x1"):
        solve_care(-I2, B21, I2, I1, S=np.ones((2, 2)))
    with pytest.raises(ValueError, match="E must be non-singular"):
        solve_care(-I2, B21, I2, I1, E=np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="E must be finite"):
        solve_care(-I2, B21, I2, I1, E=np.array([[1.0, np.nan], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="X0 .* not supported with E or S"):
        solve_care(-I2, B21, I2, I1, E=I2, X0=I2)


def test_scalar_and_one_by_one_r():
    A, B, Q = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.eye(2)
    for r in (0.5, np.float64(0.5), [[0.5]], np.array([[0.5]])):
        np.testing.assert_allclose(
            solve_care(A, B, Q, r), sla.solve_continuous_are(A, B, Q, 0.5), rtol=1e-13
        )


# ---- Accuracy: condition estimate, forward error bound, warning -------------------------------


def test_accuracy_estimates_against_independent_condition():
    rng = np.random.default_rng(77)
    for n, m in [(3, 1), (8, 2), (24, 12)]:
        A, B, Q, R = random_problem(rng, n, m)
        X, info = solve_care(A, B, Q, R, return_info=True)
        kappa = care_condition(A, B, Q, R, X)  # SciPy's Lyapunov solver and onenormest
        # Two estimates of the same bound in different norms (vech vs vec 1-norm): a factor 3.
        assert kappa / 3 <= info.condition_estimate <= 3 * kappa, (
            n,
            kappa,
            info.condition_estimate,
        )
        assert not info.accuracy_limited
        # The bound is of the size the condition predicts for rounding-level residuals.
        assert EPS <= info.forward_error_bound <= 100 * info.condition_estimate * EPS
    # Without return_info or warn: not estimated.
    _, info = solve_care(A, B, Q, R, return_info=True, options=CareOptions())
    assert np.isnan(info.condition_estimate) and np.isnan(info.forward_error_bound)


def test_ill_conditioned_problem_warns():
    A, B, Q, R, _ = carex(17)  # condition ~ 1e19: SciPy's residual is 1e-7 there
    with pytest.warns(cablerobot.care.CareAccuracyWarning, match="forward error bound"):
        X, info = solve_care(A, B, Q, R, return_info=True, warn=True)
    assert info.accuracy_limited and info.forward_error_bound > 1e-8
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solve_care(*carex(1)[:4], warn=True)  # well conditioned: silent


def test_refinement_step_never_raises_the_residual():
    rng = np.random.default_rng(8)
    for _ in range(10):
        A, B, Q, R = random_problem(rng, 12, 3)
        _, plain = solve_care(A, B, Q, R, return_info=True, options=CareOptions())
        _, refined = solve_care(A, B, Q, R, return_info=True)
        assert refined.relative_residual <= plain.relative_residual
        assert refined.refinements <= 1 or plain.refinements >= 1


# ---- Typed info from one field list --------------------------------------------------------------


def stub_properties(class_name):
    stub = pathlib.Path(cablerobot.__file__).with_name("_core.pyi")
    tree = ast.parse(stub.read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == class_name)
    return [f.name for f in cls.body if isinstance(f, ast.FunctionDef) and f.name[0] != "_"]


@pytest.mark.parametrize("cls", [cablerobot.CareInfo, CareOptions])
def test_fields_one_list_stub_pickle_repr(cls):
    fields = cls.fields
    assert stub_properties(cls.__name__) == list(fields)
    _, info = solve_care(*carex(3)[:4], return_info=True)
    value = info if cls is cablerobot.CareInfo else CareOptions(tolerance=1e-11, balance=False)
    clone = pickle.loads(pickle.dumps(value))
    assert clone == value
    for name in fields:
        a, b = getattr(clone, name), getattr(value, name)
        assert a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b)), name
        assert f"{name}=" in repr(value)
    assert list(value._asdict()) == list(fields)
    with pytest.raises(TypeError, match="unknown field 'tolerence'"):
        CareOptions(tolerence=1e-3)


# ---- One solver, two threads ----------------------------------------------------------------------


def test_one_solver_shared_by_threads_gives_right_solutions():
    """Issue 9 item 7: solve() releases the GIL; concurrent calls on one solver are serialised
    by its mutex, so each thread gets the solution of its own problem. (Against the binding
    without the mutex this failed in 5 of 5 runs.)"""
    rng = np.random.default_rng(9)
    problems = [dual_stage_like(0.0)] + [random_problem(rng, 12, 6) for _ in range(3)]
    solver = CareSolver()
    barrier = threading.Barrier(len(problems))
    failures = []

    def work(k):
        A, B, Q, R = problems[k]
        barrier.wait()
        for step in range(300):
            Ak = A * (1 + 1e-4 * step)
            try:
                X = solver.solve(Ak, B, Q, R)
                gain = solver.gain
            except CareError as error:  # spurious failures count as wrong answers
                failures.append((k, step, str(error)))
                continue
            res = relative_residual(Ak, B, Q, R, X)
            if not res < 1e-10:
                failures.append((k, step, res))
            del gain  # read concurrently too (another thread may have solved since)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(problems))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not failures, failures[:5]


def test_keep_previous_on_failure_bounds_a_failed_step():
    """A failed warm step keeps the previous solution and gain (never twice in a row)."""
    solver = CareSolver(CareOptions(max_iterations=0, keep_previous_on_failure=True))
    problems = [dual_stage_like(s) for s in (0.0, 0.05, 0.1)]
    X0 = solver.solve(*problems[0]).copy()
    K0 = solver.gain.copy()
    X1 = solver.solve(*problems[1])  # 0 corrections allowed: not converged, previous kept
    info = solver.info
    assert info.kept_previous and info.fallback and not info.schur_method
    assert info.fallback_reason == cablerobot.CareFallback.not_converged
    np.testing.assert_array_equal(X1, X0)
    np.testing.assert_array_equal(solver.gain, K0)
    assert info.relative_residual == pytest.approx(relative_residual(*problems[1], X0), rel=1e-6)
    X2 = solver.solve(*problems[2])  # the next failure runs the Schur method
    assert not solver.info.kept_previous and solver.info.schur_method and solver.info.fallback
    np.testing.assert_allclose(
        X2, sla.solve_continuous_are(*problems[2]), rtol=0, atol=1e-9 * np.abs(X2).max()
    )


# ---- One code path for the plain call and return_info (issue 22, H23) -------------------------


@pytest.mark.parametrize("index", [i for i in CAREX if i != 14])  # 14: refused (see above)
def test_plain_call_returns_the_x_of_return_info(index):
    """The plain call used to skip the Newton correction that return_info's accuracy estimate
    runs (CAREX 3: max residual 1.9e-14 against 3.6e-16): the same X now, bit for bit."""
    A, B, Q, R, _ = carex(index)
    X_info, _ = solve_care(A, B, Q, R, return_info=True)
    X = solve_care(A, B, Q, R)
    assert np.array_equal(X, X_info), index
    # And the same for explicit options: return_info only adds the info.
    plain = CareOptions()
    np.testing.assert_array_equal(
        solve_care(A, B, Q, R, options=plain),
        solve_care(A, B, Q, R, options=plain, return_info=True)[0],
    )


def test_plain_call_residual_of_carex_3_is_at_rounding_level():
    A, B, Q, R, _ = carex(3)
    X = solve_care(A, B, Q, R)
    G = B @ np.linalg.solve(R, B.T)
    residual = np.abs(A.T @ X + X @ A - X @ G @ X + Q).max()
    # Max residual of the Schur method alone (the plain call before): 1.2e-14 = 6.5 n eps
    # max|X|; refined: 2.0e-15 (1.1 n eps max|X|).
    schur_only = solve_care(A, B, Q, R, options=CareOptions())
    schur_residual = np.abs(A.T @ schur_only + schur_only @ A - schur_only @ G @ schur_only + Q)
    assert residual <= schur_residual.max()
    assert residual < 2 * A.shape[0] * EPS * np.abs(X).max(), residual
