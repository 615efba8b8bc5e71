"""Benchmark: environment steps per second of cablerobot.gym (zero residual: the SDRE alone),
single and vectorised (gymnasium's sync and async vector envs), beside a bare
cablerobot.simulate of the same closed loop and duration (sampled timing, the gain re-solved
at every 1 kHz sample; it also checks the sampled loop's stability at every gain update,
which the environment does not) and of the continuous timing with 1 kHz gain updates, in
the same run; medians (steps of 1 ms per second of wall time) and the ratios to the bare
sampled run. Not a test.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_gym.py [--repeat 5] [--steps 1000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per row (median)")
    parser.add_argument("--steps", type=int, default=1000, help="steps (1 ms each) per run")
    parser.add_argument("--envs", type=int, default=2, help="environments of the vector envs")
    parser.add_argument(
        "--quick", action="store_true", help="one run of 50 steps per row (checks it runs)"
    )
    args = parser.parse_args()
    if args.quick:
        args.repeat, args.steps = 1, 50

    import cablerobot
    import cablerobot.gym as crgym
    import gymnasium
    import numpy as np

    print(
        f"bench_gym: {args.steps} steps of 1 ms (zero residual, payload 0.3 kg), medians of "
        f"{args.repeat}; vector envs of {args.envs}"
    )
    print(f"{'':34} {'steps/s':>12} {'x bare':>8}")
    for env_id in crgym.ENV_IDS:
        env = crgym.CableRobotEnv(crgym.ENV_IDS[env_id], start_offset=(0.0, 0.0))
        duration = args.steps / 1000.0

        def bare(timing: str = "sampled") -> float:
            t0 = time.perf_counter()
            cablerobot.simulate(
                env.robot, env.path, cablerobot.SDRE(R=10.0), payload=0.3, timing=timing,
                control_rate=1000.0, gain_rate=1000.0, output_dt=1e-3, duration=duration,
            )  # fmt: skip
            return args.steps / (time.perf_counter() - t0)

        def single() -> float:
            env.reset(seed=0, options={"payload": 0.3})
            zero = np.zeros(env.action_space.shape, dtype=np.float32)
            t0 = time.perf_counter()
            for _ in range(args.steps):
                env.step(zero)
            return args.steps / (time.perf_counter() - t0)

        def vector(mode: str) -> float:
            envs = gymnasium.make_vec(env_id, num_envs=args.envs, vectorization_mode=mode)
            envs.reset(seed=0)
            zero = np.zeros(envs.action_space.shape, dtype=np.float32)
            t0 = time.perf_counter()
            for _ in range(args.steps):
                envs.step(zero)
            rate = args.envs * args.steps / (time.perf_counter() - t0)
            envs.close()
            return rate

        rows = {
            "bare simulate (same loop)": bare,
            "bare simulate (continuous)": lambda: bare("continuous"),
            "env.step": single,
            "sync vector env (total)": lambda: vector("sync"),
            "async vector env (total)": lambda: vector("async"),
        }
        medians = {
            name: statistics.median(f() for _ in range(args.repeat)) for name, f in rows.items()
        }
        print(env_id)
        reference = medians["bare simulate (same loop)"]
        for name, rate in medians.items():
            print(f"  {name:32} {rate:12.0f} {rate / reference:8.2f}")
        env.close()


if __name__ == "__main__":
    main()
