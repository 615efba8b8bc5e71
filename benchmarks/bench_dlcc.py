"""Benchmark: one DLCC search on the default robot (dual_stage, the paper's section 7 path,
B fixed 0.20 m below A, SDRE, every constraint, tolerance 0.01 kg).

Prints the wall time of the search, the number of closed-loop runs, the median wall time of
one run and the ratio of the search to one run (the cost of the search in runs), all
measured in the same process with BLAS pinned to one thread. Not a test.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_dlcc.py [--robot single_stage] [--repeat 1]
    python benchmarks/bench_dlcc.py --quick   # seconds (scripts/test.sh): a 4 s path, tolerance
        # 0.05 kg; only checks that it runs, not the figures to quote
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="dual_stage")
    parser.add_argument("--repeat", type=int, default=1, help="number of searches (median)")
    parser.add_argument("--tolerance", type=float, default=0.01)
    parser.add_argument(
        "--quick", action="store_true", help="seconds: only checks that it runs (scripts/test.sh)"
    )
    args = parser.parse_args()
    duration = 4.0 if args.quick else 20.0  # the paper's path is 20 s (4 s: still a search)
    if args.quick:
        args.tolerance = max(args.tolerance, 0.05)

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # the environment variable above already pins OpenBLAS
        threadpool_limits = None
    import cablerobot
    from cablerobot.dlcc import DLCCSettings, find_dlcc

    robot = cablerobot.load_robot(args.robot)
    path = cablerobot.paper_path(duration=duration)
    ctx = threadpool_limits(1) if threadpool_limits else None
    try:
        if ctx:
            ctx.__enter__()
        walls, results = [], []
        for _ in range(args.repeat):
            start = time.perf_counter()
            res = find_dlcc(robot, path, "sdre", DLCCSettings(tolerance=args.tolerance))
            walls.append(time.perf_counter() - start)
            results.append(res)
    finally:
        if ctx:
            ctx.__exit__(None, None, None)
    res = results[-1]
    run_walls = [s.wall_time for r in results for s in r.history]
    complete = [s.wall_time for r in results for s in r.history if not s.stopped_early]
    search = statistics.median(walls)
    one_run = statistics.median(complete) if complete else statistics.median(run_walls)
    print(
        f"bench_dlcc: robot {args.robot}, paper path (B fixed at z = -0.20 m), SDRE, "
        f"tolerance {args.tolerance:g} kg"
        + (f" (--quick: a {duration:g} s path, not the figures to quote)" if args.quick else "")
    )
    print(
        f"  DLCC                     {res.payload_kg:.4f} kg  (binding: "
        f"{res.binding.describe() if res.binding else res.status})"
    )
    print(f"  search wall time median  {search:.2f} s over {args.repeat} search(es)")
    print(
        f"  closed-loop runs         {res.num_runs}  "
        f"({sum(s.stopped_early for s in res.history)} stopped early at a violation)"
    )
    print(f"  one complete run median  {one_run:.2f} s")
    print(f"  ratio search / one run   {search / one_run:.2f}")


if __name__ == "__main__":
    main()
