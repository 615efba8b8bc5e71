"""Throughput of a study on the local Dask cluster against a plain loop, measured in one run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_study.py [--n 200] [--workers 2]
        [--rounds 4] [--own-sessions]
    .venv/bin/python benchmarks/bench_study.py --quick   # 2 runs, 1 worker, 1 round, status of
        # 1,000 rows: only checks that it runs (scripts/test.sh), not the figures to quote

The same Monte Carlo runs (the dual stage, SDRE, the paper's circle in 2 s, an unknown payload
U(0, 0.5) kg, the controller assuming 0.25 kg) are run
  1. in a plain loop in this process (``closed_loop`` called for each: the reference), and
  2. by ``cablerobot.study.run`` on the LocalCluster ``study run`` starts
     (``cablerobot.study.execute.local_cluster``) of ``--workers`` processes into a fresh
     database (scheduling, pickling and SQLite commits included; the cluster's start-up,
     a fixed cost per study, is timed separately, and so is reading the table back, which
     imports pandas),
in ``--rounds`` rounds (default 4: four studies of N/4 runs, seeds 1-4), alternating which of
the two goes first, so that on a machine whose other load changes by the minute both sides
see the same mix of it (the per-round ratios show how much it moved). Each round's cluster
study pays its own start and tail (the first tasks of one run, the last runs finishing), so
rounds make the cluster's figure slightly conservative.
It prints both wall times and the speed-up, then where the workers' time went
(``cablerobot.study.execute.ExecutionStats``: between the first submit and the last commit
every worker is inside a run, inside a task outside its runs, idle between two of its tasks,
before its first or after its last one; these add up to ``workers * wall``). The overhead per
run is the in-task and between-task time per run (the scheduler's round trips, transfers,
the driver's commits when they delay the next task), as a share of a run; the start and the
tail are per study. The CPU time of every process of the cluster (the driver with its
in-process scheduler, the nannies, the workers) against the runs' own CPU time shows what the
machinery costs on a machine whose cores are all busy. It also times ``study status`` on a
database of 100,000 rows (median of 5).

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
from typing import Any, Dict, List, Tuple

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
seed = {seed}
"""


