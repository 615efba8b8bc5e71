"""What the build promises: one version, the control layer's own error, the executables in
the wheel."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import cablerobot
import pytest

# builds, executables, processes or signals: not in the fast loop (pytest -m 'not system')
pytestmark = pytest.mark.system

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_version_comes_from_pyproject() -> None:
    text = (ROOT / "pyproject.toml").read_text()
    match = re.search(r'^version\s*=\s*"([^"]+)"', text, re.MULTILINE)
    assert match is not None
    assert cablerobot.__version__ == match.group(1)


def test_control_error_is_a_simulation_error() -> None:
    assert issubclass(cablerobot.ControlError, cablerobot.SimulationError)
    assert issubclass(cablerobot.SimulationError, RuntimeError)


def test_the_package_installs_the_executables() -> None:
    # pip installs the wheel's scripts next to the interpreter of the environment.
    bin_dir = pathlib.Path(sys.executable).parent
    for name in ("cablerobot-run", "cablerobot-controller", "cablerobot-plant"):
        exe = bin_dir / name
        assert exe.is_file(), f"{exe} not installed by the wheel"
        done = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=30)
        assert done.returncode == 0 and f"usage: {name}" in done.stdout, done
