"""Benchmark of the elastic plant (not a test): the 20 s paper path on ``dual_stage`` with
EA = 30 kN against the rigid run in the same process (issue 24).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_elastic.py [--repeat 3] [--duration 20]
    python benchmarks/bench_elastic.py --quick   # 2 s of the path, one repetition: scripts/test.sh

Measured alternately in one process (CPU time of the whole run, median of ``--repeat``):

1. the rigid simulator (``cablerobot.simulate``), SDRE, payload 0.5 kg known, continuous timing,
   with its default first-order gain hold and with the zero-order hold (the gain re-solved
   every 1 ms and held: the scheme the elastic plant's closed loop uses);
2. the elastic plant (``cablerobot.elastic.simulate_elastic``), the same controller, EA = 30 kN
   and CA = 30 N s (a 1 ms relaxation time), with the state measured (it diverges: the time
   to the failure is printed), with the encoders and the rigid estimate, with the encoders and
   stretch compensation, and the last without cable damping (CA = 0).

Printed: medians, the ratio of each elastic run to the rigid runs, CVODE's steps, Jacobian
evaluations and right-hand sides, root evaluations and slack/re-tension events, the worst
(slowest) repetition, and the largest distance of C from its desired position. Target (issue
24): the elastic run at most 3x the rigid run's time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from typing import Any, Callable, Dict, List, Tuple

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import cablerobot  # noqa: E402
import numpy as np  # noqa: E402
from cablerobot import elastic  # noqa: E402

EA, CA, PAYLOAD = 30e3, 30.0, 0.5


def _c_error(robot: Any, X: np.ndarray, X_desired: np.ndarray) -> float:
    c = robot.body_names.index("C")
    pos = slice(6 * c, 6 * c + 3)
    return float(np.max(np.linalg.norm(X[:, pos] - X_desired[:, pos], axis=1)))


def main(argv: List[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--quick", action="store_true", help="2 s of the path, one repetition")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeat, args.duration = 1, 2.0
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path()
    common = dict(payload=PAYLOAD, duration=args.duration, output_dt=0.01)

    def rigid(hold: str) -> Callable[[], Any]:
        return lambda: cablerobot.simulate(robot, path, "sdre", gain_hold=hold, **common)

    def plant(ca: float = CA, **kw: Any) -> Callable[[], Any]:
        def run() -> Any:
            try:
                return elastic.simulate_elastic(robot, path, "sdre", ea=EA, ca=ca, **common, **kw)
            except cablerobot.SimulationError as exc:  # the state-fed loop diverges at 30 kN
                return exc

        return run

    runs: Dict[str, Callable[[], Any]] = {
        "rigid, first-order hold (default)": rigid("first_order"),
        "rigid, zero-order hold": rigid("zero_order"),
        "elastic 30 kN, state": plant(),
        "elastic 30 kN, encoders": plant(measurement="encoders"),
        "elastic 30 kN, encoders + compensation": plant(
            measurement="encoders", stretch_compensation=True
        ),
        "elastic 30 kN, CA = 0, encoders + compensation": plant(
            ca=0.0, measurement="encoders", stretch_compensation=True
        ),
    }
    times: Dict[str, List[float]] = {name: [] for name in runs}
    last: Dict[str, Any] = {}
    for _ in range(args.repeat):
        for name, run in runs.items():
            start = time.process_time()
            last[name] = run()
            times[name].append(time.process_time() - start)
    print(
        f"dual_stage, paper path {args.duration:g} s, SDRE, payload {PAYLOAD} kg known, "
        f"EA {EA:g} N, CA {CA:g} N s; CPU time, median of {args.repeat} (worst in brackets)"
    )
    ref_first = statistics.median(times["rigid, first-order hold (default)"])
    ref_zero = statistics.median(times["rigid, zero-order hold"])
    header = (
        "| run | median | worst | / rigid first-order | / rigid zero-order | steps | "
        "Jacobians | rhs | root evals | events | C error |"
    )
    print(header)
    print("|---" * 11 + "|")
    for name, values in times.items():
        r = last[name]
        med = statistics.median(values)
        if isinstance(r, Exception):
            print(f"| {name} | {med:.3f} s | {max(values):.3f} s | diverges: {str(r)[:90]} |")
            continue
        if name.startswith("rigid"):
            stats: Tuple[Any, ...] = (
                r.integrator.steps,
                r.integrator.jacobian_evaluations,
                r.integrator.rhs_evaluations,
                "-",
                "-",
            )
            err = _c_error(robot, r.X, r.X_desired)
        else:
            stats = (
                r.integrator.steps,
                r.integrator.jacobian_evaluations,
                r.integrator.rhs_evaluations,
                r.root_evaluations,
                len(r.events),
            )
            err = _c_error(robot, r.X, r.X_desired)
        print(
            f"| {name} | {med:.3f} s | {max(values):.3f} s | {med / ref_first:.2f} x | "
            f"{med / ref_zero:.2f} x | " + " | ".join(str(s) for s in stats) + f" | "
            f"{err * 1e3:.3g} mm |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
