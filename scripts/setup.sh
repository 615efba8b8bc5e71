#!/usr/bin/env bash
# Installs everything cablerobot needs on Debian 12, then builds it. Safe to run again:
# each step checks what is already there.
#   - Debian packages: compiler, Eigen, SUNDIALS, LAPACK/OpenBLAS, toml++, GoogleTest, Python venv
#   - a virtual environment in .venv with the Python dependencies and the package itself
#   - the plain-CMake build of the C++ library, tests and executables in build/cpp
set -euo pipefail
cd "$(dirname "$0")/.."

DEBIAN_PACKAGES=(
  g++ make pkg-config
  ccache               # compiler cache: rebuilds of unchanged sources (CMakeLists.txt)
  libeigen3-dev        # linear algebra (header-only)
  libsundials-dev      # CVODE, the stiff ODE integrator
  liblapack-dev libopenblas-dev  # ordered real Schur form and Sylvester solver of the CARE
  libtomlplusplus-dev  # robot and scenario files
  libgtest-dev         # C++ tests
  clang-14 libclang-rt-14-dev libomp-14-dev  # scripts/sanitize.sh: ASan/UBSan, libFuzzer (OpenMP: SUNDIALS's CMake config asks for it)
  python3 python3-venv python3-dev
  ffmpeg               # MP4 animations (cablerobot animate)
  chromium             # headless browser: the interactive pages are opened in a test
  clang-format         # C++ style check of scripts/lint.sh
)

missing=()
for pkg in "${DEBIAN_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The arm64 cross toolchain, qemu and arm64 libraries (scripts/arm64.sh): in CI, or on request.
if [ "${CI:-}" = true ] || [ "${CABLEROBOT_ARM64:-0}" = 1 ]; then
  bash scripts/arm64.sh setup
fi

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PYTHON" -m venv .venv
fi
VENV_PY=.venv/bin/python
stamp=.venv/.deps-stamp
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ scripts/setup.sh -nt "$stamp" ]; then
  echo "setup: installing Python dependencies"
  "$VENV_PY" -m pip install -q --upgrade pip
  "$VENV_PY" -m pip install -q "scikit-build-core>=0.10" "pybind11>=2.10" cmake ninja \
    "numpy>=1.23" "matplotlib>=3.6" "tqdm>=4.60" "plotly>=5.18" "pytest>=7" "scipy>=1.9" "threadpoolctl>=3" "mpmath>=1.2" \
    "cma>=3.3" "tomli-w>=1.0" "dask[distributed]>=2023.1" "SALib>=1.4.7" "pandas>=1.5"
  # Test-only reference of the time-optimal retiming (tests/python/test_retime.py skips
  # its comparison, saying so, when the package cannot be installed).
  "$VENV_PY" -m pip install -q "toppra>=0.6" || echo "setup: toppra (test-only reference) not installed"
  # scripts/lint.sh: pinned, so that a new release cannot fail CI on code that did not change.
  "$VENV_PY" -m pip install -q "ruff==0.17.7" "mypy==2.4.1" \
    "pandas-stubs==3.1.2.261202" "scipy-stubs==1.17.1.5" "types-tqdm==4.70.0.20261204"
  touch "$stamp"
fi

# The Python package (and its extension module); the build directory persists in build/,
# so a second run only rebuilds what changed.
echo "setup: building and installing the Python package"
# Local builds are compiled for this CPU (-march=native); a wheel to distribute is built
# without it (README, "Portable builds").
"$VENV_PY" -m pip install -q --no-build-isolation --no-deps -Ccmake.define.CABLEROBOT_NATIVE_ARCH=ON .

# The C++ library, its tests and executables with plain CMake (no Python involved).
export PATH="$PWD/.venv/bin:$PATH"
echo "setup: building the C++ library, tests and executables (build/cpp)"
cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release -DCABLEROBOT_BUILD_TESTS=ON \
  -DCABLEROBOT_NATIVE_ARCH=ON >/dev/null
cmake --build build/cpp -j "${CMAKE_BUILD_PARALLEL_LEVEL:-2}"
