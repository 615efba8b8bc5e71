"""Benchmark of the closed-loop simulation (not a test): the 20 s paper path with SDRE.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_simulation.py [--repeat 3] [--window 0.2]
    python benchmarks/bench_simulation.py --write-pairs pairs.npz   # (A, B) along the path
    python benchmarks/bench_simulation.py --controllers   # SDRE vs LQR vs ... (docs/controllers.md)
    python benchmarks/bench_simulation.py --quick [--controllers]   # seconds: scripts/test.sh

``--quick`` (with any mode) runs the same code on a 2 s paper path (one C++ run, 20 ms of the
Python reference, short controller cases, 5 pairs): it checks that the benchmark still runs
and prints its table; its numbers are not the ones README and the docs report.

Measured in one run, BLAS pinned to one thread:

1. ``cablerobot.simulate`` on ``dual_stage``, the paper's path (20 s), SDRE with the paper's
   weights, "continuous" timing, payload 0.5 kg known to the controller, with the default
   first-order gain hold and with the zero-order hold (gain re-solved every 1 ms and held,
   the scheme before issue 30) alternately: wall and CPU time of the whole run, the profile
   of each (integrator steps, restarts, right-hand sides, Jacobians, linear solves, gain
   updates and their time), the controller's compute time per gain update
   (state-dependent matrices + warm CARE) and per feedback evaluation, and a zero-order run
   with ``gain_tolerance`` (skipped CARE solves).
2. The "exact" timing (gain re-solved at every right-hand side): its cost and how far its
   path is from the default's.
3. The reference a user would otherwise write: the same model and the same control law
   driven from Python, ``scipy.linalg.solve_continuous_are`` at every 1 ms gain update and
   ``scipy.integrate.solve_ivp`` (BDF, the same tolerances) between updates. It is timed on
   the first ``--window`` seconds and scaled to 20 s (said so in the output); its path over
   the window is compared with the C++ one.

Targets (issue 4): whole 20 s run <= 3 s wall at 1 kHz gain updates; one gain update median
<= 100 us. Issue 30: the default run >= 3x faster than the zero-order hold, >= 150x the
Python reference (CPU time).

The CARE benchmark can import :func:`paper_path_sdre_pairs` (or read the ``.npz`` written by
``--write-pairs``) for the true state-dependent (A, B) pairs along the paper's path.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import cablerobot  # noqa: E402
import numpy as np  # noqa: E402

try:  # pin BLAS even if numpy was imported with more threads
    from threadpoolctl import threadpool_limits  # noqa: E402
except ImportError:  # pragma: no cover - optional
    threadpool_limits = None

PAYLOAD = 0.5  # kg on the end-effector (1.09 kg), known to the controller
Q_WEIGHT, R_WEIGHT = 100.0, 0.1


def paper_path_sdre_pairs(
    count: int = 200,
    payload: float = PAYLOAD,
    model_payload: float = 0.25,
    robot_name: str = "dual_stage",
    duration: float = 20.0,
):
    """The SDRE's state-dependent (A, B) pairs along a closed-loop run on the paper's path.

    The run is an SDRE simulation of `robot_name` on the paper's path (plant payload
    `payload`, controller model `model_payload`); `count` of its recorded states, evenly
    spaced in time, give ``(A(x), B(x)) = cablerobot.sdre_matrices(robot, x, model_payload)``,
    the very matrices the controller hands to its CARE solver (Q = 100 I, R = 0.1 I).

    Returns
    -------
    times : ndarray (count,)
    pairs : list of (A, B), A (2n, 2n), B (2n, m)
    """
    robot = cablerobot.load_robot(robot_name)
    result = cablerobot.simulate(
        robot,
        cablerobot.paper_path(duration=duration),
        "sdre",
        payload=payload,
        model_payload=model_payload,
    )
    rows = np.linspace(0, len(result.t) - 1, count).round().astype(int)
    pairs = []
    for k in rows:
        x = np.concatenate([result.X[k], result.Xd[k]])
        pairs.append(cablerobot.sdre_matrices(robot, x, model_payload))
    return result.t[rows], pairs


def write_pairs(path: str, count: int, duration: float = 20.0) -> None:
    times, pairs = paper_path_sdre_pairs(count, duration=duration)
    np.savez(
        path,
        t=times,
        A=np.array([a for a, _ in pairs]),
        B=np.array([b for _, b in pairs]),
        Q=Q_WEIGHT * np.eye(pairs[0][0].shape[0]),
        R=R_WEIGHT * np.eye(pairs[0][1].shape[1]),
    )
    print(
        f"wrote {len(pairs)} (A, B) pairs along the paper's path to {path} (arrays t, A, B, Q, R)"
    )


def compare_controllers(quick: bool = False) -> None:
    """Largest end-effector error of each controller under payload uncertainty (the table of
    docs/controllers.md), and how much the SDRE gain moves along the paper's path. `quick`:
    2 s paths (1 s for the fast circle), 5 gain samples."""
    import scipy.linalg

    robot = cablerobot.load_robot("dual_stage")
    Q, R = Q_WEIGHT * np.eye(24), R_WEIGHT * np.eye(12)

    def gain(x, payload):
        A, B = cablerobot.sdre_matrices(robot, x, payload)
        return np.linalg.solve(R, B.T @ scipy.linalg.solve_continuous_are(A, B, Q, R))

    K_home = gain(np.concatenate([robot.home, np.zeros(12)]), 0.25)
    duration = 2.0 if quick else 20.0
    X, Xd, _ = cablerobot.paper_path(duration=duration).evaluate(
        np.linspace(0.0, duration, 5 if quick else 81), robot
    )
    change = max(
        np.linalg.norm(gain(np.concatenate([a, b]), 0.25) - K_home) / np.linalg.norm(K_home)
        for a, b in zip(X, Xd, strict=True)
    )
    print(
        f"SDRE gain along the paper's path vs the home gain: at most {100 * change:.1f} % "
        "(relative Frobenius norm)"
    )
    fast = 1.0 if quick else 5.0
    cases = [
        (
            "paper path, 0.5 kg carried, 0.25 kg assumed",
            cablerobot.paper_path(duration=duration),
            0.5,
            0.25,
        ),
        (
            "same, rotational variant",
            cablerobot.paper_path(rotation=True, duration=duration),
            0.5,
            0.25,
        ),
        ("B following C", cablerobot.paper_path(middle="follow", duration=duration), 0.5, 0.25),
        ("2.5 kg carried, 0.25 kg assumed", cablerobot.paper_path(duration=duration), 2.5, 0.25),
        (
            f"r = 0.15 m in {fast:g} s, 0.5 / 0.25 kg",
            cablerobot.paper_path(radius=0.15, duration=fast),
            0.5,
            0.25,
        ),
    ]
    names = ("sdre", "lqr", "computed_torque", "open_loop")
    print("| case | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for label, path, payload, model in cases:
        errors = [
            cablerobot.simulate(
                robot, path, name, payload=payload, model_payload=model
            ).summary.max_position_error.value
            for name in names
        ]
        print(f"| {label} | " + " | ".join(f"{1e3 * e:.3f} mm" for e in errors) + " |")


def python_reference(robot, path, duration: float, rtol: float, atol: float, atol_velocity: float):
    """The same model and SDRE law from Python: SciPy's CARE at 1 kHz, solve_ivp (BDF), over
    the first `duration` seconds of `path`."""
    import scipy.integrate
    import scipy.linalg

    n, m = robot.num_coordinates, robot.num_cables
    Q, R = Q_WEIGHT * np.eye(2 * n), R_WEIGHT * np.eye(m)
    X0, Xd0, _ = path.evaluate(0.0, robot)
    x = np.concatenate([X0, Xd0])
    tolerances = np.concatenate([np.full(n, atol), np.full(n, atol_velocity)])
    care_times = []
    samples = [x.copy()]
    K = np.zeros((m, 2 * n))

    def rhs(t, y):
        Xd_, Vd_, Ad_ = path.evaluate(t, robot)
        tau_ff = robot.inverse_dynamics(Xd_, Vd_, Ad_, payload=PAYLOAD).torques
        tau = tau_ff - K @ (y - np.concatenate([Xd_, Vd_]))
        return np.concatenate([y[n:], robot.forward_dynamics(y[:n], y[n:], tau, payload=PAYLOAD)])

    start, cpu_start = time.perf_counter(), time.process_time()
    steps = int(round(duration * 1000))
    for k in range(steps):
        t0, t1 = k * 1e-3, (k + 1) * 1e-3
        c0 = time.perf_counter()
        A, B = cablerobot.sdre_matrices(robot, x, PAYLOAD)
        P = scipy.linalg.solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ P)
        care_times.append(time.perf_counter() - c0)
        sol = scipy.integrate.solve_ivp(rhs, (t0, t1), x, method="BDF", rtol=rtol, atol=tolerances)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at t = {t0}: {sol.message}")
        x = sol.y[:, -1]
        samples.append(x.copy())
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    return wall, cpu, np.array(care_times), np.array(samples)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of the C++ simulation (median)")
    parser.add_argument(
        "--window",
        type=float,
        default=0.2,
        help="seconds of the path run by the Python reference (then scaled to 20 s)",
    )
    parser.add_argument("--write-pairs", metavar="FILE.npz", help="write (A, B) pairs and exit")
    parser.add_argument("--pairs", type=int, default=200, help="number of pairs for --write-pairs")
    parser.add_argument(
        "--controllers",
        action="store_true",
        help="print the SDRE / LQR / computed torque / open loop comparison under "
        "payload uncertainty (docs/controllers.md) and exit",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="seconds instead of minutes (a 2 s path, one run, 20 ms of the Python reference; "
        "with --controllers short cases, with --write-pairs at most 5 pairs): only checks "
        "that the benchmark runs (scripts/test.sh)",
    )
    args = parser.parse_args(argv)
    if threadpool_limits is not None:
        threadpool_limits(1)
    duration = 2.0 if args.quick else 20.0  # the paper's path is 20 s
    if args.quick:
        args.repeat, args.window, args.pairs = 1, min(args.window, 0.02), min(args.pairs, 5)
    if args.write_pairs:
        write_pairs(args.write_pairs, args.pairs, duration)
        return 0
    if args.controllers:
        compare_controllers(args.quick)
        return 0

    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path(duration=duration)
    print(
        f"cablerobot closed-loop benchmark: dual_stage, paper path {duration:g} s, SDRE Q = 100 I, "
        f"R = 0.1 I, payload {PAYLOAD} kg known, gain at 1 kHz; BLAS threads pinned to 1"
        + (" (--quick: not the figures to quote)" if args.quick else "")
    )

    # Wall time and the process's CPU time (BLAS pinned to one thread, the run is single-threaded):
    # on a shared machine the wall time also counts the time other processes hold the cores, so
    # the ratios to the Python reference are taken on CPU time (both printed). The default
    # (first-order gain hold) and the zero-order hold (the scheme before issue 30) alternate.
    def timed_runs(**options):
        start, cpu_start = time.perf_counter(), time.process_time()
        result = cablerobot.simulate(robot, path, "sdre", payload=PAYLOAD, **options)
        return time.perf_counter() - start, time.process_time() - cpu_start, result

    runs, zoh_runs = [], []
    for _ in range(args.repeat):
        runs.append(timed_runs())
        zoh_runs.append(timed_runs(gain_hold="zero_order"))
    walls = [w for w, _, _ in runs]
    wall = statistics.median(walls)
    cpu = statistics.median([c for _, c, _ in runs])
    result = sorted(runs, key=lambda r: r[1])[len(runs) // 2][2]
    zoh_wall = statistics.median([w for w, _, _ in zoh_runs])
    zoh_cpu = statistics.median([c for _, c, _ in zoh_runs])
    zoh = sorted(zoh_runs, key=lambda r: r[1])[len(zoh_runs) // 2][2]
    g, f = result.gain_update_time_us, result.feedback_time_us

    def profile(label, r, run_cpu):
        i, d, gt = r.integrator, r.controller_diagnostics, r.gain_update_time_us
        print(
            f"   {label}: CPU {run_cpu:.3f} s; {i.steps} steps, {i.reinitialisations} restarts, "
            f"{i.rhs_evaluations} + {i.jacobian_rhs_evaluations} right-hand sides, "
            f"{i.jacobian_evaluations} Jacobians, {i.linear_solver_setups} LU setups, "
            f"{i.nonlinear_iterations} Newton iterations (linear solves); "
            f"{gt.count} gain updates ({d.gain_updates} CARE solves, {d.gain_solves_skipped} "
            f"skipped), {gt.count * gt.mean_us / 1e6:.3f} s in them"
        )

    print("\n1. C++ (cablerobot.simulate, timing='continuous')")
    print(
        f"   whole {duration:g} s run:        median {wall:.3f} s wall over {args.repeat} runs "
        f"(min {min(walls):.3f}, max {max(walls):.3f}); CPU time median {cpu:.3f} s   "
        "target <= 3 s"
    )
    print(
        f"   zero-order gain hold:  median {zoh_wall:.3f} s wall, CPU {zoh_cpu:.3f} s; "
        f"default / zero-order = {zoh_cpu / cpu:.2f} x faster (CPU)   target >= 3 x"
    )
    profile("profile, default (first-order hold)", result, cpu)
    profile("profile, zero-order hold          ", zoh, zoh_cpu)
    print(
        f"   path difference:       max |X_first - X_zero| = {np.abs(result.X - zoh.X).max():.2e} "
        f"(m or rad); max error {result.summary.max_position_error.value:.6e} m vs "
        f"{zoh.summary.max_position_error.value:.6e} m"
    )
    print(
        f"   per gain update:       median {g.median_us:.1f} us, p99 {g.p99_us:.1f} us, "
        f"max {g.max_us:.1f} us ({g.count} updates)   target median <= 100 us"
    )
    print(
        f"   per feedback eval.:    median {f.median_us:.2f} us, p99 {f.p99_us:.2f} us, "
        f"max {f.max_us:.1f} us ({f.count} evaluations)"
    )
    print(f"   max position error:    {result.summary.max_position_error.value:.3e} m")
    for tolerance in (1e-4,):
        c0 = time.process_time()
        skipping = cablerobot.simulate(
            robot, path, "sdre", payload=PAYLOAD, gain_hold="zero_order", gain_tolerance=tolerance
        )
        skip_cpu = time.process_time() - c0
        d = skipping.controller_diagnostics
        print(
            f"   zero-order, gain_tolerance {tolerance:g}: CPU {skip_cpu:.3f} s, "
            f"{d.gain_updates} CARE solves, {d.gain_solves_skipped} skipped (largest estimated "
            f"gain error {d.max_skip_error_estimate:.1e}); max |X - X_zero| = "
            f"{np.abs(skipping.X - zoh.X).max():.2e}"
        )

    start = time.perf_counter()
    exact = cablerobot.simulate(robot, path, "sdre", payload=PAYLOAD, timing="exact")
    wall_exact = time.perf_counter() - start
    print("\n2. timing='exact' (gain re-solved at every right-hand side)")
    print(
        f"   whole {duration:g} s run:        {wall_exact:.3f} s wall ({wall_exact / wall:.2f} x the default), "
        f"{exact.controller_diagnostics.gain_updates} CARE solves, "
        f"{exact.integrator.steps} steps"
    )
    print(
        f"   path difference:       max |X_exact - X_default| = {np.abs(exact.X - result.X).max():.2e} "
        f"(m or rad); max error {exact.summary.max_position_error.value:.3e} m vs "
        f"{result.summary.max_position_error.value:.3e} m"
    )

    window = args.window
    py_wall, py_cpu, care_times, py_states = python_reference(
        robot, path, window, rtol=1e-8, atol=1e-10, atol_velocity=1e-7
    )
    scaled = py_wall * duration / window
    scaled_cpu = py_cpu * duration / window
    cpp_states = np.hstack([result.X, result.Xd])[: len(py_states)]  # both every 1 ms
    print(
        f"\n3. Python reference (SciPy solve_continuous_are at 1 kHz + solve_ivp BDF), "
        f"first {window:g} s timed, scaled to {duration:g} s"
    )
    print(
        f"   {window:g} s of path:         {py_wall:.2f} s wall, {py_cpu:.2f} s CPU  ->  {duration:g} s: "
        f"~{scaled:.0f} s wall, ~{scaled_cpu:.0f} s CPU"
    )
    print(
        f"   per gain update:       median {1e6 * np.median(care_times):.1f} us "
        f"(SciPy CARE + the same (A, B))"
    )
    print(
        f"   path vs C++:           max |x_python - x_cpp| = {np.abs(py_states - cpp_states).max():.2e} "
        f"over the window"
    )
    print("\nratios (same run):")
    print(
        f"   zero-order hold:  Python reference / cablerobot = {scaled_cpu / zoh_cpu:.0f} x CPU time"
    )
    print(
        f"   whole run:        Python reference / cablerobot = {scaled_cpu / cpu:.0f} x CPU time "
        f"({scaled / wall:.0f} x wall time)   target >= 150 x"
    )
    print(
        f"   per gain update:  SciPy / cablerobot (median)   = "
        f"{1e6 * np.median(care_times) / g.median_us:.1f} x"
    )
    print("\n| quantity | cablerobot | Python + SciPy reference | ratio |")
    print("|---|---|---|---|")
    print(
        f"| {duration:g} s paper path, SDRE, 1 kHz gain (CPU time) | {cpu:.2f} s | ~{scaled_cpu:.0f} s "
        f"(scaled from {window:g} s) | {scaled_cpu / cpu:.0f} x |"
    )
    print(f"| the same, wall time | {wall:.2f} s | ~{scaled:.0f} s | {scaled / wall:.0f} x |")
    print(
        f"| gain update, median | {g.median_us:.1f} us | {1e6 * np.median(care_times):.1f} us | "
        f"{1e6 * np.median(care_times) / g.median_us:.1f} x |"
    )
    print(
        f"| the same, zero-order gain hold (CPU time) | {zoh_cpu:.2f} s | ~{scaled_cpu:.0f} s | "
        f"{scaled_cpu / zoh_cpu:.0f} x |"
    )
    print(f"| 'exact' timing, {duration:g} s | {wall_exact:.2f} s | | |")
    if args.quick:
        print("\ntargets: not evaluated (--quick: a 2 s path)")
        return 0
    print(
        f"\ntargets: 20 s run <= 3 s: {'met' if wall <= 3.0 else 'NOT met'}; "
        f"gain update median <= 100 us: {'met' if g.median_us <= 100.0 else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
