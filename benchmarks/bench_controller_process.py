"""Benchmark of the controller process at 1 kHz (not a test): cablerobot-controller against
cablerobot-plant on loopback, with the deadline policy on and off.

    python benchmarks/bench_controller_process.py [--duration 5] [--repeat 2]
           [--scenario tests/cpp/data/scenario_sil.toml] [--bin build/cpp/cpp]
           [--gain-tolerance 1e-4]
    python benchmarks/bench_controller_process.py --quick   # 0.3 s, one repetition:
        # only checks that it runs (scripts/test.sh), not the figures to quote

Each repetition runs the plant (real time, 1 kHz, the scenario's first --duration seconds of
the paper's path) and the controller twice, policy on then off (alternating the order between
repetitions so that both see the same machine load), and prints the controller's own
statistics: the cycle time from the arrival of a state to the reply sent (median, p99, max),
the deadline misses (deadline: half a period), the late gain updates (policy on: cycles that
kept the previous gain), and the plant's view (replies missed, periods overrun). The ratios
off / on of p99 and max are of the same run. With ``--gain-tolerance TOL`` each repetition
also runs both policies with the skip rule (``cablerobot-controller --gain-tolerance``: a gain
update keeps the previous CARE solution when its gain is estimated within TOL), and the last
line compares the worst cycle and the worst gain update with and without it, same run.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import subprocess
from dataclasses import dataclass

ROOT = pathlib.Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Run:
    policy: bool
    tolerance: float
    kept: int
    cycles: int
    misses: int
    late: int
    median_us: float
    p99_us: float
    max_us: float
    gain_p99_us: float
    gain_max_us: float
    plant_missed: int
    plant_overruns: int
    max_error: float


def run_once(
    bin_dir: pathlib.Path, scenario: pathlib.Path, duration: float, policy: bool, tolerance: float
) -> Run:
    args = [str(bin_dir / "cablerobot-controller"), "dual_stage", str(scenario)]
    # Generous timeouts (they measure nothing): on a loaded machine the plant was once silent
    # for more than 5 s, and the controller sent its safe stop (the plant's exit status 3).
    args += ["--listen", "127.0.0.1:0", "--plant-timeout", "30", "--first-state-timeout", "60"]
    args += [] if policy else ["--no-deadline-policy"]
    args += ["--gain-tolerance", str(tolerance)] if tolerance > 0 else []
    controller = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert controller.stdout is not None
    port = re.search(r"listening on 127\.0\.0\.1:(\d+)", controller.stdout.readline())
    assert port is not None, "controller did not start"
    plant = subprocess.run(
        [
            str(bin_dir / "cablerobot-plant"),
            "dual_stage",
            str(scenario),
            "--controller",
            f"127.0.0.1:{port.group(1)}",
            "--duration",
            str(duration),
        ],
        capture_output=True,
        text=True,
        timeout=10 * duration + 60,
    )
    out, err = controller.communicate(timeout=60)
    if plant.returncode != 0:
        raise SystemExit(
            f"bench_controller_process: cablerobot-plant exited with status {plant.returncode}"
            f"\n{plant.stdout}{plant.stderr}controller:\n{out}{err}"
        )

    def number(pattern: str, text: str) -> float:
        match = re.search(pattern, text)
        assert match is not None, (pattern, text)
        return float(match.group(1))

    cycle = re.search(r"cycle\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)", out)
    gain = re.search(r"gain update\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)", out)
    assert cycle is not None and gain is not None, out
    kept = re.search(r"kept the previous CARE solution \(gain tolerance [^)]*\): (\d+)", out)
    return Run(
        policy=policy,
        tolerance=tolerance,
        kept=int(kept.group(1)) if kept else 0,
        cycles=int(cycle.group(1)),
        misses=int(number(r"deadline [\d.]+ us: (\d+) missed", out)),
        late=int(number(r"late \(previous gain kept\) (\d+)", out)),
        median_us=float(cycle.group(2)),
        p99_us=float(cycle.group(3)),
        max_us=float(cycle.group(4)),
        gain_p99_us=float(gain.group(3)),
        gain_max_us=float(gain.group(4)),
        plant_missed=int(number(r"missed (\d+)", plant.stdout)),
        plant_overruns=int(number(r"periods overrun (\d+)", plant.stdout)),
        max_error=number(r"max_position_error ([\d.e+-]+) m", plant.stdout),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument(
        "--scenario",
        type=pathlib.Path,
        default=ROOT / "tests" / "cpp" / "data" / "scenario_sil.toml",
    )
    parser.add_argument("--bin", type=pathlib.Path, default=ROOT / "build" / "cpp" / "cpp")
    parser.add_argument(
        "--gain-tolerance",
        type=float,
        default=0.0,
        help="also run both policies with this gain tolerance (the skip rule)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="seconds: only checks that it runs (scripts/test.sh)"
    )
    args = parser.parse_args()
    if args.quick:
        args.duration, args.repeat = 0.3, 1
    print(
        f"controller process at 1 kHz, {args.duration:g} s of the paper path per run; "
        "times in us (cycle: state in -> torques out)"
    )
    print(
        f"{'policy':>6} {'tol':>7} {'kept':>5} {'cycles':>7} {'median':>8} {'p99':>8} {'max':>8} {'missed':>7} "
        f"{'late':>6} {'gain p99':>9} {'gain max':>9} {'plant missed':>12} {'overruns':>8} "
        f"{'max error [m]':>13}"
    )
    runs = []
    tolerances = (0.0, args.gain_tolerance) if args.gain_tolerance > 0 else (0.0,)
    configs = [(policy, tol) for policy in (True, False) for tol in tolerances]
    for r in range(args.repeat):
        for policy, tol in configs if r % 2 == 0 else configs[::-1]:
            run = run_once(args.bin, args.scenario, args.duration, policy, tol)
            runs.append(run)
            print(
                f"{'on' if policy else 'off':>6} {tol:>7.0e} {run.kept:>5} {run.cycles:>7} {run.median_us:>8.1f} "
                f"{run.p99_us:>8.1f} {run.max_us:>8.1f} {run.misses:>7} {run.late:>6} "
                f"{run.gain_p99_us:>9.1f} {run.gain_max_us:>9.1f} {run.plant_missed:>12} "
                f"{run.plant_overruns:>8} {run.max_error:>13.3e}"
            )
    on = [r for r in runs if r.policy and r.tolerance == 0]
    off = [r for r in runs if not r.policy and r.tolerance == 0]
    p99 = sum(r.p99_us for r in off) / sum(r.p99_us for r in on)
    mx = sum(r.max_us for r in off) / sum(r.max_us for r in on)
    med = sum(r.median_us for r in off) / sum(r.median_us for r in on)
    print(
        f"off / on (same run): median {med:.2f}x, p99 {p99:.2f}x, max {mx:.2f}x; deadline "
        f"misses on {sum(r.misses for r in on)}, off {sum(r.misses for r in off)}"
    )
    if args.gain_tolerance > 0:
        for policy in (True, False):
            same = [r for r in runs if r.policy == policy]
            worst = {
                tol: (
                    max(r.max_us for r in same if r.tolerance == tol),
                    max(r.gain_max_us for r in same if r.tolerance == tol),
                    sum(r.kept for r in same if r.tolerance == tol),
                )
                for tol in tolerances
            }
            (c0, g0, _), (c1, g1, k1) = worst[0.0], worst[args.gain_tolerance]
            print(
                f"policy {'on' if policy else 'off'}, worst over the repetitions (same run): cycle "
                f"{c0:.1f} us without the skip rule, {c1:.1f} us with tolerance "
                f"{args.gain_tolerance:g}; gain update {g0:.1f} / {g1:.1f} us; {k1} updates kept"
            )


if __name__ == "__main__":
    main()
