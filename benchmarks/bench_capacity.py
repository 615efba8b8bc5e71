"""Benchmark: the closed-form path capacity against one closed-loop DLCC search, and the
wall time of a whole middle-path optimisation with its closed-loop verification.

All in one process, BLAS pinned to one thread; the ratios are measured in the same run (the
machine may be shared: absolute times vary, the ratio much less). Not a test.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_capacity.py [--repeat 7] [--no-optimize]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="fast capacities timed (median)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-evaluations", type=int, default=1500)
    parser.add_argument("--no-optimize", action="store_true")
    args = parser.parse_args()

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    import cablerobot
    from cablerobot.capacity import path_capacity
    from cablerobot.dlcc import DLCCSettings, find_dlcc
    from cablerobot.optimize import MiddlePathSpec, OptimizerSettings, optimize_middle_path

    ctx = threadpool_limits(1) if threadpool_limits else None
    if ctx:
        ctx.__enter__()
    try:
        robot = cablerobot.load_robot("dual_stage")
        print("bench_capacity: dual_stage, the 20 s paper path (1 ms constraint grid)")
        for label, path in (
            ("B fixed 0.20 m below A", cablerobot.paper_path()),
            (
                "B follows C 5 cm above",
                cablerobot.paper_path(middle="follow", middle_offset=(0, 0, -0.40)),
            ),
        ):
            fast_walls = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                cap = path_capacity(robot, path)
                fast_walls.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            every = path_capacity(robot, path, stride=1)
            every_wall = time.perf_counter() - t0
            # one DLCC search with the probe-run first guess (a simulator given explicitly
            # switches the fast guess off) and one with the fast guess
            t0 = time.perf_counter()
            res = find_dlcc(robot, path, "sdre", DLCCSettings(), simulator=cablerobot.simulate)
            probe_wall = time.perf_counter() - t0
            t0 = time.perf_counter()
            res_fast = find_dlcc(robot, path, "sdre", DLCCSettings())
            guided_wall = time.perf_counter() - t0
            fast = statistics.median(fast_walls)
            print(f"  {label}")
            print(
                f"    fast capacity            {cap.payload_kg:.4f} kg ({cap.binding.describe()})"
            )
            print(
                f"    fast, median of {args.repeat}       {1e3 * fast:.1f} ms "
                f"({cap.samples_evaluated} of {cap.samples} samples evaluated; every sample: "
                f"{1e3 * every_wall:.0f} ms, same capacity: {every.payload_kg == cap.payload_kg})"
            )
            print(
                f"    DLCC search, probe guess {probe_wall:.2f} s, {res.num_runs} runs -> "
                f"{res.payload_kg:.4f} kg"
            )
            print(
                f"    DLCC search, fast guess  {guided_wall:.2f} s, {res_fast.num_runs} runs -> "
                f"{res_fast.payload_kg:.4f} kg"
            )
            print(
                f"    ratio search / fast      {probe_wall / fast:.0f}x (with the fast guess: "
                f"{guided_wall / fast:.0f}x)"
            )
        if not args.no_optimize:
            spec = MiddlePathSpec()
            t0 = time.perf_counter()
            opt = optimize_middle_path(
                robot,
                spec,
                OptimizerSettings(
                    seed=1, max_evaluations=args.max_evaluations, workers=args.workers
                ),
            )
            t_opt = time.perf_counter() - t0
            best = spec.trajectory(opt.parameters, robot)
            t1 = time.perf_counter()
            cap = path_capacity(robot, best)
            res = find_dlcc(robot, best, "sdre", DLCCSettings())
            t_ver = time.perf_counter() - t1
            print(
                "  middle-path optimisation (CMA-ES, seed 1, "
                f"{opt.evaluations} evaluations, {args.workers} workers)"
            )
            print(
                f"    optimum fast capacity    {cap.payload_kg:.4f} kg ({cap.binding.describe()})"
            )
            print(
                f"    closed-loop DLCC         {res.payload_kg:.4f} kg ({res.num_runs} runs; "
                f"binding {res.binding.describe() if res.binding else res.status})"
            )
            print(
                f"    wall time                {t_opt:.1f} s optimisation + {t_ver:.1f} s "
                f"verification = {t_opt + t_ver:.1f} s"
            )
    finally:
        if ctx:
            ctx.__exit__(None, None, None)


if __name__ == "__main__":
    main()
