#!/usr/bin/env bash
# Runs every test: set-up first (scripts/setup.sh), then ctest and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
echo "== ctest =="
ctest --test-dir build/cpp --output-on-failure -j 2
echo "== mutation list (search strings still match the code; docs/testing.md) =="
.venv/bin/python scripts/mutation.py --check
echo "== pytest =="
.venv/bin/python -m pytest "$@"
