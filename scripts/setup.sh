#!/usr/bin/env bash
# Installs what cablerobot needs on Debian 12, then builds it. Safe to run again: each step
# checks what is already there.
#
#   bash scripts/setup.sh --runtime   # what scripts/main.sh needs: the run-time Debian packages,
#                                     # .venv with the run-time Python dependencies, the package
#   bash scripts/setup.sh             # what scripts/test.sh needs: the above, plus the test
#                                     # tools (GoogleTest, clang-14 + sanitizer runtime, Chromium,
#                                     # ffmpeg, clang-format; pytest, ruff, mypy, Sphinx, ...)
#                                     # and the plain-CMake build of the C++ library, its tests
#                                     # and executables in build/cpp
#
# CABLEROBOT_SETUP_DRY_RUN=1 prints every install and build command instead of running it (and
# lists every package of the mode, installed or not); tests/python/test_setup_modes.py reads it.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=full
case "${1:-}" in
  --runtime) mode=runtime ;;
  "") ;;
  *) echo "setup.sh: unknown argument '$1' (expected --runtime or nothing)" >&2; exit 2 ;;
esac
DRY=${CABLEROBOT_SETUP_DRY_RUN:-0}
run() {  # runs a command, or prints it in a dry run
  if [ "$DRY" = 1 ]; then printf '+ %s\n' "$*"; else "$@"; fi
}

# Each package is listed once: the run-time set, and what the tests add to it.
RUNTIME_DEBIAN_PACKAGES=(
  g++ make pkg-config
  ccache               # compiler cache: rebuilds of unchanged sources (CMakeLists.txt)
  libeigen3-dev        # linear algebra (header-only)
  libsundials-dev      # CVODE, the stiff ODE integrator
  liblapack-dev libopenblas-dev  # ordered real Schur form and Sylvester solver of the CARE
  libtomlplusplus-dev  # robot and scenario files
  python3 python3-venv python3-dev
)
TEST_DEBIAN_PACKAGES=(
  libgtest-dev         # C++ tests
  clang-14 libclang-rt-14-dev libomp-14-dev  # scripts/sanitize.sh: ASan/UBSan, libFuzzer (OpenMP: SUNDIALS's CMake config asks for it)
  ffmpeg               # MP4 animations (cablerobot animate; tested)
  chromium             # headless browser: the interactive pages and the docs site are opened in tests
  clang-format         # C++ style check of scripts/lint.sh
)
RUNTIME_PIP_PACKAGES=(
  "scikit-build-core>=0.10" "pybind11>=2.10" cmake ninja  # the build of the extension module
  "numpy>=1.23" "matplotlib>=3.6" "tqdm>=4.60" "plotly>=5.18" "scipy>=1.9"
  "cma>=3.3" "tomli-w>=1.0" "dask[distributed]>=2023.1" "SALib>=1.4.7" "pandas>=1.5"
)
TEST_PIP_PACKAGES=(
  "pytest>=7" "threadpoolctl>=3" "mpmath>=1.2"
  # scripts/docs.sh: the documentation site (build/docs)
  "sphinx>=7" "myst-parser>=2" "sphinx-gallery>=0.15" "pydata-sphinx-theme>=0.15"
  "toppra>=0.6"  # test-only reference of the time-optimal retiming (tests/python/test_retime.py)
  "gymnasium>=1.0"  # the optional extra gym: cablerobot.gym and its tests (docs/gym.md)
)
# scripts/lint.sh: pinned, so that a new release cannot fail CI on code that did not change.
LINT_PIP_PACKAGES=(
  "ruff==0.17.7" "mypy==2.4.1"
  "pandas-stubs==3.1.2.261202" "scipy-stubs==1.17.1.5" "types-tqdm==4.70.0.20261204"
)

debian=("${RUNTIME_DEBIAN_PACKAGES[@]}")
[ "$mode" = full ] && debian+=("${TEST_DEBIAN_PACKAGES[@]}")
missing=()
for pkg in "${debian[@]}"; do
  if [ "$DRY" = 1 ] || ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  run $SUDO apt-get update -qq
  run env DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The arm64 cross toolchain, qemu and arm64 libraries (scripts/arm64.sh): in CI, or on request.
if [ "$mode" = full ] && { [ "${CI:-}" = true ] || [ "${CABLEROBOT_ARM64:-0}" = 1 ]; }; then
  run bash scripts/arm64.sh setup
fi

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ] || [ "$DRY" = 1 ]; then
  echo "setup: creating .venv"
  run "$PYTHON" -m venv .venv
fi
VENV_PY=.venv/bin/python
# One stamp per set: a run-time set-up followed by a full one installs only what is missing.
install_pip_set() {  # name, packages...
  local name=$1 stamp=.venv/.deps-$1-stamp; shift
  if [ "$DRY" = 1 ] || [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ scripts/setup.sh -nt "$stamp" ]; then
    echo "setup: installing Python packages ($name)"
    run "$VENV_PY" -m pip install -q "$@"
    run touch "$stamp"
  fi
}
if [ "$DRY" = 1 ] || [ ! -f .venv/.deps-runtime-stamp ]; then
  run "$VENV_PY" -m pip install -q --upgrade pip
fi
install_pip_set runtime "${RUNTIME_PIP_PACKAGES[@]}"
if [ "$mode" = full ]; then
  install_pip_set test "${TEST_PIP_PACKAGES[@]}"
  install_pip_set lint "${LINT_PIP_PACKAGES[@]}"
fi

# The Python package (and its extension module, the library and the three executables; no C++
# test: pyproject.toml sets CABLEROBOT_BUILD_TESTS=OFF); the build directory persists in build/,
# so a second run only rebuilds what changed. Local builds are compiled for this CPU
# (-march=native); a wheel to distribute is built without it (docs/dependencies.md).
echo "setup: building and installing the Python package"
run "$VENV_PY" -m pip install -q --no-build-isolation --no-deps -Ccmake.define.CABLEROBOT_NATIVE_ARCH=ON .

[ "$mode" = runtime ] && exit 0

# The C++ library, its tests and executables with plain CMake (no Python involved).
export PATH="$PWD/.venv/bin:$PATH"
echo "setup: building the C++ library, tests and executables (build/cpp)"
# The compilers by the names the extension build above uses (scikit-build-core takes gcc and g++
# from Python's configuration; plain CMake would take cc and c++, the same programs): the
# compiler cache's key includes the compiler's name, so with other names not one object of the
# library compiled for the extension would be a hit here (nor in scripts/mutation.py's tree).
run cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release -DCABLEROBOT_BUILD_TESTS=ON \
  -DCABLEROBOT_NATIVE_ARCH=ON -DCMAKE_C_COMPILER=gcc -DCMAKE_CXX_COMPILER=g++
run cmake --build build/cpp -j "${CMAKE_BUILD_PARALLEL_LEVEL:-2}"
