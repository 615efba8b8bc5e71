"""Benchmark: one time-optimal retiming of the paper's circle (dual stage, B fixed, 1 kg)
against the number of grid intervals, split into the model rows, the two passes and the dense
re-check; the ratios to the 1000-interval solve in the same run. Not a test.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_retime.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="retimings timed per size (median)")
    parser.add_argument("--grids", default="250,500,1000,2000")
    parser.add_argument(
        "--quick", action="store_true", help="one retiming of 100 intervals (checks it runs)"
    )
    args = parser.parse_args()
    if args.quick:
        args.repeat, args.grids = 1, "100"

    import cablerobot
    from cablerobot.retime import RetimeSettings, circle_path, retime

    robot = cablerobot.load_robot("dual_stage")
    path = circle_path()
    grids = [int(g) for g in args.grids.split(",")]
    print("bench_retime: dual_stage, the paper's circle, B fixed, 1 kg; medians of", args.repeat)
    print(
        f"{'grid':>6} {'total s':>9} {'rows s':>8} {'passes s':>9} {'check s':>8} {'duration s':>11}"
    )
    medians = {}
    for n in grids:
        walls, rows, passes, checks = [], [], [], []
        res = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = retime(robot, path, 1.0, RetimeSettings(grid_points=n))
            walls.append(time.perf_counter() - t0)
            rows.append(res.model_seconds)
            passes.append(res.solve_seconds)
            checks.append(res.check_seconds)
        assert res is not None
        medians[n] = statistics.median(walls) - statistics.median(checks)
        print(
            f"{n:>6} {statistics.median(walls):9.3f} {statistics.median(rows):8.3f} "
            f"{statistics.median(passes):9.3f} {statistics.median(checks):8.3f} "
            f"{res.duration:11.5f}"
        )
    if 1000 in medians:
        print("solve time (rows + passes) relative to 1000 intervals:")
        for n in grids:
            print(f"  {n:>6}: {medians[n] / medians[1000]:.2f}x")


if __name__ == "__main__":
    main()
