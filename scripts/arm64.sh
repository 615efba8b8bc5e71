#!/usr/bin/env bash
# The arm64 (aarch64) build, tested under emulation (docs/embedded.md, "ARM64").
#
#   bash scripts/arm64.sh [setup|build|test|compare|all]     (default: all)
#
#   setup    Debian 12 multiarch: dpkg --add-architecture arm64, the cross toolchain
#            (crossbuild-essential-arm64), qemu-user-static and the arm64 -dev packages of
#            LAPACK, toml++ and GoogleTest. Debian 12's libsundials-dev is not multiarch
#            (Multi-Arch: no, and its arm64 runtime pulls PETSc/MPI/hypre), so the arm64 SUNDIALS
#            headers and the four libraries the library links (CVODE, serial vector, dense
#            matrix and linear solver) are unpacked from their .deb files into build/arm64/sysroot.
#   build    cross-compiles the library, the C++ tests and cablerobot-run (no Python module,
#            no benchmarks; portable -march, i.e. CABLEROBOT_NATIVE_ARCH=OFF) in build/arm64/cpp.
#   test     runs the test executables under qemu-aarch64, one after the other.
#   compare  runs cablerobot-run under qemu and natively (build/cpp) on the same scenario and
#            compares every recorded sample to the integration tolerance (scripts/compare_samples.py: 10 (rtol |x| + atol)).
# Environment: ARM64_JOBS (default 2); ARM64_TESTS, the test executables to build and run
# (default: one or two per layer, below; "all" for every test, slow under emulation).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
OUT=$ROOT/build/arm64
SYSROOT=$OUT/sysroot
JOBS=${ARM64_JOBS:-2}
TESTS=${ARM64_TESTS:-test_kinematics test_dynamics test_care test_real_schur test_controllers test_cvode_integrator test_simulator test_protocol}
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"

setup() {
  if ! dpkg --print-foreign-architectures | grep -qx arm64; then
    echo "arm64: adding the arm64 architecture (multiarch)"
    $SUDO dpkg --add-architecture arm64
    $SUDO apt-get update -qq
  fi
  local packages=(crossbuild-essential-arm64 qemu-user-static libc6:arm64 libstdc++6:arm64
                  libgfortran5:arm64 liblapack-dev:arm64 libtomlplusplus-dev:arm64
                  libgtest-dev:arm64)
  local missing=()
  for pkg in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  if ((${#missing[@]})); then
    echo "arm64: installing ${missing[*]}"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
  if [ ! -f "$SYSROOT/.sundials-stamp" ]; then
    echo "arm64: unpacking the arm64 SUNDIALS headers and libraries into $SYSROOT"
    mkdir -p "$OUT/debs" "$SYSROOT"
    (cd "$OUT/debs" && apt-get download -q libsundials-dev:arm64 libsundials-cvode6:arm64 \
       libsundials-nvecserial6:arm64 libsundials-sunmatrix4:arm64 libsundials-sunlinsol3:arm64)
    for deb in "$OUT"/debs/*.deb; do dpkg-deb -x "$deb" "$SYSROOT"; done
    touch "$SYSROOT/.sundials-stamp"
  fi
}

build() {
  export PATH="$ROOT/.venv/bin:$PATH"  # cmake and ninja from the virtual environment
  cmake -S . -B "$OUT/cpp" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_TOOLCHAIN_FILE="$ROOT/cmake/toolchain-aarch64-linux-gnu.cmake" \
    -DCABLEROBOT_NATIVE_ARCH=OFF -DCABLEROBOT_BUILD_TESTS=ON -DCABLEROBOT_BUILD_BENCHMARKS=OFF \
    -DCABLEROBOT_BUILD_PYTHON=OFF -DCABLEROBOT_SUNDIALS_ROOT="$SYSROOT/usr" >/dev/null
  local targets=(cablerobot-run)
  if [ "$TESTS" = all ]; then targets+=(all); else targets+=($TESTS); fi
  cmake --build "$OUT/cpp" -j "$JOBS" --target "${targets[@]}"
  file "$OUT/cpp/cpp/cablerobot-run" | grep -q "ARM aarch64" \
    || { echo "arm64: cablerobot-run is not an aarch64 executable" >&2; exit 1; }
}

run_tests() {
  local qemu; qemu=$(command -v qemu-aarch64-static || command -v qemu-aarch64)
  local tests=($TESTS) failed=0
  [ "$TESTS" = all ] && mapfile -t tests < <(find "$OUT/cpp/tests/cpp" -maxdepth 1 -type f -name 'test_*' -executable -printf '%f\n' | sort)
  for t in "${tests[@]}"; do
    local start=$SECONDS
    if (cd "$OUT/cpp/tests/cpp" && "$qemu" -L / "$OUT/cpp/tests/cpp/$t" --gtest_brief=1 >"$OUT/$t.log" 2>&1); then
      echo "arm64: $t passed under qemu ($(grep -Eo '[0-9]+ tests? from [0-9]+ test suites? ran' "$OUT/$t.log" | head -1), $((SECONDS - start)) s)"
    else
      echo "arm64: $t FAILED under qemu (log: $OUT/$t.log)"; tail -20 "$OUT/$t.log"; failed=1
    fi
  done
  return $failed
}

compare() {
  local scenario=tests/cpp/data/scenario_short.toml
  [ -x build/cpp/cpp/cablerobot-run ] || { echo "arm64: build the native tree first (scripts/setup.sh)" >&2; exit 1; }
  build/cpp/cpp/cablerobot-run dual_stage "$scenario" --out "$OUT/native.csv" --quiet
  local qemu; qemu=$(command -v qemu-aarch64-static || command -v qemu-aarch64)
  "$qemu" -L / "$OUT/cpp/cpp/cablerobot-run" dual_stage "$scenario" --out "$OUT/arm64.csv" --quiet
  .venv/bin/python scripts/compare_samples.py "$OUT/native.csv" "$OUT/arm64.csv" --scenario "$scenario"
}

case "${1:-all}" in
  setup) setup ;;
  build) build ;;
  test) run_tests ;;
  compare) compare ;;
  all) setup; build; run_tests; compare ;;
  *) echo "usage: scripts/arm64.sh [setup|build|test|compare|all]" >&2; exit 2 ;;
esac
