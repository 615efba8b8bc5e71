#!/usr/bin/env bash
# Runs every test: set-up first (scripts/setup.sh), then ctest and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
echo "== ctest =="
ctest --test-dir build/cpp --output-on-failure -j 2
echo "== pytest =="
.venv/bin/python -m pytest "$@"
# The C++ suite again under ASan+UBSan, and about a minute of fuzzing (CABLEROBOT_SANITIZE=0
# skips it locally).
if [ "${CABLEROBOT_SANITIZE:-1}" != 0 ]; then
  bash scripts/sanitize.sh
fi
