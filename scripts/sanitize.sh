#!/usr/bin/env bash
# The C++ library and its tests under AddressSanitizer + UndefinedBehaviorSanitizer, then the
# libFuzzer targets of the robot-file and scenario-file parsers on the committed seed corpus.
#
#   bash scripts/sanitize.sh                 # what CI runs: ctest under ASan+UBSan, ~1 min fuzzing
#   FUZZ_SECONDS=3600 bash scripts/sanitize.sh --fuzz-only   # a longer fuzzing run
#
# One build in build/asan (Debian's clang 14, portable: no -march=native; -O1 -g) serves
# both: the library is compiled with -fsanitize=fuzzer-no-link as well, so the fuzz
# targets link against it. The flags come from here (CMAKE_CXX_FLAGS), not from CMake.
# Any sanitizer report fails the run (halt_on_error). A crash the fuzzer finds is left in
# build/asan/fuzz/crash-*: add it to fuzz/corpus/<target>/ and a test that
# reproduces it (docs/bad-input.md, "Fuzzing").
set -euo pipefail
cd "$(dirname "$0")/.."

fuzz_only=0
[ "${1:-}" = "--fuzz-only" ] && fuzz_only=1
FUZZ_SECONDS=${FUZZ_SECONDS:-25}  # per target; two targets
CXX_SAN=${CXX_SAN:-clang++-14}
CC_SAN=${CC_SAN:-clang-14}
BUILD=build/asan
SAN="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
# The compiler cache (CMakeLists.txt's launcher, CCACHE_BASEDIR = the tree): with -g, ccache
# also keys every object by the working directory (hash_dir), so that each clone's sanitizer
# build (CI's, build/asan in another folder) was a cold 12-minute clang build. Without it the
# objects of any clone hit; only the debug information's compilation directory of a cached
# object then names the clone that compiled it first (the sources' paths are relative).
export CCACHE_NOHASHDIR=1

start=$(date +%s)
echo "== sanitizers: configure and build ($BUILD) =="
cmake -S . -B "$BUILD" -G Ninja \
  -DCMAKE_C_COMPILER="$CC_SAN" -DCMAKE_CXX_COMPILER="$CXX_SAN" \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g -DNDEBUG" -DCMAKE_C_FLAGS_RELEASE="-O1 -g -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="$SAN -fsanitize=fuzzer-no-link" \
  -DCMAKE_EXE_LINKER_FLAGS="$SAN" \
  -DCABLEROBOT_NATIVE_ARCH=OFF -DCABLEROBOT_BUILD_TESTS=ON \
  -DCABLEROBOT_BUILD_BENCHMARKS=OFF -DCABLEROBOT_BUILD_PYTHON=OFF >/dev/null
if [ "$fuzz_only" = 1 ]; then
  cmake --build "$BUILD" --target cablerobot-run cablerobot_static -j 2  # what fuzzing links
else
  # What runs below: the test executables, cablerobot-run (test_executable runs it) and
  # libcablerobot.a (the fuzz targets link it); not the shared library or the other executables.
  mapfile -t tests < <(find tests/cpp -name 'test_*.cpp' -exec basename {} .cpp \; | sort)
  cmake --build "$BUILD" -j 2 --target "${tests[@]}" cablerobot-run cablerobot_static
  echo "== sanitizers: ctest under ASan+UBSan =="
  # The allocation-counting tests interpose malloc, which is ASan's here: they run in the
  # plain build only (tests/cpp/allocation_counter.hpp stands down under ASan).
  # CABLEROBOT_TEST_SHORT_RUNS=1: the longest closed-loop test checks the first seconds of its
  # path only (the same checks; the plain ctest checks the whole path; docs/testing.md).
  # The CPU-level check (cpu_check_*: a C program under qemu, cmake/CablerobotCpuLevel.cmake)
  # runs in the plain ctest; its program is not among the targets built here.
  CABLEROBOT_TEST_SHORT_RUNS=1 ctest --test-dir "$BUILD" --output-on-failure -j 2 \
    -E '^(Allocation|CareAllocation|ControlAllocation|StepperAllocation)\.|^cpu_check_'

fi
built=$(date +%s)

echo "== fuzzing: robot-file and scenario-file parsers, ${FUZZ_SECONDS} s each =="
mkdir -p "$BUILD/fuzz"
# The libraries cablerobot-run links with (SUNDIALS, toml++, BLAS/LAPACK), as CMake found them.
# The layer libraries (cpp/libcablerobot_<layer>.a) are relative to the build directory.
LIBS=$(grep -A 8 '^build cpp/cablerobot-run:' "$BUILD/build.ninja" |
  sed -n 's/^  LINK_LIBRARIES = //p' | sed "s#cpp/libcablerobot#$BUILD/cpp/libcablerobot#g")
# The library's instruction-set level and Eigen alignment (cmake/CablerobotCpuLevel.cmake): a
# program linking it is compiled for the same, since Eigen's heap alignment follows the level
# (a fuzz target built for the baseline freed the library's 32-byte aligned blocks wrongly).
LEVEL=""
if [ "$(uname -m)" = x86_64 ]; then
  level=$(sed -n 's/^CABLEROBOT_X86_64_LEVEL:STRING=//p' "$BUILD/CMakeCache.txt")
  if [ -n "$level" ] && [ "$level" != x86-64 ]; then
    LEVEL="-march=$level -DEIGEN_MAX_ALIGN_BYTES=16"
  fi
fi
for target in robot_file scenario_file; do
  binary="$BUILD/fuzz/fuzz_$target"
  if [ ! -x "$binary" ] || [ "fuzz/fuzz_$target.cpp" -nt "$binary" ] ||
     [ "$BUILD/cpp/libcablerobot.a" -nt "$binary" ] || [ "$0" -nt "$binary" ]; then
    # shellcheck disable=SC2086
    "$CXX_SAN" -std=c++17 -O1 -g $SAN $LEVEL -fsanitize=fuzzer -Icpp/include -I/usr/include/eigen3 \
      "fuzz/fuzz_$target.cpp" "$BUILD/cpp/libcablerobot.a" $LIBS -o "$binary"
  fi
  corpus=${target%_file}
  work="$BUILD/fuzz/corpus_$corpus"  # new inputs land here, not in the committed seeds
  mkdir -p "$work"
  "$binary" -max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2048 -max_len=8192 \
    -print_final_stats=1 -artifact_prefix="$BUILD/fuzz/" \
    "$work" "fuzz/corpus/$corpus" 2>"$BUILD/fuzz/$target.log" ||
    { tail -n 60 "$BUILD/fuzz/$target.log"; echo "fuzzing $target found a failure"; exit 1; }
  grep -E "stat::number_of_executed_units|stat::new_units_added" "$BUILD/fuzz/$target.log" |
    sed "s/^/  $target: /"
done
end=$(date +%s)
echo "sanitizers: build + ctest $((built - start)) s, fuzzing $((end - built)) s"
