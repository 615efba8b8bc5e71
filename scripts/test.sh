#!/usr/bin/env bash
# Runs every test: set-up first (scripts/setup.sh), then ctest, the installed C++ package with
# its consumer project (scripts/cpp_consumer.sh) and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
echo "== ctest =="
ctest --test-dir build/cpp --output-on-failure -j 2
echo "== installed C++ package and examples/cpp-consumer =="
bash scripts/cpp_consumer.sh
echo "== pytest =="
.venv/bin/python -m pytest "$@"
