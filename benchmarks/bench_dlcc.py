"""Benchmark: one DLCC search on the default robot (dual_stage, the paper's section 7 path,
B fixed 0.20 m below A, SDRE, every constraint, tolerance 0.01 kg).

Prints the wall time of the search, the number of closed-loop runs, the median wall time of
one run and the ratio of the search to one run (the cost of the search in runs), all
measured in the same process with BLAS pinned to one thread. Not a test.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_dlcc.py [--robot single_stage] [--repeat 1]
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
    args = parser.parse_args()

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # the environment variable above already pins OpenBLAS
        threadpool_limits = None
    import cablerobot
    from cablerobot.dlcc import DLCCSettings, find_dlcc

    robot = cablerobot.load_robot(args.robot)
    path = cablerobot.paper_path()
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
