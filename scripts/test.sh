#!/usr/bin/env bash
# Runs the tests: the full set-up first (scripts/setup.sh: the test tools and the C++ test
# build), then the style and type checks (scripts/lint.sh: ruff, clang-format, mypy; they take
# seconds, so they fail fast), ctest, the installed C++ package with its consumer project
# (scripts/cpp_consumer.sh), the documentation site (scripts/docs.sh), pytest, every
# benchmark's quick mode (benchmarks/test_quick.py), and, in CI
# (CI=true) or on request, the long stages: the arm64 build under qemu (CABLEROBOT_ARM64=1) and
# the C++ suite under ASan+UBSan with about a minute of fuzzing (scripts/sanitize.sh;
# CABLEROBOT_SANITIZE=1). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
stage() { echo "== $1 == ($(date +%T))"; }
bash scripts/setup.sh
stage lint
bash scripts/lint.sh
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
stage ctest
ctest --test-dir build/cpp --output-on-failure -j 2
stage "installed C++ package and examples/cpp-consumer"
bash scripts/cpp_consumer.sh
ci=0; [ "${CI:-}" = true ] && ci=1
# The arm64 build under emulation (scripts/arm64.sh; about 5-10 min): in CI, or on request.
if ((ci)) || [ "${CABLEROBOT_ARM64:-0}" = 1 ]; then
  stage "arm64 build, tests and samples under qemu"
  bash scripts/arm64.sh build
  bash scripts/arm64.sh test
  bash scripts/arm64.sh compare
fi
stage "mutation list (search strings still match the code; docs/testing.md)"
.venv/bin/python scripts/mutation.py --check
stage "documentation site (build/docs)"
bash scripts/docs.sh
stage pytest
.venv/bin/python -m pytest "$@"
# Every benchmark's --quick mode (benchmarks/test_quick.py; about a minute): an API change that
# breaks a benchmark fails here.
stage "benchmarks (quick)"
.venv/bin/python -m pytest benchmarks/test_quick.py -q -p no:cacheprovider
# The C++ suite again under ASan+UBSan, and about a minute of fuzzing (about 20 min on 2 cores):
# in CI, or on request (CABLEROBOT_SANITIZE=1; CABLEROBOT_SANITIZE=0 skips it in CI too).
if { ((ci)) && [ "${CABLEROBOT_SANITIZE:-1}" != 0 ]; } || [ "${CABLEROBOT_SANITIZE:-0}" = 1 ]; then
  stage "sanitizers and fuzzing"
  bash scripts/sanitize.sh
fi
stage done
