#!/usr/bin/env bash
# Builds the portable C++ package (CABLEROBOT_NATIVE_ARCH=OFF) in build/portable, installs it
# into build/portable/install, builds examples/cpp-consumer against the installed tree with
# find_package(cablerobot) and runs it (shared and static library). Also checks that nothing
# installed carries -march=native. Run by scripts/test.sh; docs/embedded.md.
#   PORTABLE_BENCHMARKS=ON  also builds the C++ benchmarks in build/portable (benchmarks/portable.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
prefix=$PWD/build/portable/install
cmake -S . -B build/portable -G Ninja -DCMAKE_BUILD_TYPE=Release -DCABLEROBOT_NATIVE_ARCH=OFF \
  -DCABLEROBOT_BUILD_TESTS=OFF -DCABLEROBOT_BUILD_BENCHMARKS="${PORTABLE_BENCHMARKS:-OFF}" \
  -DCMAKE_INSTALL_PREFIX="$prefix" >/dev/null
cmake --build build/portable -j 2
rm -rf "$prefix"
cmake --install build/portable >/dev/null
if grep -rl -- "-march=native" "$prefix" >/dev/null; then
  echo "cpp-consumer: the installed package carries -march=native:" >&2
  grep -rl -- "-march=native" "$prefix" >&2
  exit 1
fi
rm -rf build/consumer
cmake -S examples/cpp-consumer -B build/consumer -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build build/consumer -j 2
build/consumer/consumer
build/consumer/consumer_static
"$prefix/bin/cablerobot-run" --help >/dev/null
echo "cpp-consumer: ok (installed in $prefix)"
