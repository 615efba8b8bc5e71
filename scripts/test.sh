#!/usr/bin/env bash
# Runs every test: set-up first (scripts/setup.sh), then the style and type checks
# (scripts/lint.sh: ruff, clang-format, mypy; they take seconds, so they fail fast), then ctest
# and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "== lint =="
bash scripts/lint.sh
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
echo "== ctest =="
ctest --test-dir build/cpp --output-on-failure -j 2
echo "== pytest =="
.venv/bin/python -m pytest "$@"
