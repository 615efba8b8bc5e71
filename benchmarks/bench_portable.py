"""Benchmark of the build users get (not a test): the 20 s paper-path run with the portable
Python package (``pip install .``) against the local, native one, in the same run.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_portable.py --portable DIR [--native DIR]
           [--repeat 7] [--duration 20]
    python benchmarks/bench_portable.py --quick          # a 2 s path, 2 runs (scripts/test.sh)

Each build is a directory holding an installed ``cablerobot`` (with its ``_core`` extension),
e.g. the portable one built into its own folder and build tree, one job:

    CMAKE_BUILD_PARALLEL_LEVEL=1 .venv/bin/python -m pip install -q --no-build-isolation \\
        --no-deps --target build/portable-site -Cbuild-dir=build/portable-wheel .

``--native`` defaults to the package this interpreter imports (scripts/setup.sh's local build,
``CABLEROBOT_NATIVE_ARCH=ON``), ``--portable`` to ``build/portable-site`` when it exists. The
benchmark builds nothing. Without a second build (CI's quick mode, a fresh clone) it says so
and times the local build against itself, so the script still runs end to end; the ratio it
prints then is the noise of the method, not a result.

Method: one worker process per build (``PYTHONPATH=DIR``, BLAS pinned to one thread), both
started once and asked in turn for one run each, ``--repeat`` times, so the two builds see
the same machine load; a warm-up run each first. Printed: each build's extension file, the CPU time of the run (median, min and worst of the repetitions),
the ratio portable / native of the medians and the worst ratio of one repetition's pair, and
how far the two builds' answers are apart (worst tracking error, final state): not bit for bit
(FMA contracts products differently), far inside the tests' tolerances.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

WORKER = r"""
import json, os, sys, time
import numpy as np
import cablerobot
from cablerobot import _core
try:
    from threadpoolctl import threadpool_limits
    threadpool_limits(1)
except ImportError:
    pass
duration = float(sys.argv[1])
robot = cablerobot.load_robot("dual_stage")
path = cablerobot.paper_path(duration=duration)
print(json.dumps({"core": _core.__file__}), flush=True)
for line in sys.stdin:
    cpu0, wall0 = time.process_time(), time.perf_counter()
    r = cablerobot.simulate(robot, path, "sdre", payload=0.5)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    error = float(np.max(np.asarray(r.position_error)))
    final = [float(v) for v in np.asarray(r.X)[-1]]
    print(json.dumps({"cpu": cpu, "wall": wall, "error": error, "final": final}), flush=True)
"""


class Worker:
    def __init__(self, label: str, site: pathlib.Path | None, duration: float) -> None:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        if site is not None:
            env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(
                os.pathsep
            )
        self.label = label
        self.process = subprocess.Popen(
            [sys.executable, "-c", WORKER, str(duration)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.info = self._read()

    def _read(self) -> dict:
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        if not line:
            raise SystemExit(f"bench_portable: the {self.label} worker stopped (see above)")
        return json.loads(line)

    def run(self) -> dict:
        assert self.process.stdin is not None
        self.process.stdin.write("run\n")
        self.process.stdin.flush()
        return self._read()

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait(timeout=60)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--portable", type=pathlib.Path, help="folder of the portable package")
    parser.add_argument("--native", type=pathlib.Path, help="folder of the native package")
    parser.add_argument("--repeat", type=int, default=7, help="runs of each build (alternating)")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds of the paper path")
    parser.add_argument("--quick", action="store_true", help="a 2 s path, 2 runs: runs only")
    args = parser.parse_args(argv)
    if args.quick:
        args.duration, args.repeat = 2.0, 2
    portable = args.portable
    if portable is None and (ROOT / "build" / "portable-site" / "cablerobot").is_dir():
        portable = ROOT / "build" / "portable-site"
    for site in (portable, args.native):
        if site is not None and not (site / "cablerobot").is_dir():
            parser.error(f"{site}: no installed cablerobot package in that folder")
    if portable is None:
        print(
            "bench_portable: no portable build given (--portable DIR; build/portable-site does "
            "not exist): timing the local build against itself, the ratio is the method's noise"
        )
    native_worker = Worker("native", args.native, args.duration)
    portable_worker = Worker("portable", portable, args.duration)
    workers = (native_worker, portable_worker)
    print(
        f"bench_portable: dual_stage, paper path {args.duration:g} s, SDRE, payload 0.5 kg, "
        f"default settings; {args.repeat} runs of each build alternating, CPU time"
        + (" (--quick: not the figures to quote)" if args.quick else "")
    )
    for w in workers:
        print(f"  {w.label:8s} {w.info['core']}")
    for w in workers:
        w.run()  # warm-up: first-touch of the module's pages, caches
    runs: dict[str, list[dict]] = {"native": [], "portable": []}
    for i in range(args.repeat):
        order = workers if i % 2 == 0 else workers[::-1]
        for w in order:
            runs[w.label].append(w.run())
    for w in workers:
        w.close()

    def cpu(label: str) -> list[float]:
        return [r["cpu"] for r in runs[label]]

    print("\n| CPU time of the run [s] | median | min | worst |")
    print("|---|---:|---:|---:|")
    for label in ("native", "portable"):
        c = cpu(label)
        print(f"| {label} | {statistics.median(c):.3f} | {min(c):.3f} | {max(c):.3f} |")
    ratio = statistics.median(cpu("portable")) / statistics.median(cpu("native"))
    pairs = [p / n for p, n in zip(cpu("portable"), cpu("native"), strict=True)]
    print(
        f"\nportable / native (same run): median {ratio:.3f}, per repetition "
        f"{min(pairs):.3f} .. {max(pairs):.3f} (target <= 1.10)"
    )
    n, p = runs["native"][0], runs["portable"][0]
    final_diff = max(abs(a - b) for a, b in zip(n["final"], p["final"], strict=True))
    print(
        f"answers: worst tracking error {n['error']:.9e} m native, {p['error']:.9e} m portable "
        f"(relative difference {abs(n['error'] - p['error']) / n['error']:.1e}); final states "
        f"within {final_diff:.1e}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
