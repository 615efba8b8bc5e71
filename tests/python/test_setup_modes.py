"""The main job installs what the main job needs (issue 29).

`bash scripts/main.sh` runs `scripts/setup.sh --runtime`: the run-time Debian and Python
packages and the Python package, no test tool and no C++ test build. Both scripts print every
install and build command instead of running it under CABLEROBOT_SETUP_DRY_RUN=1 (listing
every package of the mode, installed or not), so the test reads what main.sh would do on a bare
machine. The lists are read from setup.sh itself (each package is listed once there), and the
full set-up must add every test-only package, so an empty or misparsed list fails too.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

# builds, executables, processes or signals: not in the fast loop (pytest -m 'not system')
pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parents[2]
SETUP = ROOT / "scripts" / "setup.sh"


def _array(name: str) -> list[str]:
    """The words of a bash array NAME=( ... ) in setup.sh, comments dropped."""
    text = SETUP.read_text()
    match = re.search(rf"^{name}=\((.*?)^\)", text, re.S | re.M)
    assert match, f"{name} not found in scripts/setup.sh"
    words: list[str] = []
    for line in match.group(1).splitlines():
        words += line.split("#", 1)[0].replace('"', "").split()
    return words


def _dry_run(*command: str) -> str:
    env = dict(os.environ, CABLEROBOT_SETUP_DRY_RUN="1")
    done = subprocess.run(
        ["bash", *command], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def _commands(output: str) -> list[str]:
    return [line[2:] for line in output.splitlines() if line.startswith("+ ")]


def _installed(commands: list[str]) -> tuple[set[str], set[str]]:
    """Debian and pip packages named by the install commands."""
    debian: set[str] = set()
    pip: set[str] = set()
    for command in commands:
        words = command.split()
        if "apt-get" in words and "install" in words:
            debian |= {w for w in words[words.index("install") + 1 :] if not w.startswith("-")}
        if words[1:4] == ["-m", "pip", "install"]:
            pip |= {w for w in words[4:] if not w.startswith("-") and w not in (".", "pip")}
    return debian, pip


TEST_DEBIAN = set(_array("TEST_DEBIAN_PACKAGES"))
TEST_PIP = set(_array("TEST_PIP_PACKAGES")) | set(_array("LINT_PIP_PACKAGES"))


def test_the_lists_name_the_test_tools():
    for tool in ("libgtest-dev", "clang-14", "libclang-rt-14-dev", "chromium", "ffmpeg"):
        assert tool in TEST_DEBIAN
    assert "clang-format" in TEST_DEBIAN
    assert {"pytest>=7", "ruff==0.17.7"} <= TEST_PIP
    assert not TEST_DEBIAN & set(_array("RUNTIME_DEBIAN_PACKAGES"))
    assert not TEST_PIP & set(_array("RUNTIME_PIP_PACKAGES"))


def test_main_installs_no_test_tool_and_builds_no_cpp_test():
    commands = _commands(_dry_run("scripts/main.sh"))
    debian, pip = _installed(commands)
    assert set(_array("RUNTIME_DEBIAN_PACKAGES")) == debian
    assert set(_array("RUNTIME_PIP_PACKAGES")) <= pip
    assert not debian & TEST_DEBIAN
    assert not pip & TEST_PIP
    assert not any(c.split()[0] == "cmake" for c in commands), commands  # no build/cpp
    assert not any("BUILD_TESTS=ON" in c or "build/cpp" in c for c in commands)
    assert not any("arm64" in c or "sanitize" in c for c in commands)
    # the package itself, then the DLCC
    assert any(c.endswith("--no-deps -Ccmake.define.CABLEROBOT_NATIVE_ARCH=ON .") for c in commands)
    assert commands[-1].startswith(".venv/bin/cablerobot dlcc --robot dual_stage")


def test_full_setup_adds_the_test_tools_and_the_cpp_test_build():
    commands = _commands(_dry_run("scripts/setup.sh"))
    debian, pip = _installed(commands)
    assert TEST_DEBIAN <= debian
    assert TEST_PIP <= pip
    assert any(c.startswith("cmake -S . -B build/cpp") and "BUILD_TESTS=ON" in c for c in commands)


def test_the_package_build_compiles_no_cpp_test():
    """The pip build (what main.sh compiles) has the C++ tests off: its CMake cache says so
    and its build file has no GoogleTest executable."""
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'^CABLEROBOT_BUILD_TESTS = "OFF"', pyproject, re.M)
    caches = sorted(ROOT.glob("build/cp3*/CMakeCache.txt"))
    if not caches:
        pytest.skip("no pip build tree in build/ (the package was installed from elsewhere)")
    for cache in caches:
        assert "CABLEROBOT_BUILD_TESTS:BOOL=OFF" in cache.read_text(), cache
        ninja = cache.parent / "build.ninja"
        if ninja.exists():
            text = ninja.read_text()
            assert "libgtest" not in text and "gtest_main" not in text, ninja


def test_setup_rejects_an_unknown_mode():
    done = subprocess.run(
        ["bash", "scripts/setup.sh", "--runtim"], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 2
    assert "unknown argument '--runtim'" in done.stderr
