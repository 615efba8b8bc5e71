"""The standalone executable and the Python call give the same samples for the same scenario.

The executable is found through the environment variable CABLEROBOT_RUN or at
build/cpp/cpp/cablerobot-run (the plain-CMake build of scripts/setup.sh); without it the
test is skipped.
"""

from __future__ import annotations

import os
import pathlib
import subprocess

import cablerobot
import numpy as np
import pytest

# builds, executables, processes or signals: not in the fast loop (pytest -m 'not system')
pytestmark = pytest.mark.system

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "cpp" / "data"


def _executable():
    candidate = os.environ.get("CABLEROBOT_RUN") or str(
        ROOT / "build" / "cpp" / "cpp" / "cablerobot-run"
    )
    return candidate if os.path.isfile(candidate) and os.access(candidate, os.X_OK) else None


requires_executable = pytest.mark.skipif(
    _executable() is None, reason="cablerobot-run not built (set CABLEROBOT_RUN)"
)


@requires_executable
def test_executable_and_python_give_the_same_samples(tmp_path):
    out = tmp_path / "samples.csv"
    completed = subprocess.run(
        [_executable(), "dual_stage", str(DATA / "scenario_short.toml"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr
    assert "per gain update" in completed.stdout

    # tests/cpp/data/scenario_short.toml, written as a Python call.
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path(
        rotation=True, middle="follow", middle_offset=(0.0, 0.0, -0.2), middle_scale=0.5
    )
    result = cablerobot.simulate(
        robot,
        path,
        cablerobot.SDRE(Q=100.0, R=0.1),
        payload=0.5,
        model_payload=0.25,
        duration=0.05,
        timing="continuous",
        gain_rate=1000.0,
        output_dt=0.002,
        rtol=1e-8,
        atol=1e-10,
    )
    with open(out) as f:
        header = f.readline().strip().split(",")
    assert header == list(result.columns)
    samples = np.loadtxt(out, delimiter=",", skiprows=1)
    table = result.table()
    assert samples.shape == table.shape == (26, len(result.columns))
    np.testing.assert_allclose(samples, table, rtol=1e-12, atol=1e-15)

    # The same writer format: Python's save_csv gives the executable's file.
    result.save_csv(tmp_path / "python.csv")
    python_samples = np.loadtxt(tmp_path / "python.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(python_samples, samples, rtol=1e-12, atol=1e-15)


@requires_executable
def test_executable_reports_bad_input_in_one_line():
    completed = subprocess.run(
        [_executable(), "dual_stage", str(DATA / "nonexistent.toml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert completed.returncode == 2
    assert completed.stderr.count("\n") == 1
    assert "cannot read the scenario file (no such file)" in completed.stderr
