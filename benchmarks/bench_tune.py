"""Benchmark: the controller tuner (cablerobot.tune, docs/tuning.md) on the dual stage, SDRE
with integral action, sampled at 1 kHz with one sample of computation delay, gain updates at
100 Hz, the payload unknown, on the paper path's first second (the tuning path of
``cablerobot optimize controller``).

Prints the tuning's wall time, its evaluations and closed-loop runs, the median wall time of
one evaluation (one DLCC search) measured in the same process before the tuning, and the ratio
of the tuning to one evaluation (the tuning's cost in searches). Not a test; the target is
under 10 min on 2 cores.

    python benchmarks/bench_tune.py [--workers 2] [--max-evaluations 64]
    python benchmarks/bench_tune.py --quick   # seconds (scripts/test.sh): single stage, LQR,
        # two weights, 0.2 s, 4 evaluations; only checks that it runs
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-evaluations", type=int, default=64)
    parser.add_argument("--popsize", type=int, default=8)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="seconds: only checks that it runs")
    args = parser.parse_args()

    import cablerobot
    from cablerobot.optimize.tuning import default_parameters
    from cablerobot.tune import TuningParameter, TuningProblem, evaluate_candidate, tune_controller

    if args.quick:
        robot = cablerobot.load_robot("single_stage")
        problem = TuningProblem.from_robot(
            robot,
            cablerobot.paper_path(),
            controller=cablerobot.LQR(R=10.0),
            parameters=(
                TuningParameter("Q.position", 10.0, 1e6),
                TuningParameter("Q.velocity", 0.1, 1e3),
            ),
            duration=0.2,
        )
        args.max_evaluations = min(args.max_evaluations, 4)
        args.popsize = min(args.popsize, 4)
    else:
        robot = cablerobot.load_robot("dual_stage")
        problem = TuningProblem.from_robot(
            robot,
            cablerobot.paper_path(),
            controller=cablerobot.SDRE(integral=cablerobot.IntegralAction()),
            parameters=tuple(
                TuningParameter(n, lo, hi) for n, lo, hi in default_parameters(robot, "integral")
            ),
            gain_rate=100.0,
            duration=1.0,
            design=(
                {
                    "measurement_noise_position": 1e-6,
                    "measurement_noise_velocity": 1e-5,
                    "noise_seed": 1,
                },
            ),
        )
    # The reference: one evaluation of the box's centre (log scale), in the same process.
    mid = [0.5 * (math.log10(p.low) + math.log10(p.high)) for p in problem.parameters]
    one = []
    for _ in range(1 if args.quick else 3):
        t0 = time.perf_counter()
        e = evaluate_candidate(problem, mid)
        one.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    res = tune_controller(
        problem,
        seed=args.seed,
        max_evaluations=args.max_evaluations,
        popsize=args.popsize,
        workers=args.workers,
    )
    wall = time.perf_counter() - t0
    runs = sum(c.runs for _, c in res.candidates)
    admissible = sum(1 for _, c in res.candidates if c.admissible)
    median_one = statistics.median(one)
    print(f"problem: {robot.name}, {len(problem.parameters)} parameters, {args.workers} workers")
    print(f"one evaluation (median of {len(one)})  {median_one:.2f} s ({e.runs} runs)")
    print(f"tuning wall time                       {wall:.1f} s")
    print(f"evaluations                            {res.evaluations} ({admissible} admissible)")
    print(f"closed-loop runs                       {runs}")
    print(f"ratio tuning / one evaluation          {wall / median_one:.1f}")
    print(f"best DLCC (payload unknown)            {res.best_evaluation.capacity_kg:.4g} kg")


if __name__ == "__main__":
    main()
