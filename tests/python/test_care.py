"""Tests of cablerobot.solve_care / CareSolver: SciPy agreement, closed forms, properties,
warm starts, errors."""

from __future__ import annotations

import pickle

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
        ((I2, B21, np.diag([1.0, -1e-3]), I1), "Q must be positive semi-definite"),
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
