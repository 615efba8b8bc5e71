"""The quick mode of every benchmark, run by scripts/test.sh (stage "benchmarks (quick)"):
each script of benchmarks/ (the Python ones, portable.sh, and the C++ ones that CMake builds
in build/cpp/cpp) runs with ``--quick`` (small sizes, seconds) in a subprocess; it must exit
with status 0 and print its table. So an API change that breaks a benchmark breaks the build,
not README's tables months later. The numbers a quick run prints are not checked (no test
asserts on elapsed time) and are not the ones to quote: the full modes are unchanged.

    .venv/bin/python -m pytest benchmarks/test_quick.py -q

It lives here, not in tests/python, so that pytest's default run does not repeat it.
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys
from dataclasses import dataclass
from typing import Tuple

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
BIN = ROOT / "build" / "cpp" / "cpp"  # scripts/setup.sh's build (CABLEROBOT_BUILD_BENCHMARKS=ON)


@dataclass(frozen=True)
class Case:
    script: str  # path under benchmarks/
    args: Tuple[str, ...]  # after --quick
    table: str  # a regular expression the output must match (a line of its table)


CASES = (
    Case(
        "bench_simulation.py",
        (),
        r"\| 2 s paper path, SDRE, 1 kHz gain \(CPU time\) \| [\d.]+ s \| ~\d+ s .*\| \d+ x \|",
    ),
    Case("bench_simulation.py", ("--controllers",), r"\| B following C \|( [\d.]+ mm \|){4}"),
    Case("bench_simulation.py", ("--write-pairs", "{tmp}/pairs.npz"), r"wrote 5 \(A, B\) pairs"),
    Case("bench_care.py", (), r"cablerobot warm step\s+[\d.]+\s+[\d.]+\s+[\d.e+-]+"),
    Case("bench_capacity.py", (), r"closed-loop DLCC\s+[\d.]+ kg \(\d+ runs"),
    Case("bench_dlcc.py", (), r"ratio search / one run\s+[\d.]+"),
    Case("bench_controller_process.py", (), r"off / on \(same run\): median [\d.]+x, p99"),
    Case(
        "bench_controller_process.py",
        ("--gain-tolerance", "1e-4"),
        r"policy on, worst over the repetitions \(same run\): cycle [\d.]+ us",
    ),
    Case("bench_study.py", (), r"same metrics as the loop: True"),
    Case("bench_tune.py", (), r"ratio tuning / one evaluation\s+[\d.]+"),
    Case("bench_retime.py", (), r"\n\s+100\s+[\d.]+\s+[\d.]+\s+[\d.]+\s+[\d.]+\s+[\d.]+"),
    Case("bench_gym.py", (), r"async vector env \(total\)\s+\d+\s+[\d.]+\n"),
    Case("bench_elastic.py", (), r"\| elastic 30 kN, encoders \+ compensation \| [\d.]+ s \|"),
    Case("portable.sh", (), r"== repetition 1, portable build, bench_dynamics\n.*\nevaluate"),
    Case("bench_portable.py", (), r"portable / native \(same run\): median [\d.]+, per repetition"),
    Case("bench_paper_controllers.py", (), r"\| wall time \| [\d.]+ s \| [\d.]+ s \| [\d.]+x \|"),
    Case("cpp/bench_care.cpp", (), r"warm step median [\d.]+ us"),
    Case("cpp/bench_controller_gain_update.cpp", (), r"warm CARE \(CareSolver::solve\)\s+[\d.]+"),
    Case("cpp/bench_controller_paper_path.cpp", (), r"gain update: n \d+ median [\d.]+ us"),
    Case("cpp/bench_dynamics.cpp", (), r"evaluate \+ forward_dynamics \(workspace\)\s+median"),
    Case("cpp/bench_integral_gain_update.cpp", (), r"SDRE \+ integral \+ estimator\s+[\d.]+"),
    Case("cpp/bench_lyapunov.cpp", (), r"n = 48 .*median\s+[\d.]+ us per call"),
    Case("cpp/bench_pulley.cpp", (), r"swivelling pulley \(all, derivatives\)\s+[\d.]+ ns"),
    Case("cpp/bench_pulley.cpp", (), r"pulleys on all 12 cables\s+[\d.]+ us  \([\d.]+ x point"),
    Case("cpp/bench_pulley.cpp", (), r"pulleys on C \(7-12\), winches\s+[\d.]+ us  \([\d.]+ x"),
    Case("cpp/bench_schur.cpp", (), r"\n\s+48\s+[\d.]+ \(1\.0\)"),
    Case("cpp/bench_state_validation.cpp", (), r"\n\s+1\s+[\d.]+\s+[\d.]+\s+[\d.]+\s+[\d.]+"),
    Case("cpp/bench_toolkit.cpp", (), r"capacity map\s+\d+ poses/s"),
)


def test_every_benchmark_has_a_quick_case() -> None:
    scripts = {p.relative_to(BENCH).as_posix() for p in BENCH.glob("bench_*.py")}
    scripts |= {p.relative_to(BENCH).as_posix() for p in BENCH.glob("*.sh")}
    scripts |= {p.relative_to(BENCH).as_posix() for p in (BENCH / "cpp").glob("bench_*.cpp")}
    assert scripts == {c.script for c in CASES}


def command(case: Case, tmp: pathlib.Path) -> list[str]:
    args = ["--quick", *(a.format(tmp=tmp) for a in case.args)]
    if case.script.endswith(".py"):
        return [sys.executable, str(BENCH / case.script), *args]
    if case.script.endswith(".sh"):
        return ["bash", str(BENCH / case.script), *args]
    binary = BIN / pathlib.Path(case.script).stem
    if not binary.is_file():
        pytest.fail(f"{binary} is missing: build it (bash scripts/setup.sh builds build/cpp)")
    return [str(binary), *args]


@pytest.mark.parametrize("case", CASES, ids=[" ".join((c.script, *c.args[:1])) for c in CASES])
def test_quick_mode_runs_and_prints_its_table(case: Case, tmp_path: pathlib.Path) -> None:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env["PATH"] = f"{pathlib.Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    proc = subprocess.run(
        command(case, tmp_path),
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    tail = f"\n--- stdout\n{proc.stdout[-3000:]}\n--- stderr\n{proc.stderr[-3000:]}"
    assert proc.returncode == 0, f"exit status {proc.returncode}{tail}"
    assert re.search(case.table, proc.stdout), f"no line matching {case.table!r}{tail}"
