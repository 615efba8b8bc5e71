#!/usr/bin/env bash
# Runs every test: set-up first (scripts/setup.sh), then the style and type checks
# (scripts/lint.sh: ruff, clang-format, mypy; they take seconds, so they fail fast), ctest, the
# installed C++ package with its consumer project (scripts/cpp_consumer.sh), the arm64 build
# under qemu (CI=true or CABLEROBOT_ARM64=1), pytest, every benchmark's quick mode, and the C++
# suite under ASan+UBSan with about a minute of fuzzing (scripts/sanitize.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "== lint =="
bash scripts/lint.sh
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
echo "== ctest =="
ctest --test-dir build/cpp --output-on-failure -j 2
echo "== installed C++ package and examples/cpp-consumer =="
bash scripts/cpp_consumer.sh
# The arm64 build under emulation (scripts/arm64.sh; about 5-10 min): in CI, or on request.
if [ "${CI:-}" = true ] || [ "${CABLEROBOT_ARM64:-0}" = 1 ]; then
  echo "== arm64 build, tests and samples under qemu =="
  bash scripts/arm64.sh build
  bash scripts/arm64.sh test
  bash scripts/arm64.sh compare
fi
echo "== mutation list (search strings still match the code; docs/testing.md) =="
.venv/bin/python scripts/mutation.py --check
echo "== pytest =="
.venv/bin/python -m pytest "$@"
# Every benchmark's --quick mode (benchmarks/test_quick.py; about a minute): an API change that
# breaks a benchmark fails here.
echo "== benchmarks (quick) =="
.venv/bin/python -m pytest benchmarks/test_quick.py -q -p no:cacheprovider
# The C++ suite again under ASan+UBSan, and about a minute of fuzzing (CABLEROBOT_SANITIZE=0
# skips it locally).
if [ "${CABLEROBOT_SANITIZE:-1}" != 0 ]; then
  bash scripts/sanitize.sh
fi
