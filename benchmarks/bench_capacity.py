"""Benchmark: the closed-form path capacity against one closed-loop DLCC search, and the
wall time of a whole middle-path optimisation with its closed-loop verification.

All in one process, BLAS pinned to one thread; the ratios are measured in the same run (the
machine may be shared: absolute times vary, the ratio much less). Not a test.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_capacity.py [--repeat 7] [--no-optimize]
    python benchmarks/bench_capacity.py --quick   # seconds (scripts/test.sh): one 4 s path,
        # 2 repeats, searches to 0.1 kg, an optimisation of 8 evaluations on one worker: only
        # checks that it runs, not the figures to quote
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
    parser.add_argument(
        "--quick", action="store_true", help="seconds: only checks that it runs (scripts/test.sh)"
    )
    args = parser.parse_args()
    duration = 4.0 if args.quick else 20.0  # the paper's path is 20 s (4 s: still a search)
    if args.quick:
        args.repeat, args.max_evaluations, args.workers = 2, 8, 1

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    import cablerobot
    from cablerobot.capacity import path_capacity
    from cablerobot.dlcc import DLCCSettings, find_dlcc
    from cablerobot.optimize.search import MiddlePathSpec, OptimizerSettings, optimize_middle_path

    ctx = threadpool_limits(1) if threadpool_limits else None
    if ctx:
        ctx.__enter__()
    try:
        robot = cablerobot.load_robot("dual_stage")
        print(
            f"bench_capacity: dual_stage, the {duration:g} s paper path (1 ms constraint grid)"
            + (" (--quick: not the figures to quote)" if args.quick else "")
        )
        # --quick: one path, and the searches stop at 0.1 kg instead of the default 0.01 kg.
        search = DLCCSettings(tolerance=0.1) if args.quick else DLCCSettings()
        paths = (
            ("B fixed 0.20 m below A", cablerobot.paper_path(duration=duration)),
            (
                "B follows C 5 cm above",
                cablerobot.paper_path(
                    middle="follow", middle_offset=(0, 0, -0.40), duration=duration
                ),
            ),
        )
        for label, path in paths[:1] if args.quick else paths:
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
            res = find_dlcc(robot, path, "sdre", search, simulator=cablerobot.simulate)
            probe_wall = time.perf_counter() - t0
            t0 = time.perf_counter()
            res_fast = find_dlcc(robot, path, "sdre", search)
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
            spec = MiddlePathSpec(duration=duration)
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
            res = find_dlcc(robot, best, "sdre", search)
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
