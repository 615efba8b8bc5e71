"""Benchmark of the CARE solvers: cablerobot (cold Schur, warm Newton) vs SciPy vs SLICOT SB02MD.

Run (BLAS pinned to one thread; ``pip install slycot threadpoolctl mpmath`` for the SB02MD
column and the badly-scaled reference):

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_care.py [--quick]

All solvers get the same matrices in one run, interleaved; the script prints medians of the
thread CPU time (microseconds), the ratios to SciPy, and the relative residuals
``||A^T X + X A - X G X + Q||_F / (||Q||_F + 2 ||A^T X||_F + ||X G X||_F)``.

Problems (24 states, 12 inputs, Q = 100 I, R = 0.1 I): (1) the SDRE's state-dependent
(A(x), B(x)) of the built-in dual_stage robot along the paper's path, sampled at 1 kHz
(:func:`paper_path_pairs`); (2) random pairs of the same block shape A = [[0, I], [A21, A22]],
B = [0; B2], B2 entries 1e1..1e3, and a slowly drifting sequence of them. Any list of (A, B)
pairs can be passed to :func:`run_benchmark` (consecutive pairs form the warm sequence).
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Callable, List, Optional, Sequence, Tuple

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import cablerobot  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

try:
    import slycot  # noqa: E402
except ImportError:  # pragma: no cover - optional
    slycot = None

Pair = Tuple[np.ndarray, np.ndarray]


def dual_stage_random_pairs(count: int, seed: int = 0, half: int = 12) -> List[Pair]:
    """Random (A, B) of the dual-stage block shape (independent problems, for cold solves)."""
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(count):
        A21 = 10.0 * rng.standard_normal((half, half))
        A22 = rng.standard_normal((half, half))
        B2 = rng.standard_normal((half, half)) * 10.0 ** rng.uniform(1, 3, (half, 1))
        A = np.block([[np.zeros((half, half)), np.eye(half)], [A21, A22]])
        B = np.vstack([np.zeros((half, half)), B2])
        pairs.append((np.asfortranarray(A), np.asfortranarray(B)))
    return pairs


def dual_stage_slow_sequence(
    steps: int, seed: int = 1, half: int = 12, rate: float = 1e-3
) -> List[Pair]:
    """(A, B) varying slowly and smoothly: A21(t), B2(t) drift by ~rate (relative) per step."""
    rng = np.random.default_rng(seed)
    A21, dA21 = 10.0 * rng.standard_normal((half, half)), rng.standard_normal((half, half))
    A22 = rng.standard_normal((half, half))
    B2 = rng.standard_normal((half, half)) * 10.0 ** rng.uniform(1, 3, (half, 1))
    dB2 = rng.standard_normal((half, half)) * np.abs(B2).mean()
    pairs = []
    for k in range(steps):
        s = np.sin(rate * k)
        A = np.block([[np.zeros((half, half)), np.eye(half)], [A21 + 10.0 * s * dA21, A22]])
        B = np.vstack([np.zeros((half, half)), B2 + s * dB2])
        pairs.append((np.asfortranarray(A), np.asfortranarray(B)))
    return pairs


def paper_path_pairs(
    steps: int, rate_hz: float = 1000.0, start: float = 0.0, payload: float = 0.0
) -> List[Pair]:
    """The SDRE's state-dependent (A(x), B(x)) of the built-in dual_stage robot along the paper's
    path (its desired states x = [X; X'], sampled at the gain-update rate)."""
    robot = cablerobot.load_robot("dual_stage")
    trajectory = cablerobot.paper_path()
    t = start + np.arange(steps) / rate_hz
    X, Xd, _ = trajectory.evaluate(t, robot)
    pairs = []
    for k in range(steps):
        A, B = cablerobot.sdre_matrices(robot, np.concatenate([X[k], Xd[k]]), payload)
        pairs.append((np.asfortranarray(A), np.asfortranarray(B)))
    return pairs


def relative_residual(A, B, Q, R, X) -> float:
    G = B @ np.linalg.solve(R, B.T)
    P = X @ A
    XGX = X @ G @ X
    return float(
        np.linalg.norm(P + P.T - XGX + Q)
        / (np.linalg.norm(Q) + 2 * np.linalg.norm(P) + np.linalg.norm(XGX))
    )


def sb02md(A, B, Q, R):
    """SLICOT SB02MD (Schur method, with its general scaling SCAL='G') from (A, B, Q, R)."""
    G = B @ np.linalg.solve(R, B.T)
    # Copies: SB02MD overwrites its arguments (Q becomes X), and f2py passes Fortran-ordered
    # arrays through.
    return slycot.sb02md(A.shape[0], A.copy(order="F"), G, Q.copy(order="F"), "C", scal="G")[0]


# CPU time of this thread (BLAS is pinned to it): on a shared machine, wall-clock time would
# also count the time other processes hold the cores.
clock = time.thread_time


def median_time(call: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = clock()
        call()
        times.append(clock() - start)
    return float(np.median(times))


def run_benchmark(
    pairs: Sequence[Pair],
    sequence: Optional[Sequence[Pair]] = None,
    Q: Optional[np.ndarray] = None,
    R: Optional[np.ndarray] = None,
    repeats: int = 5,
) -> dict:
    """Time all solvers on the same problems.

    Parameters
    ----------
    pairs : sequence of (A, B)
        Problems for the cold solves (each timed ``repeats`` times, median over all).
    sequence : sequence of (A, B), optional
        Consecutive problems for the warm solver (default: ``pairs``). Each warm step is
        timed once (the solver state moves on); the first (cold) step is excluded.
    Q, R : numpy.ndarray, optional
        Weights (default 100 I, 0.1 I).
    """
    n, m = pairs[0][1].shape
    Q = np.asfortranarray(100.0 * np.eye(n) if Q is None else Q)
    R = np.asfortranarray(0.1 * np.eye(m) if R is None else R)
    sequence = pairs if sequence is None else sequence
    schur_only = cablerobot.CareOptions()  # the Schur method alone (solve_care's default
    # estimates the accuracy, with its refinement: the "+ accuracy" row)
    solvers = {
        "cablerobot cold": lambda A, B: cablerobot.solve_care(A, B, Q, R, options=schur_only),
        "scipy": lambda A, B: sla.solve_continuous_are(A, B, Q, R),
    }
    if "estimate_accuracy" in getattr(cablerobot.CareOptions, "fields", ()):
        # The cold solve with the condition estimate, forward error bound and one refinement.
        accurate = cablerobot.CareOptions(estimate_accuracy=True)
        solvers["cablerobot cold + accuracy"] = lambda A, B: cablerobot.solve_care(
            A, B, Q, R, options=accurate
        )
    if slycot is not None:
        solvers["slycot SB02MD"] = lambda A, B: sb02md(A, B, Q, R)
    # Interleaved (problem by problem, solver by solver), so that the load of a shared machine
    # falls on all solvers alike.
    times = {name: [] for name in solvers}
    residuals = {name: [] for name in solvers}
    for A, B in pairs:
        for name, solve in solvers.items():
            X = solve(A, B)
            residuals[name].append(relative_residual(A, B, Q, R, X))
        for _ in range(repeats):
            for name, solve in solvers.items():
                times[name].append(median_time(lambda: solve(A, B), 1))
    results = {
        name: (float(np.median(times[name])), float(np.max(residuals[name]))) for name in solvers
    }
    # Steady state: each solver `repeats` + 1 times in a row on a problem, the first run dropped
    # (its caches warm, as in a loop that does nothing else). The interleaved times above are
    # cache-cold: every solve follows another solver's (SciPy's touches several MB).
    steady = {name: [] for name in solvers}
    for A, B in pairs:
        for name, solve in solvers.items():
            solve(A, B)
            for _ in range(repeats):
                steady[name].append(median_time(lambda: solve(A, B), 1))
    results["_steady"] = {name: float(np.median(t)) for name, t in steady.items()}
    # Warm: one solver along the sequence.
    solver = cablerobot.CareSolver()
    solver.solve(*sequence[0], Q, R)
    times, residuals, iterations, fallbacks, factorizations = [], [], [], 0, []
    fallback_flags = []
    scipy_times = []  # SciPy on the same sequence, interleaved step by step (same load)
    for A, B in sequence[1:]:
        start = clock()
        X = solver.solve(A, B, Q, R)
        times.append(clock() - start)
        scipy_times.append(median_time(lambda: sla.solve_continuous_are(A, B, Q, R), 1))
        info = solver.info
        residuals.append(relative_residual(A, B, Q, R, X))
        iterations.append(info.iterations)
        factorizations.append(info.closed_loop_factorizations)
        fallbacks += int(info.fallback)
        fallback_flags.append(bool(info.fallback))
    results["cablerobot warm step"] = (float(np.median(times)), float(np.max(residuals)))
    results["_warm_tail"] = (
        float(np.percentile(times, 99.9)),
        float(np.max(times)),
        int(np.argmax(times)) + 1,
        float(np.median(scipy_times)),
    )
    slowest = int(np.argmax(times))
    results["_slowest_step"] = dict(
        fallback=bool(fallback_flags[slowest]),
        iterations=int(iterations[slowest]),
        factorizations=int(factorizations[slowest]),
    )
    results["_scipy_on_sequence"] = float(np.median(scipy_times))
    # Steady state along the same sequence: blocks of `block` warm steps back to back, then
    # SciPy on the same block (the load of a shared machine still falls on both alike).
    block = 50
    solver_steady = cablerobot.CareSolver()
    solver_steady.solve(*sequence[0], Q, R)
    warm_steady, scipy_steady = [], []
    for start_index in range(1, len(sequence), block):
        chunk = sequence[start_index : start_index + block]
        for A, B in chunk:
            start = clock()
            solver_steady.solve(A, B, Q, R)
            warm_steady.append(clock() - start)
        for A, B in chunk:
            scipy_steady.append(median_time(lambda: sla.solve_continuous_are(A, B, Q, R), 1))
    results["_warm_steady"] = (
        float(np.median(warm_steady)),
        float(np.percentile(warm_steady, 99.9)),
        float(np.max(warm_steady)),
        float(np.median(scipy_steady)),
    )
    results["_warm_stats"] = dict(
        iterations=float(np.mean(iterations)),
        factorizations=float(np.mean(factorizations)),
        fallbacks=fallbacks,
        steps=len(sequence) - 1,
    )
    if "keep_previous_on_failure" in getattr(cablerobot.CareOptions, "fields", ()):
        # Bounded worst case: at most 4 corrections, a failed step keeps the previous gain.
        bounded = cablerobot.CareSolver(
            cablerobot.CareOptions(max_iterations=4, keep_previous_on_failure=True)
        )
        bounded.solve(*sequence[0], Q, R)
        bounded_times, kept, worst_kept = [], 0, 0.0
        for A, B in sequence[1:]:
            start = clock()
            bounded.solve(A, B, Q, R)
            bounded_times.append(clock() - start)
            if bounded.info.kept_previous:
                kept += 1
                worst_kept = max(worst_kept, bounded.info.relative_residual)
        results["_bounded"] = (
            float(np.median(bounded_times)),
            float(np.percentile(bounded_times, 99.9)),
            float(np.max(bounded_times)),
            kept,
            worst_kept,
        )
    # Warm sequence against SciPy on the same sequence (agreement).
    X_ref = sla.solve_continuous_are(*sequence[-1], Q, R)
    results["_warm_difference"] = float(
        np.linalg.norm(solver.solution - X_ref) / np.linalg.norm(X_ref)
    )
    return results


# ---- badly scaled problems -------------------------------------------------------------------


def badly_scaled_problem(rng, n: int = 8, m: int = 4, span: float = 6.0):
    """Random problem seen through x = T z, T = diag(10^k), k in [-span/2, span/2]: entries of
    A, B, Q spanning about 10^-span..10^span."""
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((n, n))
    Q = C.T @ C + 0.1 * np.eye(n)
    R = np.eye(m)
    t = 10.0 ** np.linspace(-span / 2, span / 2, n)
    A = A * t[None, :] / t[:, None]
    B = B / t[:, None]
    Q = Q * t[:, None] * t[None, :]
    return A, B, Q, R


def reference_solution(A, B, Q, R, X, iterations: int = 4):
    """X refined by Newton with the residual in 50-digit arithmetic (mpmath): the exact
    solution of the given double-precision data to about double precision."""
    import mpmath

    mpmath.mp.dps = 50
    n = A.shape[0]
    Am, Bm, Qm, Rm = (mpmath.matrix(M.tolist()) for M in (A, B, Q, R))
    Gm = Bm * mpmath.inverse(Rm) * Bm.T
    Xm = mpmath.matrix(X.tolist())
    G = np.array(Gm.tolist(), dtype=float)
    for _ in range(iterations):
        Res = Am.T * Xm + Xm * Am - Xm * Gm * Xm + Qm
        res = np.array(Res.tolist(), dtype=float)
        Xd = np.array(Xm.tolist(), dtype=float)
        D = sla.solve_continuous_lyapunov((A - G @ Xd).T, -res)
        D = (D + D.T) / 2
        Xm = Xm + mpmath.matrix(D.tolist())
    return np.array(Xm.tolist(), dtype=float).reshape(n, n)


def badly_scaled(count: int) -> Optional[dict]:
    try:
        import mpmath  # noqa: F401
    except ImportError:
        return None
    rng = np.random.default_rng(5)
    errors = {"cablerobot cold": [], "scipy": []}
    if slycot is not None:
        errors["slycot SB02MD"] = []
    for _ in range(count):
        A, B, Q, R = badly_scaled_problem(rng)
        X_ref = reference_solution(A, B, Q, R, sla.solve_continuous_are(A, B, Q, R))
        # Entrywise error relative to sqrt(x_ii x_jj) (the scale of each entry).
        scale = np.sqrt(np.outer(np.diag(X_ref), np.diag(X_ref)))
        for name, solve in (
            ("cablerobot cold", cablerobot.solve_care),
            ("scipy", sla.solve_continuous_are),
            ("slycot SB02MD", sb02md if slycot is not None else None),
        ):
            if solve is None:
                continue
            X = solve(A, B, Q, R)
            errors[name].append(float(np.max(np.abs(X - X_ref) / scale)))
    return {name: (float(np.median(e)), float(np.max(e))) for name, e in errors.items()}


def main(argv: Optional[Sequence[str]] = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer problems")
    args = parser.parse_args(argv)
    count, steps, repeats, scaled = (8, 100, 3, 4) if args.quick else (30, 1000, 5, 12)
    with threadpool_limits(1):
        path = paper_path_pairs(steps)
        cases = [
            (
                "dual_stage SDRE along the paper's path (1 kHz)",
                path[:: max(1, steps // count)],
                path,
            ),
            (
                "random, dual-stage block shape",
                dual_stage_random_pairs(count),
                dual_stage_slow_sequence(steps),
            ),
        ]
        all_results = [
            (title, run_benchmark(pairs, sequence, repeats=repeats))
            for title, pairs, sequence in cases
        ]
        scaled_errors = badly_scaled(scaled)
    for title, results in all_results:
        report(title, results, count, steps)
    if scaled_errors is None:
        print("badly scaled: skipped (pip install mpmath)")
    else:
        print(
            f"badly scaled (entries 1e-6..1e6, n = 8, {scaled} problems): max_ij "
            "|X - X_ref| / sqrt(x_ii x_jj), median / max"
        )
        for name, (med, worst) in scaled_errors.items():
            print(f"  {name:22s} {med:9.1e} {worst:9.1e}")


def report(title: str, results: dict, count: int, steps: int) -> None:
    scipy_time = results["scipy"][0]
    print(
        f"CARE, 24 states, 12 inputs: {title}; {count} cold problems, warm sequence of "
        f"{steps} steps; BLAS threads = 1, thread CPU time"
    )
    print(f"{'solver':24s} {'median [us]':>12s} {'SciPy / this':>13s} {'max rel. residual':>18s}")
    for name in (
        "cablerobot cold",
        "cablerobot cold + accuracy",
        "cablerobot warm step",
        "scipy",
        "slycot SB02MD",
    ):
        if name == "cablerobot cold + accuracy" and name not in results:
            continue
        if name not in results:
            print(f"{name:24s} {'(pip install slycot)':>12s}")
            continue
        t, r = results[name]
        # The warm step is compared with SciPy timed on the same sequence, interleaved.
        reference = results["_scipy_on_sequence"] if name.endswith("warm step") else scipy_time
        print(f"{name:24s} {t * 1e6:12.1f} {reference / t:13.1f} {r:18.1e}")
    print(
        f"(SciPy on the warm sequence, interleaved with it: "
        f"{results['_scipy_on_sequence'] * 1e6:.1f} us)"
    )
    print("steady state (each solver back to back, caches warm; SciPy / this in the same mode):")
    steady = results["_steady"]
    for name in ("cablerobot cold", "cablerobot cold + accuracy", "slycot SB02MD"):
        if name in steady:
            print(
                f"  {name:22s} {steady[name] * 1e6:12.1f} {steady['scipy'] / steady[name]:13.1f}"
                f"   (SciPy {steady['scipy'] * 1e6:.1f} us)"
            )
    w_med, w_p999, w_max, s_med = results["_warm_steady"]
    print(
        f"  {'cablerobot warm step':22s} {w_med * 1e6:12.1f} {s_med / w_med:13.1f}"
        f"   (SciPy {s_med * 1e6:.1f} us; p99.9 {w_p999 * 1e6:.1f} us, max {w_max * 1e6:.1f} us)"
    )
    stats = results["_warm_stats"]
    print(
        f"warm: {stats['iterations']:.2f} Newton corrections and {stats['factorizations']:.2f} "
        f"closed-loop Schur forms per step, {stats['fallbacks']} fallbacks in "
        f"{stats['steps']} steps; last X vs SciPy: {results['_warm_difference']:.1e}"
    )
    p999, worst, step, _ = results["_warm_tail"]
    slow = results["_slowest_step"]
    print(
        f"warm step tail: p99.9 {p999 * 1e6:.1f} us, max {worst * 1e6:.1f} us (step {step}: "
        f"fallback {slow['fallback']}, {slow['iterations']} corrections, "
        f"{slow['factorizations']} closed-loop Schur forms)"
    )
    if "_bounded" in results:
        med, p999b, worstb, kept, kept_res = results["_bounded"]
        print(
            f"bounded warm (max_iterations=4, keep_previous_on_failure): median "
            f"{med * 1e6:.1f} us, p99.9 {p999b * 1e6:.1f} us, max {worstb * 1e6:.1f} us; "
            f"{kept} steps kept the previous gain (worst residual of a kept X {kept_res:.1e})"
        )
    if "slycot SB02MD" in results:
        print(
            f"cold / SB02MD time: {results['cablerobot cold'][0] / results['slycot SB02MD'][0]:.2f}"
        )
    print()


if __name__ == "__main__":
    main()