def _cpu_seconds(processes: list) -> float:  # type: ignore[type-arg]
    total = 0.0
    for process in processes:
        try:
            times = process.cpu_times()
            total += times.user + times.system
        except Exception:  # noqa: BLE001 - a process that ended has no times left to read
            pass
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--rounds",
        type=int,
        default=4,
        help="alternate the loop and the cluster in this many rounds (a busy machine's load "
        "then weighs on both alike)",
    )
    parser.add_argument(
        "--own-sessions",
        action="store_true",
        help="move each worker into its own session (see the module docstring)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="seconds: only checks that it runs (scripts/test.sh)"
    )
    args = parser.parse_args()
    rows = 1000 if args.quick else 100000  # the database `study status` reads
    if args.quick:
        args.n, args.workers, args.rounds = 2, 1, 1

    import psutil

    load_before = os.getloadavg()
    from cablerobot import study
    from cablerobot.study.analysis import table
    from cablerobot.study.execute import ExecutionStats, execute, local_cluster, samples
    from cablerobot.study.runs import RunRecord, closed_loop
    from cablerobot.study.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        from dask.distributed import Client

        start = time.perf_counter()
        cluster = local_cluster(args.workers)  # the cluster `study run` starts
        client = Client(cluster)
        client.run(lambda: __import__("cablerobot.study.runs"))  # workers import the package
        if args.own_sessions:
            client.run(os.setsid)
        startup = time.perf_counter() - start
        processes = [psutil.Process()] + psutil.Process().children(recursive=True)

        # Rounds, alternating which side goes first (loop, cluster; cluster, loop; ...), so
        # that both see the same mix of the machine's other load.
        loop_wall = loop_cpu = execute_wall = table_wall = cpu_all = 0.0
        all_stats: List[ExecutionStats] = []
        same = True
        per_round = []
        for r in range(args.rounds):
            n_r = args.n // args.rounds + (1 if r < args.n % args.rounds else 0)
            path = os.path.join(tmp, f"bench{r}.toml")
            with open(path, "w") as f:
                f.write(STUDY.format(n=n_r, seed=r + 1))
            spec = study.load_study(path)
            names, matrix, _ = samples(spec.canonical())
            inputs = spec.run_inputs()

            def loop() -> Tuple[float, float, List[Dict[str, float]]]:
                start, cpu = time.perf_counter(), time.process_time()
                metrics = [
                    closed_loop(inputs, dict(zip(names, row, strict=True))).metrics
                    for row in matrix.tolist()
                ]
                return time.perf_counter() - start, time.process_time() - cpu, metrics

            def on_cluster() -> Tuple[float, float, float, ExecutionStats, Any]:
                cpu_before = _cpu_seconds(processes)
                start = time.perf_counter()
                stats = execute(spec, os.path.join(tmp, f"bench{r}.db"), client=client)
                wall = time.perf_counter() - start
                cpu = _cpu_seconds(processes) - cpu_before
                start = time.perf_counter()
                frame = table(os.path.join(tmp, f"bench{r}.db"))
                assert stats is not None
                return wall, time.perf_counter() - start, cpu, stats, frame

            if r % 2 == 0:
                lw, lc, loop_metrics = loop()
                ew, tw, cc, stats, frame = on_cluster()
            else:
                ew, tw, cc, stats, frame = on_cluster()
                lw, lc, loop_metrics = loop()
            loop_wall, loop_cpu = loop_wall + lw, loop_cpu + lc
            execute_wall, table_wall, cpu_all = execute_wall + ew, table_wall + tw, cpu_all + cc
            all_stats.append(stats)
            per_round.append(lw / (ew + tw))
            same = same and all(
                frame.iloc[i]["max_tracking_error"] == loop_metrics[i]["max_tracking_error"]
                for i in range(len(frame))
            )
        client.close()
        cluster.close()
        cluster_wall = execute_wall + table_wall
        stats = ExecutionStats(
            runs=sum(s.runs for s in all_stats),
            tasks=sum(s.tasks for s in all_stats),
            threads=all_stats[0].threads,
            started=0.0,
            finished=sum(s.wall for s in all_stats),
            run_seconds=sum(s.run_seconds for s in all_stats),
            run_cpu_seconds=sum(s.run_cpu_seconds for s in all_stats),
            task_seconds=sum(s.task_seconds for s in all_stats),
            gap_seconds=sum(s.gap_seconds for s in all_stats),
            head_seconds=sum(s.head_seconds for s in all_stats),
            tail_seconds=sum(s.tail_seconds for s in all_stats),
            store_seconds=sum(s.store_seconds for s in all_stats),
            submit_seconds=sum(s.submit_seconds for s in all_stats),
        )

        # study status on 100,000 rows
        big = os.path.join(tmp, "big.db")
        store = Store(big, study.load_study(path), rows)
        store.add(
            RunRecord(f"{i:064x}", i, {"payload": 0.1}, "ok", {"max_tracking_error": 1e-4})
            for i in range(rows)
        )
        store.close()
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            study.read_status(big)
            times.append(time.perf_counter() - t0)

    n, w = stats.runs, stats.threads
    mean_run = stats.run_seconds / n
    loop_run = loop_wall / args.n

    def share(seconds: float) -> str:  # a total over the workers, per run and as a share
        return f"{seconds:8.2f} s = {seconds / n * 1e3:7.1f} ms per run = {100 * seconds / n / mean_run:5.2f} %"

    sessions = ", each in its own session" if args.own_sessions else ""
    print(
        f"{args.n} runs of the 2 s paper path, dual stage, SDRE ({os.cpu_count()} cores, "
        f"{args.workers} workers{sessions}); load average before: "
        + " ".join(f"{v:.1f}" for v in load_before)
        + ", after: "
        + " ".join(f"{v:.1f}" for v in os.getloadavg())
    )
    print(
        f"  plain loop, one process : {loop_wall:8.1f} s  ({loop_run * 1e3:.0f} ms per run, CPU {loop_cpu / args.n * 1e3:.0f} ms)"
    )
    print(
        f"  study.run, LocalCluster : {cluster_wall:8.1f} s  (of which the table read back: {table_wall:.2f} s)"
    )
    print(f"  cluster start-up        : {startup:8.1f} s  (once per study; once here)")
    with_startup = loop_wall / (cluster_wall + startup)
    print(
        f"  speed-up                : {loop_wall / cluster_wall:8.2f} x  ({with_startup:.2f} x with the "
        f"start-up; the runs alone, without the table: {loop_wall / execute_wall:.2f} x)"
    )
    print(
        f"  mean run on a worker    : {mean_run * 1e3:8.0f} ms (CPU {stats.run_cpu_seconds / n * 1e3:.0f} ms; loop: {loop_run * 1e3:.0f} ms)"
    )
    print(
        f"  the workers' time, {w} x {stats.wall:.1f} s from the first submit to the last commit ({stats.tasks} tasks):"
    )
    print(f"    inside the runs         {stats.run_seconds:8.2f} s")
    print(f"    in tasks, not in runs   {share(stats.task_overhead_seconds)}")
    print(f"    between tasks (idle)    {share(stats.gap_seconds)}")
    print(f"    before the first task   {share(stats.head_seconds)}  (per study)")
    print(f"    after the last task     {share(stats.tail_seconds)}  (per study: the last runs)")
    accounted = (
        stats.run_seconds
        + stats.task_overhead_seconds
        + stats.gap_seconds
        + stats.head_seconds
        + stats.tail_seconds
    )
    print(f"    sum / (workers x wall)  {accounted / (w * stats.wall):8.4f}")
    print(
        f"  overhead per run (scheduler, transfers, database: in tasks + between tasks): {stats.overhead_per_run * 1e3:.1f} ms = {100 * stats.overhead_per_run / mean_run:.2f} % of a run"
    )
    print(
        f"  driver: SQLite {stats.store_seconds / stats.tasks * 1e3:.2f} ms per commit ({stats.tasks} commits), submitting {stats.submit_seconds / stats.tasks * 1e3:.2f} ms per task"
    )
    other_cpu = cpu_all - stats.run_cpu_seconds
    print(
        f"  CPU of every cluster process: {cpu_all:.1f} s; the runs' {stats.run_cpu_seconds:.1f} s; the rest (driver, scheduler, nannies, workers' threads) {other_cpu:.1f} s = {other_cpu / n * 1e3:.1f} ms per run = {100 * other_cpu / stats.run_cpu_seconds:.2f} % of the runs' CPU"
    )
    # On a busy machine the kernel gives each process a share of a core; the runs' CPU time
    # over their wall time measures it. The speed-up those shares allow, and how much of it
    # the study machinery achieved, do not depend on the load the way the speed-up does.
    loop_share = loop_cpu / loop_wall
    worker_share = stats.run_cpu_seconds / stats.run_seconds
    allowed = w * worker_share / loop_share * (loop_cpu / args.n) / (stats.run_cpu_seconds / n)
    print(
        f"  cores the machine gave  : loop {loop_share:.2f}, each worker {worker_share:.2f} "
        f"(CPU / wall of the runs): a speed-up of {allowed:.2f} x allowed, "
        f"{loop_wall / cluster_wall:.2f} x achieved = {100 * loop_wall / cluster_wall / allowed:.0f} %"
    )
    print(
        f"  speed-up of each round    : {' '.join(f'{x:.2f}' for x in per_round)} "
        f"({args.rounds} rounds of {args.n // args.rounds} runs, alternating which goes first)"
    )
    print(f"  same metrics as the loop: {same}")
    print(
        f"  study status, {rows:,} rows: median {statistics.median(times) * 1e3:.1f} ms, max {max(times) * 1e3:.1f} ms"
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
