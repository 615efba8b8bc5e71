"""Throughput of a study on the local Dask cluster against a plain loop, measured in one run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_study.py [--n 200] [--workers 2]

The same Monte Carlo study (the dual stage, SDRE, the paper's circle in 2 s, an unknown payload
U(0, 0.5) kg, the controller assuming 0.25 kg) is run
  1. in a plain loop in this process (``closed_loop`` called N times: the reference), then
  2. by ``cablerobot.study.run`` on a LocalCluster of ``--workers`` processes into a fresh
     database (scheduling, pickling and SQLite commits included; the cluster's start-up,
     a fixed cost per study, is timed separately).
It prints both wall times, the speed-up, and the overhead per run: the workers' busy time not
spent inside the runs, ``(workers * wall - sum of run times) / N``, as a share of a run. It
also times ``study status`` on a database of 100,000 rows (median of 5).

On a machine shared with other users and the kernel's autogroup scheduling on
(/proc/sys/kernel/sched_autogroup_enabled = 1), CPU time is shared fairly between *sessions*
when the machine is oversubscribed: the reference loop and the local cluster's workers, all
in the benchmark's session, then get one session's share together and the cluster cannot be
faster than the loop. ``--own-sessions`` moves each worker into its own session
(``os.setsid`` on the workers) so that each worker gets the share the reference loop gets;
on an otherwise idle machine it makes no difference.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

STUDY = """
name = "bench"
robot = "dual_stage"
[payload]
model = 0.25
[trajectory]
duration = 2.0
[timing]
output_dt = 0.002
[[parameters]]
name = "payload"
distribution = "uniform"
low = 0.0
high = 0.5
[design]
type = "monte_carlo"
n = {n}
seed = 1
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--own-sessions",
        action="store_true",
        help="move each worker into its own session (see the module docstring)",
    )
    args = parser.parse_args()

    load_before = os.getloadavg()[0]
    from cablerobot import study
    from cablerobot.study.execute import samples
    from cablerobot.study.runs import RunRecord, closed_loop
    from cablerobot.study.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.toml")
        with open(path, "w") as f:
            f.write(STUDY.format(n=args.n))
        spec = study.load_study(path)
        names, matrix, _ = samples(spec.canonical())
        inputs = spec.run_inputs()

        start = time.perf_counter()
        loop_metrics = [
            closed_loop(inputs, dict(zip(names, row, strict=True))).metrics
            for row in matrix.tolist()
        ]
        loop_wall = time.perf_counter() - start

        db = os.path.join(tmp, "bench.db")
        from dask.distributed import Client, LocalCluster

        start = time.perf_counter()
        cluster = LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            memory_limit=0,
        )
        client = Client(cluster)
        client.run(lambda: __import__("cablerobot.study.runs"))  # workers import the package
        if args.own_sessions:
            client.run(os.setsid)
        startup = time.perf_counter() - start
        start = time.perf_counter()
        frame = study.run(spec, db, client=client)
        cluster_wall = time.perf_counter() - start
        client.close()
        cluster.close()
        same = all(
            frame.iloc[i]["max_tracking_error"] == loop_metrics[i]["max_tracking_error"]
            for i in range(len(frame))
        )
        run_seconds = float(frame["wall_time"].sum())
        overhead = (args.workers * cluster_wall - run_seconds) / len(frame)
        mean_run = run_seconds / len(frame)

        # study status on 100,000 rows
        big = os.path.join(tmp, "big.db")
        store = Store(big, spec, 100000)
        store.add(
            RunRecord(f"{i:064x}", i, {"payload": 0.1}, "ok", {"max_tracking_error": 1e-4})
            for i in range(100000)
        )
        store.close()
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            study.read_status(big)
            times.append(time.perf_counter() - t0)

    sessions = ", each in its own session" if args.own_sessions else ""
    print(
        f"{args.n} runs of the 2 s paper path, dual stage, SDRE ({os.cpu_count()} cores, "
        f"{args.workers} workers{sessions}; load average before: {load_before:.1f})"
    )
    print(
        f"  plain loop, one process : {loop_wall:8.1f} s  ({loop_wall / args.n * 1e3:.0f} ms per run)"
    )
    print(f"  study.run, LocalCluster : {cluster_wall:8.1f} s  (scheduling, SQLite included)")
    print(f"  cluster start-up        : {startup:8.1f} s  (once per study)")
    with_startup = loop_wall / (cluster_wall + startup)
    print(
        f"  speed-up                : {loop_wall / cluster_wall:8.2f} x  ({with_startup:.2f} x with the start-up)"
    )
    print(
        f"  mean run on a worker    : {mean_run * 1e3:8.0f} ms (loop: {loop_wall / args.n * 1e3:.0f} ms)"
    )
    print(
        f"  overhead per run        : {overhead * 1e3:8.1f} ms = {100 * overhead / mean_run:.2f} % of a run"
    )
    print(f"  same metrics as the loop: {same}")
    print(
        f"  study status, 100,000 rows: median {statistics.median(times) * 1e3:.1f} ms, max {max(times) * 1e3:.1f} ms"
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
