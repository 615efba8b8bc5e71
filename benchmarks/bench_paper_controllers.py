"""Benchmark of the controller comparison (not a test): ``cablerobot paper --only controllers``
with the default first-order gain hold against the zero-order hold (the scheme before issue
30, kept as an option), in one run.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_paper_controllers.py [--jobs 2]
    python benchmarks/bench_paper_controllers.py --quick   # the SDRE, one motor model, one
        # fraction, 0.2 kg tolerance: only checks that it runs (scripts/test.sh)

Each scheme runs the whole study (``cablerobot.paper.studies.study_controllers``: the DLCC with the
payload known and unknown and the worst error carrying it unknown, per controller and motor
model, about 100 closed-loop runs) on a pool of ``--jobs`` threads, as ``cablerobot paper
--jobs`` does; first-order first, then zero-order. Printed: each scheme's wall time and the
process's CPU time, their ratios, and every number of the study's table for both schemes with
the largest difference (DLCCs in kg, errors in mm). The controllers with internal state
(integral action, payload estimate) run the zero-order hold under either setting
(docs/simulation.md, "Gain hold"), so their rows cost the same in both.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from cablerobot import RunOptions  # noqa: E402
from cablerobot.paper.controller_comparison import ControllerStudySettings  # noqa: E402
from cablerobot.paper.studies import PaperSettings, study_controllers  # noqa: E402

NUMBERS = ("dlcc_known_kg", "dlcc_unknown_kg", "max_error_100pct_m", "max_clipping_Nm")


def table(result: object) -> dict[tuple[str, str], dict[str, str]]:
    """The study's CSV table by (controller, motors)."""
    rows = csv.DictReader(io.StringIO(result.files["controllers.csv"]))  # type: ignore[attr-defined]
    return {(r["controller"], r["motors"]): r for r in rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=2, help="concurrent runs (threads)")
    parser.add_argument("--quick", action="store_true", help="a small study: runs only")
    args = parser.parse_args(argv)
    controllers = None
    tolerance = 0.01
    if args.quick:
        controllers = ControllerStudySettings(
            variants=("sdre",), motors=(ControllerStudySettings().motors[0],), fractions=(1.0,)
        )
        tolerance = 0.2
    print(
        f"bench_paper_controllers: the controller comparison, {args.jobs} threads, DLCC "
        f"tolerance {tolerance} kg" + (" (--quick: not the figures to quote)" if args.quick else "")
    )
    results = {}
    for hold in ("first_order", "zero_order"):
        settings = PaperSettings(
            tolerance=tolerance,
            simulation=RunOptions(gain_hold=hold),
            controllers=controllers,
        )
        wall0, cpu0 = time.perf_counter(), time.process_time()
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            result = study_controllers(settings, executor=pool)
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        results[hold] = (wall, cpu, table(result))
        print(f"  {hold:12s} wall {wall:7.1f} s, CPU {cpu:7.1f} s")
    (w1, c1, n1), (w0, c0, n0) = results["first_order"], results["zero_order"]
    print(
        "\n| controller comparison | first-order hold (default) | zero-order hold (before) | ratio |"
    )
    print("|---|---:|---:|---:|")
    print(f"| wall time | {w1:.1f} s | {w0:.1f} s | {w0 / w1:.2f}x |")
    print(f"| CPU time (all threads) | {c1:.1f} s | {c0:.1f} s | {c0 / c1:.2f}x |")
    print(
        "\n| controller, motors | DLCC known [kg] | binding | DLCC unknown [kg] | max error at 100 % "
        "unknown [mm] | (first-order / zero-order) |"
    )
    print("|---|---|---|---|---|---|")
    worst = (0.0, "")
    for key in sorted(set(n1) & set(n0)):
        a, b = n1[key], n0[key]
        cells = [f"{float(a[c]):.4g} / {float(b[c]):.4g}" for c in NUMBERS[:2]]
        error = f"{1e3 * float(a[NUMBERS[2]]):.3f} / {1e3 * float(b[NUMBERS[2]]):.3f}"
        same = "same" if a["binding_known"] == b["binding_known"] else "DIFFERENT"
        print(f"| {key[0]}, {key[1]} | {cells[0]} | {same} | {cells[1]} | {error} | |")
        for c in NUMBERS:
            x, y = float(a[c]), float(b[c])
            d = abs(x - y) / max(abs(y), 1e-12)
            if d > worst[0]:
                worst = (d, f"{key[0]}, {key[1]}, {c}: {x:.6g} / {y:.6g}")
    print(f"largest relative difference: {worst[0]:.1e} ({worst[1] or 'none'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
