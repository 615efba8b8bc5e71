"""Ctrl-C on the command line (issue 9, item 3): a real subprocess, a real SIGINT while it
works; it exits with 130 and one line, no traceback. Before, the C++ run never checked for
signals and `simulate --gain-rate 1e6` kept running; `paper --jobs 2` finished every queued
job first.

The signal is sent once the process has used some CPU time (past its imports, inside the
work), and the only bound on time is a liveness one: the process must have exited within
5 s of the signal (it exits within milliseconds; the measured delay is printed, not asserted).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

# builds, executables, processes or signals: not in the fast loop (pytest -m 'not system')
pytestmark = pytest.mark.system

EXE = os.path.join(os.path.dirname(sys.executable), "cablerobot")
TICKS = os.sysconf("SC_CLK_TCK")


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime, every thread


def _interrupt(args, busy_cpu_seconds: float):
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    proc = subprocess.Popen(
        [EXE, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        # Wait (up to 5 min on a loaded machine) until it has worked a while.
        for _ in range(3000):
            if proc.poll() is not None:
                pytest.fail(f"{args} ended before the signal: {proc.communicate()}")
            if _cpu_seconds(proc.pid) >= busy_cpu_seconds:
                break
            time.sleep(0.1)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=5)  # liveness: gone within 5 s
        delay = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    print(f"\n{' '.join(args[:1])}: exited {delay * 1e3:.0f} ms after SIGINT")
    return proc.returncode, out, err


def _check(args, code, err):
    assert code == 130, (args, code, err)
    assert "Traceback" not in err, err
    assert err.count("\n") == 1, err
    assert err.startswith(f"cablerobot {args[0]}: interrupted"), err


def test_ctrl_c_stops_simulate():
    args = ["simulate", "--robot", "dual_stage", "--gain-rate", "1e6", "--gain-hold", "zero_order"]
    code, _, err = _interrupt(args, 2.0)
    _check(args, code, err)


def test_ctrl_c_stops_dlcc():
    # Gains re-solved at 20 kHz, held (zero order: CVODE stops at every update) and every run
    # to its end: a search that lasts long enough
    # to be interrupted inside a run, however fast its first guess makes it.
    args = ["dlcc", "--robot", "dual_stage", "--quiet", "--gain-rate", "2e4", "--full-runs"]
    args += ["--gain-hold", "zero_order"]
    code, _, err = _interrupt(args, 3.0)
    _check(args, code, err)


def test_ctrl_c_stops_paper_with_two_jobs(tmp_path):
    args = ["paper", "--out", str(tmp_path / "results"), "--jobs", "2", "--quiet"]
    code, _, err = _interrupt(args, 4.0)
    _check(args, code, err)
    # Nothing half-written: no figure or table of an unfinished study, no temporary file.
    left = (
        sorted(p.name for p in (tmp_path / "results").iterdir())
        if (tmp_path / "results").exists()
        else []
    )
    assert all(name == "interrupted.json" for name in left), left
