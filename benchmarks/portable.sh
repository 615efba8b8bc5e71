#!/usr/bin/env bash
# Speed of the portable build (CABLEROBOT_NATIVE_ARCH=OFF: what a wheel and the installed
# package ship) against the native one (-march=native, the local build), in one run:
#   bash benchmarks/portable.sh [repeats]      (default 3)
#   bash benchmarks/portable.sh --quick        one repetition of each benchmark's --quick mode
#                                              (scripts/test.sh: it still builds and runs)
# Builds bench_controller_gain_update and bench_dynamics in build/portable (scripts/cpp_consumer.sh's
# tree, PORTABLE_BENCHMARKS=ON) and in build/cpp, then runs native and portable alternately and
# prints each run's medians; compare the lines of the same repetition (docs/embedded.md).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
quick=()
if [ "${1:-}" = --quick ]; then
  quick=(--quick)
  shift
  set -- 1
fi
repeats=${1:-3}
benches=(bench_controller_gain_update bench_dynamics)
cmake -S . -B build/portable -G Ninja -DCMAKE_BUILD_TYPE=Release -DCABLEROBOT_NATIVE_ARCH=OFF \
  -DCABLEROBOT_BUILD_TESTS=OFF -DCABLEROBOT_BUILD_BENCHMARKS=ON >/dev/null
cmake --build build/portable -j 2 --target "${benches[@]}"
cmake --build build/cpp -j 2 --target "${benches[@]}"
for ((r = 1; r <= repeats; ++r)); do
  for tree in cpp portable; do
    for bench in "${benches[@]}"; do
      echo "== repetition $r, $tree build, $bench"
      "build/$tree/cpp/$bench" "${quick[@]}"
    done
  done
done
