#!/usr/bin/env bash
# The main job on the built-in default robot: the run-time set-up first
# (`scripts/setup.sh --runtime`: the run-time Debian packages, .venv and the Python package; no
# test tool, no C++ test build), then the dynamic load-carrying capacity of `dual_stage` on the
# paper's path. Extra arguments go to `cablerobot dlcc` (e.g. --robot single_stage, --json).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --runtime
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
if [ "${CABLEROBOT_SETUP_DRY_RUN:-0}" = 1 ]; then
  echo "+ .venv/bin/cablerobot dlcc --robot dual_stage $*"
  exit 0
fi
exec .venv/bin/cablerobot dlcc --robot dual_stage "$@"
